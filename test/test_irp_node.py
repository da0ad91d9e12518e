"""irp_inference over real rclpy: 20 Hz on sim time, race line without opponents, clear model errors."""

import subprocess
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from hybrid_planner_msgs.msg import StrategyParams, Track, VehicleState, VehicleStateArray
from nav_msgs.msg import Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from conftest import executable
from hybrid_planner_ros.game.irp import THETA_HIGH, THETA_LOW
from hybrid_planner_ros.game.model import GameModel
from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS
from hybrid_planner_ros.nodes.conversions import path_to_irp, reference_to_track_msg, s_to_stamp, vehicle_state_msg
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.planning.types import FrenetState


def state(ref, agent, s, d, v, t_s):
    x, y = ref.to_cartesian(np.array([s]), np.array([d]))
    yaw = float(ref.heading(np.array([s]))[0])
    return vehicle_state_msg(agent, "map", s_to_stamp(t_s), x[0], y[0], yaw, v, 0.0, FrenetState(s, v, 0.0, d, 0.0, 0.0))


def drive(ref, node_params, opponents, seconds=2.0):
    """Step /clock by 0.05 s with an ego state per step; collect IRP and StrategyParams."""
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        irp_node = IRPInference(parameter_overrides=[Parameter(k, value=v) for k, v in {"use_sim_time": True, **node_params}.items()])
        driver = Node("irp_test_driver")
        clock = driver.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        track = driver.create_publisher(Track, "track", LATCHED_QOS)
        ego_pub = driver.create_publisher(VehicleState, "ego/state", LATEST_QOS)
        opp_pub = driver.create_publisher(VehicleStateArray, "opponents", LATEST_QOS)
        irps, params = [], []
        driver.create_subscription(Path, "irp", irps.append, QoSProfile(depth=100))
        driver.create_subscription(StrategyParams, "strategy", params.append, QoSProfile(depth=100))
        for node in (irp_node, driver):
            executor.add_node(node)
        track.publish(reference_to_track_msg(ref, "map", Time()))
        deadline = time.monotonic() + 10
        while (irp_node.reference is None or irp_pub_unmatched(irp_node)) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for k in range(int(seconds / 0.05) + 1):
            t = k * 0.05
            clock.publish(Clock(clock=s_to_stamp(t)))
            opp_pub.publish(
                VehicleStateArray(header=Header(stamp=s_to_stamp(t)), states=[state(ref, a, s + v * t, d, v, t) for a, s, d, v in opponents])
            )
            ego_pub.publish(state(ref, "ego", 1000.0 + 45.0 * t, 0.0, 45.0, t))
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.005)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.02)
        executor.shutdown()
        irp_node.destroy_node()
        driver.destroy_node()
        return irps, params
    finally:
        rclpy.try_shutdown()


def irp_pub_unmatched(node):
    return node.irp_pub.get_subscription_count() == 0


@pytest.mark.parametrize("sync_state", [True, False])  # on the ego states of the tick grid, or on a sim-time timer
def test_race_line_irp_at_20hz_in_sim_time_without_opponents(yas, sync_state):
    irps, params = drive(yas, {"raceline_only": True, "sync_state": sync_state}, opponents=[])
    stamps = sorted({m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in irps})
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert 19.0 <= rate <= 21.0 and len(stamps) >= 38
    irp = path_to_irp(irps[-1], yas)
    np.testing.assert_allclose(irp.d_m, 0.0, atol=1e-6)
    assert params[-1].raceline_only


def test_model_solves_theta_within_the_ranges_and_shifts_the_irp(yas, tmp_path):
    model_file = GameModel.create(seed=1).save(tmp_path / "model.pt")
    # A slower opponent 25 m ahead, 1.5 m to the left: the overtaking term (amplitude p_amp >= 0.1) shifts the IRP.
    irps, params = drive(yas, {"model_file": str(model_file), "sync_state": True}, opponents=[("opp1", 1025.0, 1.5, 40.0)], seconds=1.0)
    assert params and not params[-1].raceline_only
    theta = np.array([params[-1].p_vel, params[-1].p_amp, params[-1].p_decay, params[-1].p_block])
    assert np.all(theta >= THETA_LOW - 1e-9) and np.all(theta <= THETA_HIGH + 1e-9)
    assert max(p.iterations for p in params) >= 1 and all(p.iterations <= 20 for p in params)  # warm starts may need none
    assert params[-1].solve_time_ms > 0
    assert np.max(np.abs(path_to_irp(irps[-1], yas).d_m)) > 0.01


@pytest.mark.parametrize("content", [None, b"not a torch file"])
def test_missing_or_broken_model_stops_the_node_with_one_line(tmp_path, content):
    model = tmp_path / "model.pt"
    if content is not None:
        model.write_bytes(content)
    result = subprocess.run([executable("irp_inference"), "--ros-args", "-p", f"model_file:={model}"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("irp_inference: error:") and str(model) in lines[0]
    assert "raceline_only" in lines[0]


def test_the_guidance_engine_is_built_when_the_track_arrives(yas, tmp_path):
    """The engine (and with it the compiled ascent and IRP, seconds on a cold numba cache) is ready when the node
    reports its track built, before the first state: built at the first solve, a fresh checkout's first race
    lost its first states' guidance to the compilation (strategy timeouts, and another race)."""
    model_file = GameModel.create(seed=1).save(tmp_path / "model.pt")
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        irp_node = IRPInference(parameter_overrides=[Parameter("model_file", value=str(model_file))])
        driver = Node("irp_engine_test_driver")
        track = driver.create_publisher(Track, "track", LATCHED_QOS)
        for node in (irp_node, driver):
            executor.add_node(node)
        assert irp_node.engine is None
        track.publish(reference_to_track_msg(yas, "map", Time()))
        deadline = time.monotonic() + 20
        while irp_node.reference is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert irp_node.reference is not None and irp_node.engine is not None and irp_node.engine.model is not None
        executor.shutdown()
        irp_node.destroy_node()
        driver.destroy_node()
    finally:
        rclpy.try_shutdown()
