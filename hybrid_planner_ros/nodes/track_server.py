"""track_server: loads a track and publishes it latched (Track, race line Path, bounds MarkerArray)."""

from __future__ import annotations

import sys

from hybrid_planner_msgs.msg import Track
from nav_msgs.msg import Path
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from hybrid_planner_ros.nodes.common import LATCHED_QOS, NodeStartupError, declare, run_node
from hybrid_planner_ros.nodes.conversions import bounds_to_markers, reference_to_path, reference_to_track_msg
from hybrid_planner_ros.track import TrackFileError, load_track
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle


class TrackServer(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("track_server", **kwargs)
        track_name = declare(self, "track_name", "YasMarina", "vendored track (config/tracks/centerlines/<name>.csv); ignored when both CSV paths are set")
        raceline = declare(self, "raceline", "safe", "vendored race line: 'safe' (ours, 1.45 m from the edges) or 'tum'")
        centerline_csv = declare(self, "centerline_csv", "", "path of a centre-line CSV (x_m,y_m,w_tr_right_m,w_tr_left_m); '' = vendored")
        raceline_csv = declare(self, "raceline_csv", "", "path of a race-line CSV (x_m,y_m); '' = vendored")
        vehicle_file = declare(self, "vehicle_file", "", "vehicle YAML for the speed profile; '' = config/vehicle_eav24.yaml")
        self.frame_id = declare(self, "frame_id", "map", "frame of every published pose")
        ds_m = declare(self, "ds_m", 1.0, "sample spacing of the published reference [m]")
        try:
            vehicle = load_vehicle(vehicle_file or None)
            self.reference = load_track(
                name=track_name, vehicle=vehicle, raceline=raceline,
                centerline_path=centerline_csv or None, raceline_path=raceline_csv or None, ds_m=ds_m,
            )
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


def main(args: list[str] | None = None) -> int:
    return run_node("track_server", TrackServer, args)


if __name__ == "__main__":
    sys.exit(main())
