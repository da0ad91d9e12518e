"""Any track: resolve a track spec (a vendored name or a centre-line CSV path) to its race-line Reference.

A spec names a vendored track (``vendored_track_names()``: config/tracks/centerlines/<name>.csv with its
shipped race lines) or is the path of a centre-line CSV in the racetrack-database format
(``x_m,y_m,w_tr_right_m,w_tr_left_m``). A vendored name wins over a file of the same name in the working
directory. A CSV track takes its race line from ``raceline_csv`` when given; otherwise its safe race line
(``raceline.safe_raceline``, what ``hybrid-track raceline`` ships for the vendored tracks) is computed on
first use (seconds) and cached outside the source tree, in ``track_cache_dir()/racelines_safe/``.

The cache file is ``<stem>-<key[:16]>.csv`` where key = SHA-256 over the centre-line file's bytes and
everything else the line depends on (the car's width, the clearance, the QP settings and CACHE_FORMAT), so
an edited file or another car never reads a stale line. It is written atomically (track.io), so processes
sharing the cache never read half a file; a cache file that does not parse is recomputed and replaced.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.track import raceline as qp
from hybrid_planner_ros.track.cache import track_cache_dir
from hybrid_planner_ros.track.builder import DEFAULT_DS_M, build_reference
from hybrid_planner_ros.track.io import (
    TrackFileError,
    load_centerline,
    load_raceline,
    vendored_paths,
    vendored_track_names,
    write_raceline_csv,
)
from hybrid_planner_ros.track.reference import Reference
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]

# Part of every cache key: bump it when the safe-line QP changes in a way its settings below do not show.
CACHE_FORMAT = 1

_log = logging.getLogger(__name__)


def is_vendored(spec: str | Path) -> bool:
    """True when ``spec`` is the name of a vendored track (not a path)."""
    return isinstance(spec, str) and spec in vendored_track_names()


def centerline_file(spec: str | Path) -> Path:
    """The centre-line CSV of a track spec; TrackFileError naming the spec when it is neither a vendored name
    nor an existing file."""
    if is_vendored(spec):
        return vendored_paths(str(spec))[0]
    path = Path(spec).expanduser()
    if not path.is_file():
        names = ", ".join(vendored_track_names())
        raise TrackFileError(
            path,
            f"file not found, and not a vendored track name ({names}); a track is a vendored "
            "name or a centre-line CSV (x_m,y_m,w_tr_right_m,w_tr_left_m)",
        )
    return path


def safe_raceline_key(centerline_bytes: bytes, vehicle_width_m: float, clearance_m: float = qp.SAFE_CLEARANCE_M) -> str:
    """SHA-256 (hex) of a centre line's file content and every setting its safe race line depends on."""
    settings = {
        "format": CACHE_FORMAT,
        "vehicle_width_m": float(vehicle_width_m),
        "clearance_m": float(clearance_m),
        "shift_regularisation": qp.SHIFT_REGULARISATION,
    }
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    digest.update(centerline_bytes)
    return digest.hexdigest()


def cached_safe_raceline(
    centerline_path: str | Path, vehicle_width_m: float, clearance_m: float = qp.SAFE_CLEARANCE_M, cache_dir: str | Path | None = None
) -> tuple[FloatArray, Path]:
    """Safe race line (n, 2) [m] of a centre-line CSV and its cache file, computed only if not cached (module doc)."""
    path = Path(centerline_path)
    try:
        content = path.read_bytes()
    except OSError as err:
        raise TrackFileError(path, "file not found" if isinstance(err, FileNotFoundError) else f"cannot read: {err}") from None
    key = safe_raceline_key(content, vehicle_width_m, clearance_m)
    cache_file = Path(cache_dir or track_cache_dir()) / "racelines_safe" / f"{path.stem}-{key[:16]}.csv"
    if cache_file.is_file():
        try:
            return load_raceline(cache_file), cache_file
        except TrackFileError as err:
            _log.warning("recomputing an unreadable cached race line: %s", err)
    _log.info("computing the safe race line of %s (cached as %s)", path, cache_file)
    centerline = load_centerline(path)
    try:
        line, qp_margin, achieved = qp.safe_raceline(centerline, vehicle_width_m, clearance_m)
    except (ValueError, RuntimeError) as err:
        raise TrackFileError(path, f"no safe race line: {err}") from None
    write_raceline_csv(cache_file, line, safe_line_comment(qp_margin, achieved, vehicle_width_m) + f"; {path}, sha256 {key}")
    return line, cache_file


def safe_line_comment(qp_margin_m: float, achieved_m: float, vehicle_width_m: float) -> str:
    """The comment line of a computed safe race line file."""
    return (
        f"minimum-curvature QP (hybrid-track raceline), QP margin {qp_margin_m:.3f} m, "
        f"min edge distance {achieved_m:.3f} m for a {vehicle_width_m} m car"
    )


def resolve_track(
    spec: str | Path,
    raceline_csv: str | Path | None = None,
    vehicle: VehicleParams | None = None,
    raceline: str = "safe",
    ds_m: float = DEFAULT_DS_M,
    cache_dir: str | Path | None = None,
) -> Reference:
    """The Reference of a track spec (module doc) with ``vehicle``'s speed profile (None: the default car).

    spec: a vendored name or a centre-line CSV path; raceline_csv: an explicit race-line CSV (x_m,y_m), else
    the vendored line ``raceline`` ('safe' or 'tum') or, for a CSV track, its cached safe line (only 'safe'
    exists there); ds_m: sample spacing [m]; cache_dir: None = track_cache_dir(). The Reference is named
    after the vendored name or the file stem and keeps ``spec`` (as a string) when no explicit race line was
    given. Raises TrackFileError (a ValueError naming the file) for a missing or malformed file, an unknown
    name or a race line that leaves the track.
    """
    from hybrid_planner_ros.vehicle import load_vehicle

    vehicle = vehicle if vehicle is not None else load_vehicle()
    centre_path = centerline_file(spec)
    centerline = load_centerline(centre_path)  # before the race line, so a bad centre line is the error named
    vendored = is_vendored(spec)
    if raceline_csv:
        line_path: Path | None = Path(raceline_csv).expanduser()
    elif vendored:
        line_path = vendored_paths(str(spec), raceline)[1]
    elif raceline != "safe":
        raise ValueError(f"{centre_path}: a CSV track has only the computed 'safe' race line, not {raceline!r}; give raceline_csv")
    else:
        line_path = None
    if line_path is None:
        line, source = cached_safe_raceline(centre_path, vehicle.width_m, cache_dir=cache_dir)
    else:
        line, source = load_raceline(line_path), line_path
    name = str(spec) if vendored else centre_path.stem
    keep_spec = str(spec) if not raceline_csv and raceline == "safe" else ""
    try:
        return build_reference(name, centerline, line, vehicle, ds_m, spec=keep_spec)
    except ValueError as err:
        raise TrackFileError(source, str(err)) from None
