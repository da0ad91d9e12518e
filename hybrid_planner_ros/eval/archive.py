"""Per-episode outcomes of a study row, kept beside its report so that paired comparisons outlive the cache.

The evaluation's cache (runs/, not versioned) holds every episode of a row with its timing series; a new
checkout has none of it, and a paired comparison against a row of an earlier study then means running that
row again (a 1000-episode row is 20-30 min a track). An archive is the cached document less the per-replan
timing series (``TIMING_SERIES``): the key, the settings and, per episode, the index, seed, metrics, contacts
and guidance figures, which is everything the paired comparisons (eval.studies) and the contact tables read.
It is written gzipped with a fixed timestamp, so the same row gives the same bytes.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path


class RowFileError(ValueError):
    """A row file that is missing, unreadable or not a complete row; the message names it."""


# Per-replan series of an episode entry: runtime figures, not outcomes, and most of an entry's size.
TIMING_SERIES = ("plan_ms", "irp_ms", "solve_ms", "iterations")


def archived_row(document: dict) -> dict:
    """The complete cached row ``document`` without its timing series. Raises RowFileError if incomplete."""
    if not document.get("complete"):
        raise RowFileError("only a complete row is archived: this one has not run all its episodes")
    episodes = [{k: v for k, v in entry.items() if k not in TIMING_SERIES} for entry in document["episodes"]]
    kept = {k: document[k] for k in ("key", "settings", "wall_time_s") if k in document}
    return {**kept, "complete": True, "archived": True, "episodes": episodes}


def write_row_archive(document: dict, path: str | Path) -> Path:
    """Write ``archived_row(document)`` to ``path`` (a .json.gz file); returns the path."""
    path = Path(path)
    if not path.name.endswith(".json.gz"):
        raise RowFileError(f"{path}: a row archive is a .json.gz file")
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(archived_row(document), separators=(",", ":"), sort_keys=True)
    with open(path, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as out:
        out.write(text.encode())
    return path


def read_row(path: str | Path) -> dict:
    """A row from a cache file (.json) or an archive (.json.gz)."""
    path = Path(path)
    if not path.is_file():
        raise RowFileError(f"{path}: no such row file")
    raw = path.read_bytes()
    try:
        text = gzip.decompress(raw).decode() if path.name.endswith(".gz") else raw.decode()
        return json.loads(text)
    except (OSError, ValueError) as error:
        raise RowFileError(f"{path}: not a row file ({error})") from None
