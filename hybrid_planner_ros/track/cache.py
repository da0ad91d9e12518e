"""Where computed track data is kept between runs (safe race lines, Frenet lookup grids): outside the source tree."""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Callable

CACHE_ENV = "HYBRID_PLANNER_CACHE"


def track_cache_dir() -> Path:
    """Cache folder: $HYBRID_PLANNER_CACHE, else $XDG_CACHE_HOME/hybrid_planner_ros, else ~/.cache/hybrid_planner_ros."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "hybrid_planner_ros"


def keep_in_cache(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """``write`` a computed file to ``path`` in the cache, atomically (a temporary file beside it, renamed over it,
    so a process sharing the cache never reads half a file). A cache that cannot be written only costs the next
    start the computation, so an OSError is dropped."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except OSError:
        pass
