"""Where computed track data is kept between runs (safe race lines, Frenet lookup grids): outside the source tree."""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV = "HYBRID_PLANNER_CACHE"


def track_cache_dir() -> Path:
    """Cache folder: $HYBRID_PLANNER_CACHE, else $XDG_CACHE_HOME/hybrid_planner_ros, else ~/.cache/hybrid_planner_ros."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "hybrid_planner_ros"
