"""The one way the project writes a JSON file that a stop must not leave half-written (caches, manifests,
results): to a temporary file beside it, then renamed over it."""

from __future__ import annotations

import json
import os
from pathlib import Path


def write_json_atomic(path: Path, document, indent: int | None = None, sort_keys: bool = False) -> None:
    """``document`` as JSON at ``path`` (folders made), atomically; NaN or infinity is refused (ValueError)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(document, indent=indent, sort_keys=sort_keys, allow_nan=False) + ("\n" if indent is not None else ""))
    os.replace(tmp, path)
