"""The custom interfaces import and round-trip through rclpy serialization; conversions are lossless."""

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from hybrid_planner_msgs.msg import (
    Prediction,
    PredictionArray,
    StrategyParams,
    Track,
    Trajectory,
    TrajectoryPoint,
    VehicleState,
    VehicleStateArray,
)
from hybrid_planner_ros.nodes.conversions import (
    bounds_to_markers,
    quaternion_to_yaw,
    reference_to_path,
    reference_to_track_msg,
    track_msg_to_reference,
    yaw_to_quaternion,
)


def test_trajectory_round_trips_through_cdr():
    msg = Trajectory(
        agent_id="ego",
        cost=12.5,
        strategy_cost=3.0,
        n_candidates=1200,
        n_feasible=870,
        n_removed_curvature=10,
        n_removed_bounds=300,
        n_removed_acceleration=20,
        fallback=False,
        planning_time_ms=2.5,
    )
    msg.header.frame_id = "map"
    msg.header.stamp = Time(sec=12, nanosec=500)
    msg.points = [TrajectoryPoint(t=0.1 * i, s=100.0 + i, d=-0.5, x=1.0 * i, y=2.0, yaw=0.3, kappa=0.01, v=50.0, a=-1.0) for i in range(30)]
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 30 * 9 * 8
    back = deserialize_message(data, Trajectory)
    assert back == msg


@pytest.mark.parametrize(
    "msg",
    [
        VehicleStateArray(states=[VehicleState(id="opp1", v=45.0, s=10.0, d=1.0), VehicleState(id="opp2", s_dot=3.0)]),
        PredictionArray(
            predictions=[Prediction(id="opp1", dt=0.1, t=[0.0, 0.1], s=[1.0, 2.0], d=[0.0, 0.1], x=[1.0, 2.0], y=[0.0, 0.0], v=[10.0, 10.0])]
        ),
        StrategyParams(p_vel=1.05, p_amp=0.5, p_decay=0.1, p_block=0.7, potential=33.0, iterations=20, solve_time_ms=1.2, raceline_only=False),
    ],
)
def test_other_interfaces_round_trip(msg):
    assert deserialize_message(serialize_message(msg), type(msg)) == msg


def test_track_message_round_trips_to_the_same_reference(yas):
    msg = reference_to_track_msg(yas, "map", Time(sec=1))
    back = deserialize_message(serialize_message(msg), Track)
    ref = track_msg_to_reference(back)
    for name in ("s_m", "x_m", "y_m", "yaw_rad", "kappa_1pm", "w_left_m", "w_right_m", "v_ref_mps"):
        np.testing.assert_array_equal(getattr(ref, name), getattr(yas, name))
    assert ref.length_m == yas.length_m and ref.name == "YasMarina"
    x, y = yas.to_cartesian(np.array([100.0, 2000.0]), np.array([1.0, -2.0]))
    np.testing.assert_allclose(ref.to_frenet(x, y), yas.to_frenet(x, y))


def test_a_broken_track_message_is_a_value_error(yas):
    msg = reference_to_track_msg(yas, "map", Time())
    msg.kappa = msg.kappa[:-1]
    with pytest.raises(ValueError, match="kappa_1pm"):
        track_msg_to_reference(msg)


def test_path_and_markers_describe_the_closed_race_line(yas):
    path = reference_to_path(yas, "map", Time())
    assert len(path.poses) == yas.n + 1 and path.header.frame_id == "map"
    assert path.poses[0].pose.position == path.poses[-1].pose.position
    assert quaternion_to_yaw(path.poses[10].pose.orientation) == pytest.approx(yas.yaw_rad[10])
    markers = bounds_to_markers(yas, "map", Time())
    assert [m.id for m in markers.markers] == [0, 1]
    left = markers.markers[0].points[100]
    s, d = yas.to_frenet(left.x, left.y, s_hint_m=yas.s_m[100])
    assert float(d) == pytest.approx(yas.w_left_m[100], abs=1e-6)


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.5, 3.1])
def test_quaternion_yaw_round_trip(yaw):
    assert quaternion_to_yaw(yaw_to_quaternion(yaw)) == pytest.approx(math.atan2(math.sin(yaw), math.cos(yaw)))


def test_game_states_from_messages_survive_nan_frenet_fields(yas):
    """A VehicleState that claims an exact Frenet state but carries s = NaN is projected from its pose (it used
    to end irp_inference with an IndexError); a state with a NaN pose is skipped by name."""
    from hybrid_planner_msgs.msg import VehicleStateArray

    from hybrid_planner_ros.nodes.conversions import agent_state_from_pose, agent_states_from_msg, pose_from_vehicle_state, vehicle_state_msg
    from hybrid_planner_ros.planning.types import FrenetState

    x, y = yas.to_cartesian(np.array([500.0]), np.array([1.0]))
    yaw = float(yas.heading(np.array([500.0]))[0])
    good = vehicle_state_msg("opp1", "map", Time(sec=1), x[0], y[0], yaw, 40.0, 0.0, FrenetState(500.0, 40.0, 0.0, 1.0, 0.0, 0.0))
    bad_s = vehicle_state_msg("opp2", "map", Time(sec=1), x[0], y[0], yaw, 40.0, 0.0, FrenetState(500.0, 40.0, 0.0, 1.0, 0.0, 0.0))
    bad_s.s = float("nan")
    agent = agent_state_from_pose(pose_from_vehicle_state(bad_s), yas)
    assert agent.s_m == pytest.approx(500.0, abs=1e-6) and agent.d_m == pytest.approx(1.0, abs=1e-6) and agent.v_mps == 40.0
    bad_pose = vehicle_state_msg("opp3", "map", Time(sec=1), x[0], y[0], yaw, 40.0, 0.0, FrenetState(500.0, 40.0, 0.0, 1.0, 0.0, 0.0))
    bad_pose.pose.position.x, bad_pose.frenet_valid = float("nan"), False
    agents, skipped = agent_states_from_msg(VehicleStateArray(states=[good, bad_s, bad_pose]), yas)
    assert len(agents) == 2 and skipped == ["opp3"]


@pytest.mark.parametrize("frame", ["", "m", "map", "mapp", "odom1", "abcdefgh", "world_frame_x"])
@pytest.mark.parametrize("n", [0, 1, 2, 126])
def test_path_bytes_interoperate_with_rclpy_serialisation(frame, n):
    """Every alignment case: our bytes deserialise to the same Path in rclpy, rclpy's bytes read back as arrays."""
    from nav_msgs.msg import Path

    from hybrid_planner_ros.nodes.cdr import path_cdr, path_points_from_cdr
    from hybrid_planner_ros.nodes.conversions import xy_to_path

    rng = np.random.default_rng(n + len(frame))
    x, y, yaw = rng.normal(size=(3, n)) * 100.0
    msg = xy_to_path(x, y, yaw, frame, Time(sec=12, nanosec=345))
    ours = path_cdr(x, y, yaw, frame, 12, 345)
    assert deserialize_message(ours, Path) == msg
    points = path_points_from_cdr(serialize_message(msg))
    assert (points.frame_id, points.sec, points.nanosec) == (frame, 12, 345)
    np.testing.assert_array_equal(points.x_m, x)
    np.testing.assert_array_equal(points.y_m, y)
    np.testing.assert_allclose(np.angle(np.exp(1j * (points.yaw_rad - yaw))), 0.0, atol=1e-12)


def _random_plan(n: int, rng: np.random.Generator, fallback: bool):
    from hybrid_planner_ros.planning.types import CheckCounts, PlanResult

    columns = rng.normal(size=(13, n)) * 50.0
    names = ("t_s", "s_m", "s_dot_mps", "s_ddot_mps2", "d_m", "d_dot_mps", "d_ddot_mps2", "x_m", "y_m", "yaw_rad", "kappa_1pm", "v_mps", "ax_mps2")
    arrays = dict(zip(names, columns))
    counts = CheckCounts(*(int(c) for c in rng.integers(0, 2000, 5)))
    return PlanResult(**arrays, ay_mps2=arrays["v_mps"] ** 2 * arrays["kappa_1pm"], cost=float(rng.normal()), strategy_cost=float(rng.normal()),
                      counts=counts, fallback=fallback, braking=False, index=-1)  # fmt: skip


@pytest.mark.parametrize("agent", ["", "e", "ego", "car1", "opp_12", "abcdefgh", "a_longer_agent_id"])
@pytest.mark.parametrize("frame, n", [("map", 31), ("", 2), ("m", 0), ("odom1", 1), ("world_frame_x", 31)])
def test_trajectory_bytes_are_rclpys_and_read_back_as_the_message_does(agent, frame, n):
    """Every alignment case of the two strings and the points: the bytes the planner publishes raw are rclpy's
    serialisation of plan_to_trajectory_msg (the same length, and rclpy reads them as that message; rclpy leaves
    its padding bytes unset, so those are not compared), rclpy's bytes read back as arrays, and the simulator's
    reading gives the plan that trajectory_msg_to_plan gives of the message."""
    from hybrid_planner_ros.nodes.cdr import trajectory_from_cdr
    from hybrid_planner_ros.nodes.conversions import (
        header_stamp_s,
        plan_to_trajectory_bytes,
        plan_to_trajectory_msg,
        trajectory_bytes_to_plan,
        trajectory_msg_to_plan,
    )

    rng = np.random.default_rng(n + 7 * len(agent) + len(frame))
    plan = _random_plan(n, rng, fallback=bool(len(agent) % 2))
    stamp = Time(sec=12, nanosec=345_000_000)
    msg = plan_to_trajectory_msg(plan, agent, frame, stamp, 1.25)
    ours = plan_to_trajectory_bytes(plan, agent, frame, stamp, 1.25)
    theirs = serialize_message(msg)
    assert len(ours) == len(theirs) and deserialize_message(ours, Trajectory) == msg
    fields = trajectory_from_cdr(theirs)
    assert (fields.agent_id, fields.frame_id, fields.sec, fields.nanosec, fields.planning_time_ms) == (agent, frame, 12, 345_000_000, 1.25)
    assert header_stamp_s(ours) == 12.345
    if n < 2:
        for reader in (trajectory_msg_to_plan, lambda m: trajectory_bytes_to_plan(serialize_message(m))[1]):
            with pytest.raises(ValueError, match="at least 2 points"):
                reader(msg)
        return
    expected = trajectory_msg_to_plan(msg)
    stamp_s, got = trajectory_bytes_to_plan(theirs)
    np.testing.assert_array_equal(trajectory_bytes_to_plan(ours)[1].x_m, expected.x_m)
    assert stamp_s == 12.345
    for name in ("t_s", "s_m", "d_m", "x_m", "y_m", "yaw_rad", "kappa_1pm", "v_mps", "ax_mps2", "ay_mps2", "s_dot_mps", "d_ddot_mps2"):
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name))
    assert (got.cost, got.strategy_cost, got.counts, got.fallback) == (expected.cost, expected.strategy_cost, expected.counts, expected.fallback)
    assert got.counts == plan.counts


def test_trajectory_bytes_that_are_no_trajectory_or_hold_non_finite_points_are_refused():
    from hybrid_planner_ros.nodes.conversions import header_stamp_s, plan_to_trajectory_bytes, trajectory_bytes_to_plan

    plan = _random_plan(31, np.random.default_rng(3), fallback=False)
    good = plan_to_trajectory_bytes(plan, "ego", "map", Time(sec=1), 1.0)
    for garbage in (b"", b"\x00\x01\x00\x00", good[:40], good[:-9], b"\x01\x00" + good[2:]):
        with pytest.raises(ValueError):
            trajectory_bytes_to_plan(garbage)
    assert math.isnan(header_stamp_s(b"\x00\x01\x00\x00"))
    plan.v_mps[4] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        trajectory_bytes_to_plan(plan_to_trajectory_bytes(plan, "ego", "map", Time(sec=1), 1.0))


def test_path_bytes_with_mixed_pose_frames_and_garbage():
    from nav_msgs.msg import Path
    from std_msgs.msg import Header

    from hybrid_planner_ros.nodes.cdr import path_points_from_cdr
    from hybrid_planner_ros.nodes.conversions import path_points_from_bytes, xy_to_path

    msg = xy_to_path(np.arange(3.0), np.ones(3), np.zeros(3), "map", Time(sec=1))
    msg.poses[2].header = Header(frame_id="a_longer_frame")  # xy_to_path shares one Header object
    data = serialize_message(msg)
    assert path_points_from_cdr(data) is None  # the array reader declines ...
    np.testing.assert_array_equal(path_points_from_bytes(data).x_m, [0.0, 1.0, 2.0])  # ... and rclpy reads it
    for garbage in (b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00\x01\x02\x03", serialize_message(Path())[:-2]):
        with pytest.raises(ValueError):
            path_points_from_bytes(garbage)


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("s", 2.2e215, "not on a lap"),
        ("v", 1e6, "not a car's"),
        ("d", 500.0, "not a car's"),
        ("s_dot", 1e9, "not a car's"),
        ("d_ddot", 1e17, "not a car's"),
    ],
)
def test_states_no_car_can_have_are_refused_like_non_finite_ones(yas, field, value, words):
    from hybrid_planner_ros.nodes.conversions import agent_state_from_pose, frenet_from_pose, pose_from_vehicle_state

    msg = VehicleState(id="x", v=40.0, s=100.0, d=0.5, s_dot=40.0, frenet_valid=True)
    x, y = yas.to_cartesian(np.array([100.0]), np.array([0.5]))
    msg.pose.position.x, msg.pose.position.y = float(x[0]), float(y[0])
    assert frenet_from_pose(pose_from_vehicle_state(msg), yas).s_m == 100.0
    setattr(msg, field, value)
    with pytest.raises(ValueError, match=words):
        agent_state_from_pose(pose_from_vehicle_state(msg), yas)


@pytest.mark.parametrize("where", ["y = 1e308", "x = -1e308", "150 m east of the map"])
def test_a_pose_far_off_the_map_is_refused_before_it_is_projected(yas, where):
    """Found by test_fault_messages: y = 1e308 with a hint took the projection's Newton steps to s = -inf."""
    from hybrid_planner_ros.nodes.conversions import agent_state_from_pose, pose_from_vehicle_state

    on_track = float(yas.x_m[100]), float(yas.y_m[100])
    far = {
        "y = 1e308": (on_track[0], 1e308),
        "x = -1e308": (-1e308, on_track[1]),
        "150 m east of the map": (float(yas.x_m.max()) + 150.0, on_track[1]),
    }
    msg = VehicleState(id="x", v=40.0, s=100.0, frenet_valid=False)
    msg.pose.position.x, msg.pose.position.y = far[where]
    with pytest.raises(ValueError, match="not on this track"):
        agent_state_from_pose(pose_from_vehicle_state(msg), yas)
    msg.pose.position.x, msg.pose.position.y = on_track
    assert agent_state_from_pose(pose_from_vehicle_state(msg), yas).s_m == pytest.approx(float(yas.s_m[100]), abs=1e-6)


def test_an_unwrapped_exact_state_is_wrapped_onto_the_lap(yas):
    from hybrid_planner_ros.nodes.conversions import frenet_from_pose, pose_from_vehicle_state

    msg = VehicleState(id="x", v=40.0, s=yas.length_m + 12.5, d=0.5, s_dot=40.0, frenet_valid=True)
    assert frenet_from_pose(pose_from_vehicle_state(msg), yas).s_m == pytest.approx(12.5)


@pytest.mark.parametrize("frame", ["", "m", "map", "mapp", "odom1", "world_frame_x"])
@pytest.mark.parametrize("ids", [(), ("ego",), ("e", "opp1"), ("car_a", "b", "abcdefgh")])
def test_the_simulators_state_and_tf_bytes_are_rclpys_messages(frame, ids):
    """Every alignment case of the frame and the ids: the bytes the simulator publishes raw deserialise in rclpy
    to the messages that vehicle_state_msg and base_link_transform build, at rclpy's length."""
    from tf2_msgs.msg import TFMessage

    from hybrid_planner_ros.nodes.cdr import CarState, transforms_cdr, vehicle_state_array_cdr, vehicle_state_cdr
    from hybrid_planner_ros.nodes.conversions import base_link_transform, vehicle_state_msg
    from hybrid_planner_ros.planning.types import FrenetState
    from std_msgs.msg import Header

    rng = np.random.default_rng(len(frame) + 5 * len(ids))
    stamp = Time(sec=12, nanosec=345_000_000)
    values = rng.normal(size=(len(ids), 11)) * 50.0
    values[:, 7] = np.abs(values[:, 7])  # s_dot >= 0, as FrenetState holds it
    cars = [CarState(agent, *(float(v) for v in row)) for agent, row in zip(ids, values)]
    frenet = [FrenetState(c.s_m, c.s_dot_mps, c.s_ddot_mps2, c.d_m, c.d_dot_mps, c.d_ddot_mps2) for c in cars]
    messages = [vehicle_state_msg(c.agent_id, frame, stamp, c.x_m, c.y_m, c.yaw_rad, c.v_mps, c.a_mps2, f) for c, f in zip(cars, frenet)]
    for car, msg in zip(cars, messages):
        ours = vehicle_state_cdr(car, frame, 12, 345_000_000)
        assert len(ours) == len(serialize_message(msg)) and deserialize_message(ours, VehicleState) == msg
    array = VehicleStateArray(header=Header(frame_id=frame, stamp=stamp), states=messages)
    ours = vehicle_state_array_cdr(cars, frame, 12, 345_000_000)
    assert len(ours) == len(serialize_message(array)) and deserialize_message(ours, VehicleStateArray) == array
    tf = TFMessage(transforms=[base_link_transform(c.agent_id, frame, stamp, c.x_m, c.y_m, c.yaw_rad) for c in cars])
    ours = transforms_cdr([(f"{c.agent_id}/base_link", c.x_m, c.y_m, c.yaw_rad) for c in cars], frame, 12, 345_000_000)
    assert len(ours) == len(serialize_message(tf)) and deserialize_message(ours, TFMessage) == tf
