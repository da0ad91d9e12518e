"""track_server: loads a track and publishes it latched (Track, race line Path, bounds MarkerArray)."""

from __future__ import annotations

import sys
from dataclasses import dataclass

from hybrid_planner_msgs.msg import Track
from nav_msgs.msg import Path
from visualization_msgs.msg import MarkerArray

from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.nodes.common import LATCHED_QOS, NodeSettings, NodeStartupError, run_node
from hybrid_planner_ros.nodes.conversions import bounds_to_markers, reference_to_path, reference_to_track_msg
from hybrid_planner_ros.settings import setting
from hybrid_planner_ros.track import TrackFileError, resolve_track
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle


@dataclass(frozen=True)
class TrackServerSettings:
    """The track server's parameters (values in config/track_server.yaml), read at start (read-only)."""

    track: str = setting(
        "vendored track name (config/tracks/centerlines/<name>.csv) or path of a centre-line CSV "
        "(x_m,y_m,w_tr_right_m,w_tr_left_m); a CSV track without raceline_csv gets its safe race line computed once "
        "and cached ($HYBRID_PLANNER_CACHE, docs/track.md)",
        read_only=True,
    )
    raceline: str = setting(
        "vendored race line: 'safe' (ours, 1.45 m from the edges) or 'tum'; CSV tracks: 'safe'", choices=("safe", "tum"), read_only=True
    )
    raceline_csv: str = setting("path of a race-line CSV (x_m,y_m); '' = vendored or computed", read_only=True)
    vehicle_file: str = setting("vehicle YAML for the speed profile; '' = config/vehicle_eav24.yaml", read_only=True)
    frame_id: str = setting("frame of every published pose", read_only=True)
    ds_m: float = setting("sample spacing of the published reference", "m", 0.05, 50.0, read_only=True)


class TrackServer(QuietNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("track_server", **kwargs)
        self.settings = NodeSettings(self, "track_server", TrackServerSettings, {})
        own = self.settings.node
        track, raceline, raceline_csv, vehicle_file, ds_m = own.track, own.raceline, own.raceline_csv, own.vehicle_file, own.ds_m
        self.frame_id = own.frame_id
        try:
            vehicle = load_vehicle(vehicle_file or None)
            self.reference = resolve_track(track, raceline_csv or None, vehicle=vehicle, raceline=raceline, ds_m=ds_m)
        except (TrackFileError, ConfigError, ValueError) as err:
            raise NodeStartupError(str(err)) from None
        stamp = self.get_clock().now().to_msg()
        self.get_logger().info(
            f"serving track '{self.reference.name}': {self.reference.n} samples, {self.reference.length_m:.1f} m, frame '{self.frame_id}'"
        )
        self.track_pub = self.create_publisher(Track, "track", LATCHED_QOS)
        self.path_pub = self.create_publisher(Path, "raceline", LATCHED_QOS)
        self.bounds_pub = self.create_publisher(MarkerArray, "track_bounds", LATCHED_QOS)
        self.track_pub.publish(reference_to_track_msg(self.reference, self.frame_id, stamp))
        self.path_pub.publish(reference_to_path(self.reference, self.frame_id, stamp))
        self.bounds_pub.publish(bounds_to_markers(self.reference, self.frame_id, stamp))
        self.health = Health(self)  # /diagnostics: what is served
        self.health.fact("track", self.reference.name)
        self.health.fact("length [m]", f"{self.reference.length_m:.1f}")
        self.health.fact("frame", self.frame_id)


def main(args: list[str] | None = None) -> int:
    return run_node("track_server", TrackServer, args)


if __name__ == "__main__":
    sys.exit(main())
