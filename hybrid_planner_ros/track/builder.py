"""Build the race-line Reference of a track: geometry from the race line, edges from the centre line."""

from __future__ import annotations

import hashlib
from importlib.metadata import version
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.track.bounds import centre_reference, edge_distances
from hybrid_planner_ros.track.cache import keep_in_cache, track_cache_dir
from hybrid_planner_ros.track.io import Centerline, TrackFileError, load_centerline, load_raceline, vendored_paths
from hybrid_planner_ros.track.reference import Reference, resample_closed_curve
from hybrid_planner_ros.track.speed_profile import speed_profile
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]

DEFAULT_DS_M = 1.0
# A race line may touch the edges this much outside (data rounding: the TUM line is drawn for a point car
# and sits up to ~0.3 m beyond our spline of the centre-line edges); there its edge distance is set to 0.
EDGE_TOLERANCE_M = 0.5


def build_reference(
    name: str, centerline: Centerline, raceline_xy: FloatArray, vehicle: VehicleParams, ds_m: float = DEFAULT_DS_M, spec: str = ""
) -> Reference:
    """Smooth closed reference on the race line with edge distances and the vehicle's speed profile.

    The race line is resampled at ~``ds_m`` by a periodic cubic spline (s, x, y, yaw, kappa); w_left and
    w_right are measured from each race-line sample along its normal to the edges given by the centre line
    and its widths; v_ref comes from ``speed_profile``. The race line must lie inside the track (up to
    EDGE_TOLERANCE_M, where the distance is clipped to 0). ``spec`` is stored on the Reference (its doc).
    A build is kept in the track cache (``_cached_build``): the track server builds at every start, and the
    spline's import and the speed profile took it about 0.7 s of CPU, with every other node starting beside it.
    """
    key = _build_key(name, centerline, raceline_xy, vehicle, ds_m)
    arrays = _cached_build(key)
    if arrays is None:
        arrays = _build_arrays(name, centerline, raceline_xy, vehicle, ds_m)
        keep_in_cache(_build_path(key), lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]  # numpy types the keyword arrays as allow_pickle
    s, x, y, yaw, kappa, w_left, w_right, v_ref, length = (arrays[field] for field in _BUILD_FIELDS)
    return Reference(name, s, x, y, yaw, kappa, w_left, w_right, v_ref, float(length), spec=spec)


# What a build stores, in Reference's order; and the modules and libraries whose code decides it (a cached
# build is used only while every one of them is the same).
_BUILD_FIELDS = ("s", "x", "y", "yaw", "kappa", "w_left", "w_right", "v_ref", "length")
_BUILD_MODULES = ("builder.py", "reference.py", "bounds.py", "speed_profile.py", "io.py")


def _build_key(name: str, centerline: Centerline, raceline_xy: FloatArray, vehicle: VehicleParams, ds_m: float) -> str:
    digest = hashlib.sha256()
    here = Path(__file__).parent
    for module in _BUILD_MODULES:
        digest.update((here / module).read_bytes())
    digest.update(f"{name}|{vehicle!r}|{float(ds_m)!r}|numpy {version('numpy')}|scipy {version('scipy')}".encode())
    for values in (centerline.x_m, centerline.y_m, centerline.w_right_m, centerline.w_left_m, raceline_xy):
        array = np.ascontiguousarray(values, dtype=np.float64)
        digest.update(str(array.shape).encode() + array.tobytes())
    return digest.hexdigest()[:24]


def _build_path(key: str) -> Path:
    return track_cache_dir() / "references" / f"{key}.npz"


def _cached_build(key: str) -> dict[str, FloatArray] | None:
    try:
        with np.load(_build_path(key)) as stored:
            return {field: stored[field] for field in _BUILD_FIELDS}
    except (OSError, ValueError, KeyError):
        return None


def _build_arrays(name: str, centerline: Centerline, raceline_xy: FloatArray, vehicle: VehicleParams, ds_m: float) -> dict[str, FloatArray]:
    """build_reference's arrays, computed."""
    x, y, yaw, kappa, length = resample_closed_curve(raceline_xy[:, 0], raceline_xy[:, 1], ds_m)
    centre = centre_reference(centerline)
    w_left, w_right = edge_distances(centre, x, y, yaw)
    outside = np.flatnonzero((w_left < -EDGE_TOLERANCE_M) | (w_right < -EDGE_TOLERANCE_M))
    if outside.size:
        raise ValueError(f"{name}: race line leaves the track at s = {outside[0] * length / x.size:.1f} m")
    w_left, w_right = np.maximum(w_left, 0.0), np.maximum(w_right, 0.0)
    ds = length / x.size
    v_ref = speed_profile(kappa, ds, vehicle)
    s = np.arange(x.size, dtype=np.float64) * ds
    return dict(zip(_BUILD_FIELDS, (s, x, y, yaw, kappa, w_left, w_right, v_ref, np.array(length))))


def load_track(
    name: str | None = None,
    vehicle: VehicleParams | None = None,
    raceline: str = "safe",
    centerline_path: str | Path | None = None,
    raceline_path: str | Path | None = None,
    ds_m: float = DEFAULT_DS_M,
) -> Reference:
    """Load a track by vendored ``name`` (e.g. 'YasMarina', race line 'safe' or 'tum'), or from two CSV paths.

    Paths take precedence over the name. Raises TrackFileError (file and line in the message) on bad files.
    """
    from hybrid_planner_ros.vehicle import load_vehicle

    vehicle = vehicle if vehicle is not None else load_vehicle()
    if centerline_path is None or raceline_path is None:
        if name is None:
            raise ValueError("give a vendored track name or both centerline_path and raceline_path")
        default_centre, default_line = vendored_paths(name, raceline)
        centerline_path = centerline_path or default_centre
        raceline_path = raceline_path or default_line
    centerline = load_centerline(centerline_path)
    line = load_raceline(raceline_path)
    try:
        return build_reference(name or Path(centerline_path).stem, centerline, line, vehicle, ds_m)
    except ValueError as err:
        raise TrackFileError(raceline_path, str(err)) from None
