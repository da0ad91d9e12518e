"""Where the project's data files (config/) live, in a source tree, an editable install or a colcon install."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE_NAME = "hybrid_planner_ros"


def config_dir() -> Path:
    """Return the config directory: $HYBRID_PLANNER_CONFIG, the source tree's config/, or share/<pkg>/config.

    Raises FileNotFoundError naming every place looked at when none exists.
    """
    candidates = []
    if os.environ.get("HYBRID_PLANNER_CONFIG"):
        candidates.append(Path(os.environ["HYBRID_PLANNER_CONFIG"]))
    candidates.append(Path(__file__).resolve().parent.parent / "config")
    # colcon / pip installs: data_files go to <prefix>/share/<pkg>/config.
    # <prefix>/lib/python3.X/site-packages/<pkg>/paths.py -> parents[4] is <prefix>.
    here = Path(__file__).resolve()
    prefixes = [Path(sys.prefix)] + ([here.parents[4]] if len(here.parents) > 4 else [])
    candidates += [prefix / "share" / PACKAGE_NAME / "config" for prefix in prefixes]
    for path in candidates:
        if (path / "tracks").is_dir():
            return path
    raise FileNotFoundError("config directory not found; looked in: " + ", ".join(str(p) for p in candidates))


def default_model_path() -> Path:
    """models/game_model.pt next to config/ (source tree) or in share/<pkg>/models (installs)."""
    return config_dir().parent / "models" / "game_model.pt"
