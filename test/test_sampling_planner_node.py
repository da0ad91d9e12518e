"""sampling_planner over real rclpy: a state in, a Trajectory out; NaN, off-track, stale and missing inputs."""

import math
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped
from hybrid_planner_msgs.msg import Prediction, PredictionArray, Track, Trajectory
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS
from hybrid_planner_ros.nodes.conversions import (
    path_to_irp,
    predictions_from_msg,
    reference_to_track_msg,
    s_to_stamp,
    xy_to_path,
    yaw_to_quaternion,
)
from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode


def odometry(ref, s, d, v, t_s, dyaw=0.0, frame_id="map"):
    x, y = ref.to_cartesian(np.array([s]), np.array([d]))
    yaw = float(ref.heading(np.array([s]))[0]) + dyaw
    msg = Odometry(header=Header(frame_id=frame_id, stamp=s_to_stamp(t_s)), child_frame_id="ego")
    msg.pose.pose = Pose(position=Point(x=float(x[0]), y=float(y[0])), orientation=yaw_to_quaternion(yaw))
    msg.twist.twist.linear.x = v
    return msg


def irp_path(ref, s_start, d_offset, t_s, length_m=200.0):
    s = s_start + np.arange(0.0, length_m, 2.0)
    x, y = ref.to_cartesian(s, np.full(s.shape, d_offset))
    return xy_to_path(x, y, ref.heading(s), "map", s_to_stamp(t_s))


class Harness:
    """The planner node and a test node on one executor; collects Trajectory messages."""

    def __init__(self, parameters=()):
        values = {"ego_input": "odom", **dict(parameters)}
        self.planner = SamplingPlannerNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
        self.node = Node("planner_test_driver")
        self.track_pub = self.node.create_publisher(Track, "track", LATCHED_QOS)
        self.odom_pub = self.node.create_publisher(Odometry, "ego/odom", LATEST_QOS)
        self.irp_pub = self.node.create_publisher(Path, "irp", LATEST_QOS)
        self.pred_pub = self.node.create_publisher(PredictionArray, "predictions", LATEST_QOS)
        self.received = []
        self.node.create_subscription(Trajectory, "trajectory", self.received.append, LATEST_QOS)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.planner)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while not predicate() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def send_track(self, ref):
        self.track_pub.publish(reference_to_track_msg(ref, "map", Time()))
        assert self.spin_until(lambda: self.planner.reference is not None), "planner never got the track"

    def plan(self, msg, timeout_s=10.0):
        before = len(self.received)
        self.odom_pub.publish(msg)
        ok = self.spin_until(lambda: len(self.received) > before, timeout_s)
        return self.received[-1] if ok else None

    def close(self):
        self.executor.shutdown()
        self.planner.destroy_node()
        self.node.destroy_node()


class ConsoleLines:
    """The planner's log lines as its console (stderr, at the file descriptor) printed them. /rosout is not read:
    in a loaded CI run its first lines can be gone before a test's subscription matches."""

    def __init__(self, capfd, logger_name="sampling_planner"):
        self.capfd, self.tag, self.lines = capfd, f"[{logger_name}]:", []

    def __iter__(self):
        self.lines += [line for line in self.capfd.readouterr().err.splitlines() if self.tag in line]
        return iter(list(self.lines))


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_a_state_in_gives_a_trajectory_out(ros, yas):
    h = Harness()
    try:
        h.send_track(yas)
        traj = h.plan(odometry(yas, 100.0, 0.5, 40.0, 5.0))
        assert traj is not None
        assert traj.agent_id == "ego" and traj.header.frame_id == "map"
        assert traj.header.stamp == s_to_stamp(5.0)  # stamped with the state's time: lockstep matching
        assert len(traj.points) == 30 and traj.n_candidates == 1200 and 0 < traj.n_feasible <= 1200
        assert not traj.fallback
        s = np.array([p.s for p in traj.points])
        assert np.all(np.diff(s) > 0) and s[0] > 100.0
        x, y = yas.to_cartesian(s, np.array([p.d for p in traj.points]))
        np.testing.assert_allclose(x, [p.x for p in traj.points], atol=1e-6)
        assert all(math.isfinite(p.v) and p.v > 30.0 for p in traj.points)
    finally:
        h.close()


def test_no_track_means_no_plan(ros, yas):
    h = Harness()
    try:
        assert h.plan(odometry(yas, 100.0, 0.0, 40.0, 1.0), timeout_s=1.0) is None
    finally:
        h.close()


def test_nan_state_brakes_from_the_last_good_state(ros, yas):
    h = Harness()
    try:
        h.send_track(yas)
        good = h.plan(odometry(yas, 500.0, 0.0, 50.0, 1.0))
        assert good is not None and not good.fallback
        bad = odometry(yas, 500.0, 0.0, 50.0, 1.1)
        bad.pose.pose.position.x = float("nan")
        braking = h.plan(bad)
        assert braking is not None and braking.fallback
        v = np.array([p.v for p in braking.points])
        assert v[0] < 50.0 and np.all(np.diff(v) <= 1e-9)
        # Beyond 1 s without a valid state the last one is too old to brake from: nothing is published.
        stale = odometry(yas, 500.0, 0.0, 50.0, 2.5)
        stale.pose.pose.position.x = float("nan")
        assert h.plan(stale, timeout_s=1.0) is None
        assert h.plan(odometry(yas, 600.0, 0.0, 50.0, 2.6)) is not None  # a valid state plans again
    finally:
        h.close()


def test_off_track_state_brakes(ros, yas):
    h = Harness()
    try:
        h.send_track(yas)
        w_left = float(yas.interp(yas.w_left_m, np.array([800.0]))[0])
        traj = h.plan(odometry(yas, 800.0, w_left + 5.0, 45.0, 2.0))
        assert traj is not None and traj.fallback
        v = np.array([p.v for p in traj.points])
        assert np.all(np.diff(v) <= 1e-9) and v[-1] < 45.0
    finally:
        h.close()


def test_stale_or_missing_irp_means_w_strat_zero(ros, yas):
    h = Harness(parameters=[("planner.w_strat", 1e4), ("schedule.enabled", False)])
    try:
        h.send_track(yas)
        no_irp = h.plan(odometry(yas, 300.0, 0.0, 40.0, 10.0))
        assert no_irp is not None and no_irp.strategy_cost == 0.0
        h.irp_pub.publish(irp_path(yas, 300.0, 3.0, t_s=10.0))
        h.spin_until(lambda: h.planner.irp_msg is not None, 5.0)
        fresh = h.plan(odometry(yas, 300.0, 0.0, 40.0, 10.05))
        assert fresh is not None and fresh.strategy_cost > 0.0
        # The IRP pulls the plan towards d = 3 m.
        assert fresh.points[-1].d > no_irp.points[-1].d + 0.5
        stale = h.plan(odometry(yas, 300.0, 0.0, 40.0, 12.0))  # IRP now 2 s old
        assert stale is not None and stale.strategy_cost == 0.0
        assert stale.points[-1].d == pytest.approx(no_irp.points[-1].d, abs=1e-6)
    finally:
        h.close()


def test_irp_path_converts_to_offsets_across_the_finish_line(yas):
    msg = irp_path(yas, yas.length_m - 50.0, -1.5, t_s=0.0, length_m=120.0)
    irp = path_to_irp(msg, yas)
    assert np.all(np.diff(irp.s_m) > 0) and irp.s_m[-1] > yas.length_m
    np.testing.assert_allclose(irp.d_m, -1.5, atol=1e-6)
    with pytest.raises(ValueError, match="at least 2 poses"):
        path_to_irp(Path(poses=[PoseStamped()]), yas)


def test_prediction_times_are_relative_to_the_ego_state():
    msg = PredictionArray(header=Header(stamp=s_to_stamp(10.2)))
    msg.predictions = [Prediction(id="opp1", dt=0.1, t=[0.0, 0.1, 0.2], s=[5.0, 6.0, 7.0], d=[0.0, 0.0, 0.0])]
    pred = predictions_from_msg(msg, ego_time_s=10.0)
    np.testing.assert_allclose(pred.t_s, [[0.2, 0.3, 0.4]])
    assert predictions_from_msg(PredictionArray(), 0.0).n_opponents == 0


def test_a_car_moving_against_the_race_line_is_planned_from_rest_and_said_once(ros, yas, capfd):
    h = Harness()
    logs = ConsoleLines(capfd)
    try:
        h.send_track(yas)
        backwards = [h.plan(odometry(yas, 100.0 + k, 0.0, 20.0, 1.0 + 0.1 * k, dyaw=math.pi)) for k in range(3)]
        # from rest: 0.1 s in (the first point), s_dot is well under a metre per second, not the 20 m/s speed
        assert all(t is not None and t.points[0].s_dot < 0.5 for t in backwards)
        h.spin_until(lambda: any("against the race line" in m for m in logs), 3.0)
        assert sum("against the race line" in m for m in logs) == 1
    finally:
        h.close()


def test_odometry_in_another_frame_is_not_planned_and_said_once(ros, yas, capfd):
    """A localisation in its odom frame (or with no frame) is not the track's map frame: no plan from it,
    one error line per wrong frame, and planning goes on once the poses come in the map frame."""
    h = Harness()
    logs = ConsoleLines(capfd)
    try:
        h.send_track(yas)
        for k, frame in enumerate(("odom", "odom", "odom", "")):
            assert h.plan(odometry(yas, 100.0 + k, 0.0, 40.0, 1.0 + 0.1 * k, frame_id=frame), timeout_s=0.5) is None
        assert h.spin_until(lambda: sum("frame" in m for m in logs) >= 2, 10.0)
        wrong = [m for m in logs if "frame" in m]
        assert len(wrong) == 2 and "'odom'" in wrong[0] and "'map'" in wrong[0] and "''" in wrong[1]
        assert h.plan(odometry(yas, 110.0, 0.0, 40.0, 2.0)) is not None
    finally:
        h.close()


def test_odometry_in_odom_is_planned_through_the_transform_on_tf(ros, yas):
    """With map -> odom on /tf_static (a rotation and a shift), the pose in odom is moved into map: the
    trajectory is the one planned from the same pose sent in map."""
    import math

    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from hybrid_planner_ros.nodes.common import LATCHED_STATIC_QOS

    h = Harness()
    try:
        h.send_track(yas)
        in_map = odometry(yas, 300.0, 0.8, 45.0, 3.0)
        expected = h.plan(in_map)
        # odom sits at (120, -40) in map, turned by 30 degrees: p_map = R p_odom + t, so p_odom = R^T (p_map - t)
        angle, tx, ty = math.radians(30.0), 120.0, -40.0
        transform = TransformStamped(child_frame_id="odom")
        transform.header.frame_id = "map"
        transform.transform.translation.x, transform.transform.translation.y = tx, ty
        transform.transform.rotation = yaw_to_quaternion(angle)
        h.node.create_publisher(TFMessage, "/tf_static", LATCHED_STATIC_QOS).publish(TFMessage(transforms=[transform]))
        p = in_map.pose.pose.position
        dx, dy = p.x - tx, p.y - ty
        in_odom = odometry(yas, 300.0, 0.8, 45.0, 3.0, frame_id="odom")
        in_odom.pose.pose.position.x = math.cos(angle) * dx + math.sin(angle) * dy
        in_odom.pose.pose.position.y = -math.sin(angle) * dx + math.cos(angle) * dy
        yaw_map = float(yas.heading(np.array([300.0]))[0])
        in_odom.pose.pose.orientation = yaw_to_quaternion(yaw_map - angle)
        assert h.spin_until(lambda: "odom" in h.planner._hybrid_frame_tree.parents, 10.0)
        got = h.plan(in_odom)
        assert got is not None and got.header.frame_id == "map"
        np.testing.assert_allclose([(q.x, q.y, q.v) for q in got.points], [(q.x, q.y, q.v) for q in expected.points], atol=1e-6)
    finally:
        h.close()


def test_a_held_state_is_planned_once_its_wait_runs_out_by_a_timer_at_the_limit(ros, yas):
    """Lockstep with wait_for_predictions_s: a state whose predictions never come is planned when the wait
    runs out. The timer that ends it fires at the limit, not every few ms (each firing rebuilds rclpy's wait
    set), and follows a live change of the limit."""
    h = Harness({"wait_for_predictions_s": 0.3})
    try:
        h.send_track(yas)
        for k, limit in enumerate((0.3, 0.6)):
            if k:
                h.planner.set_parameters([Parameter("wait_for_predictions_s", value=limit)])
            started = time.monotonic()
            assert h.plan(odometry(yas, 500.0 + 10 * k, 0.0, 50.0, 1.0 + k)) is not None
            waited = time.monotonic() - started
            assert limit - 0.01 <= waited < limit + 0.25, waited
            assert h.planner.wait_timer.timer_period_ns == int(limit * 1e9)
    finally:
        h.close()
