"""opponent_adapter over real rclpy: a tracker's PoseArray, or one Odometry per car, becomes `opponents`."""

import time

import pytest
import rclpy
from geometry_msgs.msg import Point, Pose, PoseArray
from hybrid_planner_msgs.msg import VehicleStateArray
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from hybrid_planner_ros.nodes.common import LATEST_QOS, NodeStartupError
from hybrid_planner_ros.nodes.conversions import odometry_msg, s_to_stamp, yaw_to_quaternion
from hybrid_planner_ros.nodes.opponent_adapter import OpponentAdapterNode, odometry_id


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


class Harness:
    def __init__(self, **parameters):
        self.adapter = OpponentAdapterNode(parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
        self.node = Node("adapter_test_driver")
        self.out: list[VehicleStateArray] = []
        self.node.create_subscription(VehicleStateArray, "opponents", self.out.append, 100)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.adapter)
        self.executor.add_node(self.node)

    def spin(self, seconds=0.3):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_matched(self, publisher):
        deadline = time.monotonic() + 10
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        while self.adapter.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.executor.shutdown()
        self.adapter.destroy_node()
        self.node.destroy_node()


def pose_array(t_s, points, frame_id="map"):
    return PoseArray(
        header=Header(frame_id=frame_id, stamp=s_to_stamp(t_s)),
        poses=[Pose(position=Point(x=x, y=y), orientation=yaw_to_quaternion(0.3)) for x, y in points],
    )


def test_pose_arrays_become_states_with_speeds_from_consecutive_poses(ros):
    h = Harness(input="pose_array", ids=["rival", ""])
    try:
        tracks = h.node.create_publisher(PoseArray, "tracks", LATEST_QOS)
        h.wait_matched(tracks)
        tracks.publish(pose_array(1.0, [(0.0, 0.0), (10.0, 0.0)]))
        h.spin()
        assert h.out == []  # one array has no speeds: nothing passed on yet
        tracks.publish(pose_array(1.1, [(3.0, 4.0), (14.0, 0.0)]))  # 5 m and 4 m in 0.1 s
        h.spin()
        assert len(h.out) == 1
        states = h.out[0].states
        assert [s.id for s in states] == ["rival", "opp2"]
        assert [s.v for s in states] == pytest.approx([50.0, 40.0])
        assert (states[0].pose.position.x, states[0].pose.position.y) == (3.0, 4.0)
        assert not any(s.frenet_valid for s in states) and states[0].header.frame_id == "map"
        assert h.out[0].header.stamp == s_to_stamp(1.1)
        tracks.publish(pose_array(1.2, [(6.0, 8.0), (18.0, 0.0)], frame_id="lidar"))  # wrong frame: dropped
        h.spin()
        assert len(h.out) == 1
    finally:
        h.close()


def test_odometry_per_car_is_merged_and_old_cars_are_left_out(ros):
    h = Harness(input="odometry", odometry_topics=["/perception/opp1/odom", "/perception/opp2/odom"], max_age_s=0.5)
    try:
        first = h.node.create_publisher(Odometry, "/perception/opp1/odom", LATEST_QOS)
        second = h.node.create_publisher(Odometry, "/perception/opp2/odom", LATEST_QOS)
        h.wait_matched(first)
        h.wait_matched(second)
        first.publish(odometry_msg("base_link", "map", s_to_stamp(1.0), 1.0, 2.0, 0.1, 40.0))
        h.spin()
        second.publish(odometry_msg("base_link", "map", s_to_stamp(1.05), 5.0, 2.0, 0.1, 45.0))
        h.spin()
        assert [[(s.id, s.v) for s in m.states] for m in h.out] == [[("opp1", 40.0)], [("opp1", 40.0), ("opp2", 45.0)]]
        second.publish(odometry_msg("base_link", "map", s_to_stamp(2.0), 50.0, 2.0, 0.1, 45.0))  # opp1 last heard 1 s before
        h.spin()
        assert [s.id for s in h.out[-1].states] == ["opp2"] and h.out[-1].states[0].pose.position.x == 50.0
        first.publish(odometry_msg("base_link", "odom", s_to_stamp(2.05), 1.0, 2.0, 0.1, 40.0))  # wrong frame: dropped
        h.spin()
        assert len(h.out) == 3
    finally:
        h.close()


def test_bad_settings_stop_the_node_with_one_line(ros):
    with pytest.raises(NodeStartupError, match="input must be one of pose_array, odometry"):
        OpponentAdapterNode(parameter_overrides=[Parameter("input", value="lidar")])
    with pytest.raises(NodeStartupError, match="needs odometry_topics"):
        OpponentAdapterNode(parameter_overrides=[Parameter("input", value="odometry")])


def test_car_ids_from_topics():
    assert odometry_id("/perception/opp1/odom") == "opp1"
    assert odometry_id("rival") == "rival"
