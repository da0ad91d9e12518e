"""opponent_adapter: a tracker's output as the ``opponents`` VehicleStateArray the graph reads.

Two inputs (``input``):
* ``pose_array``: geometry_msgs/PoseArray on ``tracks``, one pose per car in a fixed order (the tracker's
  ids by index; ``ids`` names them, default opp1, opp2, ...). A PoseArray carries no speed: it is the
  distance between a car's poses in two consecutive arrays over their stamp difference, so the first array
  (and one whose size changed) is not passed on.
* ``odometry``: nav_msgs/Odometry per car on each of ``odometry_topics``; the id is the topic's last name
  but one (/perception/opp1/odom -> opp1; a child_frame_id is often just base_link). Each message publishes
  the newest state of every car heard within ``max_age_s`` of it.

Poses must be in ``frame_id`` (the track's frame) or in a frame /tf connects to it (then they are
transformed with the newest transform); an unconnected frame is dropped with one error line per frame.
Published states carry pose, speed and stamp with frenet_valid false: every node projects them onto the
track itself, as it does for any perception input.
"""

from __future__ import annotations

import math
import sys
from functools import partial

from geometry_msgs.msg import Point, Pose, PoseArray
from hybrid_planner_msgs.msg import VehicleState, VehicleStateArray
from std_msgs.msg import Header

from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.common import LATEST_QOS, NodeStartupError, declare, frame_tree, run_node, WrongFrameLog, subscribe_odometry
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.nodes.conversions import quaternion_to_yaw, s_to_stamp, stamp_to_s, yaw_to_quaternion

INPUTS = ("pose_array", "odometry")


def odometry_id(topic: str) -> str:
    """The car id a per-car Odometry topic implies: /perception/opp1/odom -> opp1 (a bare name: itself)."""
    parts = [p for p in topic.split("/") if p]
    return parts[-2] if len(parts) >= 2 else (parts[0] if parts else topic)


class OpponentAdapterNode(QuietNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("opponent_adapter", **kwargs)
        self.input = declare(self, "opponent_adapter", "input", "'pose_array' (PoseArray on tracks) or 'odometry' (one Odometry topic per car)")
        if self.input not in INPUTS:
            raise NodeStartupError(f"parameter input must be one of {', '.join(INPUTS)}, got {self.input!r}")
        self.frame_id = declare(self, "opponent_adapter", "frame_id", "frame the poses must be in (the track's)")
        self.ids = [i for i in declare(self, "opponent_adapter", "ids", "pose_array: car ids by index; [''] = opp1, opp2, ...") if i]
        topics = [t for t in declare(self, "opponent_adapter", "odometry_topics", "odometry: one Odometry topic per car") if t]
        self.max_age_s = declare(self, "opponent_adapter", "max_age_s", "odometry: cars not heard for this long are left out [s]", 0.0, 60.0)
        self.pub = self.create_publisher(VehicleStateArray, "opponents", LATEST_QOS)
        self.health = Health(self, inputs=("tracks",) if self.input == "pose_array" else tuple(odometry_id(t) for t in topics))
        self.previous: PoseArray | None = None
        self.latest: dict[str, dict] = {}
        self.wrong_frames = WrongFrameLog(self, self.health.noted)
        self.frames = frame_tree(self)
        if self.input == "pose_array":
            self.create_subscription(PoseArray, "tracks", self.on_pose_array, LATEST_QOS)
        else:
            if not topics:
                raise NodeStartupError("input odometry needs odometry_topics (one Odometry topic per car)")
            for topic in topics:
                subscribe_odometry(self, topic, self.frame_id, partial(self.on_car, car=odometry_id(topic)), self.health.noted)

    def car_id(self, index: int) -> str:
        return self.ids[index] if index < len(self.ids) else f"opp{index + 1}"

    def on_pose_array(self, msg: PoseArray) -> None:
        self.health.received("tracks")
        if msg.header.frame_id != self.frame_id:
            transform = self.frames.lookup(self.frame_id, msg.header.frame_id) if msg.header.frame_id else None
            if transform is None:
                self.wrong_frames.error(
                    msg.header.frame_id,
                    f"tracks are in frame {msg.header.frame_id!r}, the track is in {self.frame_id!r}: dropped (no transform between them on /tf)",
                )
                return
            moved = PoseArray(header=Header(frame_id=self.frame_id, stamp=msg.header.stamp))
            for pose in msg.poses:
                x, y, yaw = transform.apply_pose(pose.position.x, pose.position.y, quaternion_to_yaw(pose.orientation))
                moved.poses.append(Pose(position=Point(x=x, y=y, z=0.0), orientation=yaw_to_quaternion(yaw)))
            msg = moved
        previous, self.previous = self.previous, msg
        if previous is None or len(previous.poses) != len(msg.poses):
            return  # no speed yet: it takes two arrays of the same cars
        dt = stamp_to_s(msg.header.stamp) - stamp_to_s(previous.header.stamp)
        if dt <= 0.0:
            return
        states = []
        for k, (pose, before) in enumerate(zip(msg.poses, previous.poses)):
            speed = math.hypot(pose.position.x - before.position.x, pose.position.y - before.position.y) / dt
            states.append(
                VehicleState(header=Header(frame_id=self.frame_id, stamp=msg.header.stamp), id=self.car_id(k), pose=pose, v=speed, frenet_valid=False)
            )
        self.pub.publish(VehicleStateArray(header=Header(frame_id=self.frame_id, stamp=msg.header.stamp), states=states))

    def on_car(self, pose: dict, car: str) -> None:
        self.health.received(car)
        self.latest[car] = pose
        newest = pose["t_s"]
        states = []
        for name, p in sorted(self.latest.items()):
            if newest - p["t_s"] > self.max_age_s:
                continue
            state = VehicleState(header=Header(frame_id=self.frame_id, stamp=s_to_stamp(p["t_s"])), id=name, v=p["v_mps"], frenet_valid=False)
            state.pose.position.x, state.pose.position.y = p["x_m"], p["y_m"]
            state.pose.orientation = yaw_to_quaternion(p["yaw_rad"])
            states.append(state)
        self.pub.publish(VehicleStateArray(header=Header(frame_id=self.frame_id, stamp=s_to_stamp(newest)), states=states))


def main(args: list[str] | None = None) -> int:
    return run_node("opponent_adapter", OpponentAdapterNode, args)


if __name__ == "__main__":
    sys.exit(main())
