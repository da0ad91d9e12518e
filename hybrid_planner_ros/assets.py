"""What a process builds once and shares: the default vehicle and resolved tracks (a track takes seconds).
Below the simulator and the game step, so that either can use them without the other."""

from __future__ import annotations

from functools import lru_cache

from hybrid_planner_ros.track import Reference, resolve_track
from hybrid_planner_ros.vehicle import VehicleParams, load_vehicle


@lru_cache(maxsize=2)
def cached_vehicle() -> VehicleParams:
    """The default vehicle (config/vehicle_eav24.yaml), loaded once per process."""
    return load_vehicle()


@lru_cache(maxsize=4)
def cached_reference(track: str, raceline_csv: str | None = None) -> Reference:
    """The track ``track`` (a vendored name or a centre-line CSV path, ``track.resolve_track``) with the
    default vehicle, built once per process (it takes seconds); ``raceline_csv`` an explicit race line."""
    return resolve_track(track, raceline_csv, vehicle=cached_vehicle())
