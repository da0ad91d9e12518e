"""Track model: CSV loading, the race-line Reference with its Frenet frame, race line QP, speed profile."""

from hybrid_planner_ros.track.builder import build_reference, load_track
from hybrid_planner_ros.track.io import Centerline, TrackFileError, load_centerline, load_raceline, vendored_track_names
from hybrid_planner_ros.track.reference import Reference
from hybrid_planner_ros.track.cache import CACHE_ENV, track_cache_dir
from hybrid_planner_ros.track.resolve import resolve_track

__all__ = [
    "CACHE_ENV",
    "Centerline",
    "Reference",
    "TrackFileError",
    "build_reference",
    "load_centerline",
    "load_raceline",
    "load_track",
    "resolve_track",
    "track_cache_dir",
    "vendored_track_names",
]
