"""Random and extreme messages into the real nodes (issue 16): track_server, opponent_prediction,
irp_inference (with the shipped model) and sampling_planner (hybrid) on one executor in this process, fed
over DDS by a fuzzing publisher. Each example publishes an ego VehicleState and an opponents array drawn
by hypothesis (plausible states on the track, the same with one field made extreme, or anything at all) and
spins the graph; a callback that raised would raise out of the executor here. Afterwards every message the
nodes published is checked: no NaN or infinity in any numeric field."""

import math
import time

import numpy as np
import pytest
import rclpy
from hybrid_planner_msgs.msg import PredictionArray, StrategyParams, Trajectory, VehicleState, VehicleStateArray
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from hybrid_planner_ros.nodes.common import LATEST_QOS
from hybrid_planner_ros.nodes.conversions import s_to_stamp
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode
from hybrid_planner_ros.nodes.track_server import TrackServer
from hybrid_planner_ros.sim.runner import cached_reference

EXTREMES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 1e-300, 5e3, -5e3]
FIELDS = ("x", "y", "yaw", "v", "a", "yaw_rate", "s", "d", "s_dot", "s_ddot", "d_dot", "d_ddot")
anything = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def vehicle_states(draw, agent_id: str):
    """A state on Yas Marina's race-line frame (consistent pose and Frenet fields), then maybe one field
    made extreme, or every field drawn from all floats."""
    ref = cached_reference("YasMarina")
    kind = draw(st.sampled_from(["plausible", "one_extreme", "anything"]))
    s = draw(st.floats(0.0, ref.length_m - 1e-6))
    d = draw(st.floats(-4.0, 4.0))
    x, y = ref.to_cartesian(np.array([s]), np.array([d]))
    values = {
        "x": float(x[0]),
        "y": float(y[0]),
        "yaw": float(ref.heading(np.array([s]))[0]) + draw(st.floats(-0.5, 0.5)),
        "v": draw(st.floats(-5.0, 90.0)),
        "a": draw(st.floats(-20.0, 15.0)),
        "yaw_rate": draw(st.floats(-1.0, 1.0)),
        "s": s,
        "d": d,
        "s_dot": draw(st.floats(-5.0, 90.0)),
        "s_ddot": draw(st.floats(-20.0, 15.0)),
        "d_dot": draw(st.floats(-5.0, 5.0)),
        "d_ddot": draw(st.floats(-5.0, 5.0)),
    }
    if kind == "one_extreme":
        values[draw(st.sampled_from(FIELDS))] = draw(st.sampled_from(EXTREMES))
    elif kind == "anything":
        values = {name: draw(anything) for name in FIELDS}
    msg = VehicleState(
        id=agent_id,
        v=values["v"],
        a=values["a"],
        yaw_rate=values["yaw_rate"],
        s=values["s"],
        d=values["d"],
        s_dot=values["s_dot"],
        s_ddot=values["s_ddot"],
        d_dot=values["d_dot"],
        d_ddot=values["d_ddot"],
        frenet_valid=draw(st.booleans()),
    )
    msg.header.frame_id = draw(st.sampled_from(["map", "map", "odom", ""]))
    msg.pose.position.x, msg.pose.position.y = values["x"], values["y"]
    yaw = values["yaw"]
    msg.pose.orientation.z, msg.pose.orientation.w = (math.sin(0.5 * yaw), math.cos(0.5 * yaw)) if math.isfinite(yaw) else (yaw, 1.0)
    return msg


class Harness(Node):
    """Publishes the drawn inputs; collects every output of the nodes."""

    def __init__(self):
        super().__init__("fault_harness")
        self.ego_pub = self.create_publisher(VehicleState, "ego/state", LATEST_QOS)
        self.opp_pub = self.create_publisher(VehicleStateArray, "opponents", LATEST_QOS)
        self.outputs = {"trajectory": [], "trajectory_path": [], "irp": [], "strategy": [], "predictions": []}
        deep = QoSProfile(depth=1000)
        for topic, kind in (
            ("trajectory", Trajectory),
            ("trajectory_path", Path),
            ("irp", Path),
            ("strategy", StrategyParams),
            ("predictions", PredictionArray),
        ):
            self.create_subscription(kind, topic, self.outputs[topic].append, deep)


def numbers(value, name=""):
    """Every numeric leaf of a message, as (dotted name, value)."""
    if hasattr(value, "get_fields_and_field_types"):
        for field in value.get_fields_and_field_types():
            yield from numbers(getattr(value, field), f"{name}.{field}")
    elif isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == "array":
        for k, item in enumerate(value):
            yield from numbers(item, f"{name}[{k}]")
    elif isinstance(value, float):
        yield name, value


@pytest.fixture(scope="module")
def graph():
    rclpy.init()
    executor = SingleThreadedExecutor()
    nodes = [
        TrackServer(parameter_overrides=[Parameter("track", value="YasMarina")]),
        OpponentPredictionNode(),
        IRPInference(),
        SamplingPlannerNode(parameter_overrides=[Parameter("mode", value="hybrid")]),
    ]
    harness = Harness()
    for node in nodes + [harness]:
        executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while any(n.reference is None for n in nodes[1:]) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert all(n.reference is not None for n in nodes[1:]), "the nodes never got the track"
    yield executor, harness
    executor.shutdown()
    for node in nodes + [harness]:
        node.destroy_node()
    rclpy.try_shutdown()


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(ego=vehicle_states("ego"), opponents=st.lists(vehicle_states("opp"), max_size=4))
def test_no_message_crashes_a_node(graph, ego, opponents):
    executor, harness = graph
    stamp = s_to_stamp(time.time())
    ego.header.stamp = stamp
    array = VehicleStateArray(states=opponents)
    array.header.stamp = stamp
    for k, state in enumerate(array.states):
        state.id, state.header.stamp = f"opp{k}", stamp
    harness.opp_pub.publish(array)
    harness.ego_pub.publish(ego)
    end = time.monotonic() + 0.08
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)  # an exception in any node's callback comes out here


def test_no_published_field_is_nan_or_infinite(graph):
    executor, harness = graph
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    outputs = harness.outputs
    assert outputs["trajectory"] and outputs["predictions"] and outputs["strategy"] and outputs["irp"], {k: len(v) for k, v in outputs.items()}
    for topic, messages in outputs.items():
        for msg in messages:
            bad = [(name, v) for name, v in numbers(msg) if not math.isfinite(v)]
            assert not bad, f"{topic}: {bad[:5]}"
