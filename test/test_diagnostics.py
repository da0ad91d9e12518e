"""/diagnostics over real rclpy: input ages and rates, counters, latency, facts and the last error."""

import math
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
from test_sampling_planner_node import Harness, odometry


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def values(status: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in status.values}


def next_status(executor, inbox: list, name: str, timeout_s: float = 5.0) -> DiagnosticStatus:
    """The next DiagnosticStatus named ``name`` that arrives after this call."""
    before = len(inbox)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        for array in inbox[before:]:
            for status in array.status:
                if status.name == name:
                    return status
    raise AssertionError(f"no /diagnostics from {name} in {timeout_s} s")


def test_the_planner_reports_inputs_plans_latency_and_its_last_error(ros, yas):
    h = Harness()
    inbox = []
    h.node.create_subscription(DiagnosticArray, "/diagnostics", inbox.append, 50)
    try:
        first = next_status(h.executor, inbox, "/sampling_planner")
        assert first.level == DiagnosticStatus.WARN and "no ego" in first.message
        assert values(first)["ego age [s]"] == "never"
        h.send_track(yas)
        for k in range(5):
            assert h.plan(odometry(yas, 500.0 + 5 * k, 0.0, 50.0, 1.0 + 0.1 * k)) is not None
        status = next_status(h.executor, inbox, "/sampling_planner")
        v = values(status)
        assert int(v["plans"]) == 5 and float(v["ego age [s]"]) < 1.5 and float(v["latency median [ms]"]) > 0.0
        assert v["track"].startswith("YasMarina") and v["predictions age [s]"] == "never"
        assert status.level == DiagnosticStatus.WARN and "no predictions" in status.message  # never came: a warning, not an error
        bad = odometry(yas, 530.0, 0.0, 50.0, 1.6)
        bad.pose.pose.position.x = math.nan
        assert h.plan(bad) is not None  # braking from the last good state
        status = next_status(h.executor, inbox, "/sampling_planner")
        v = values(status)
        assert status.level == DiagnosticStatus.ERROR and "invalid ego state" in status.message
        assert "invalid ego state" in v["last error"] and int(v["braking"]) == 1
    finally:
        h.close()


def test_irp_inference_and_prediction_report_their_model_and_inputs(ros):
    executor = SingleThreadedExecutor()
    irp = IRPInference(parameter_overrides=[Parameter("use_sim_time", value=True)])
    prediction = OpponentPredictionNode()
    listener = Node("diagnostics_listener")
    inbox = []
    listener.create_subscription(DiagnosticArray, "/diagnostics", inbox.append, 50)
    for node in (irp, prediction, listener):
        executor.add_node(node)
    try:
        status = next_status(executor, inbox, "/irp_inference")
        v = values(status)
        assert v["model"].endswith("game_model.pt") and v["ego age [s]"] == "never" and v["opponents age [s]"] == "never"
        assert status.level == DiagnosticStatus.WARN
        status = next_status(executor, inbox, "/opponent_prediction")
        assert values(status)["opponents rate [Hz]"] == "0.0"
    finally:
        executor.shutdown()
        for node in (irp, prediction, listener):
            node.destroy_node()


def test_track_server_recorder_and_simulator_report_too(ros, tmp_path):
    """Every node of the graph is on /diagnostics: the track it serves, the messages recorded, the episode."""
    from hybrid_planner_ros.nodes.recorder import Recorder
    from hybrid_planner_ros.nodes.simulator import SimulatorNode
    from hybrid_planner_ros.nodes.track_server import TrackServer

    executor = SingleThreadedExecutor()
    track = TrackServer()
    recorder = Recorder(parameter_overrides=[Parameter("output", value=str(tmp_path / "bag")), Parameter("topics", value=["/track"])])
    simulator = SimulatorNode(executor=executor, parameter_overrides=[Parameter("scenario", value="T1")])
    listener = Node("diagnostics_listener")
    inbox = []
    listener.create_subscription(DiagnosticArray, "/diagnostics", inbox.append, 50)
    nodes = (track, recorder, simulator, listener)
    for node in nodes:
        executor.add_node(node)
    try:
        assert values(next_status(executor, inbox, "/track_server"))["track"] == "YasMarina"
        deadline = time.monotonic() + 10.0
        while "messages" not in values(status := next_status(executor, inbox, "/recorder")) and time.monotonic() < deadline:
            pass  # the recorder discovers /track, subscribes and writes the latched message
        assert int(values(status)["messages"]) >= 1 and values(status)["bag"] == str(tmp_path / "bag")
        status = next_status(executor, inbox, "/simulator")
        assert values(status)["scenario"] == "t1_defence" and values(status)["ego trajectory age [s]"] == "never"
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()


def prediction_and_listener():
    """opponent_prediction and a node that keeps every /diagnostics message in ``inbox``, on one executor."""
    prediction = OpponentPredictionNode(parameter_overrides=[Parameter("use_sim_time", value=True)])
    listener = Node("listener")
    executor = SingleThreadedExecutor()
    for node in (prediction, listener):
        executor.add_node(node)
    inbox: list = []
    listener.create_subscription(DiagnosticArray, "/diagnostics", inbox.append, 50)
    return prediction, listener, executor, inbox


def test_an_endpoint_that_cannot_talk_to_a_node_is_a_warning_without_rclpys_event_handlers(ros):
    """nodes/endpoints.py: the graph's nodes have no default QoS event handlers in their wait sets, and the
    health check finds what those handlers would have logged: another node's publisher with incompatible QoS
    or another type on an input, and a subscriber that the node's publishers cannot reach."""
    from hybrid_planner_msgs.msg import VehicleStateArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    prediction, listener, executor, inbox = prediction_and_listener()
    team = rclpy.Context()  # a participant of its own: one process refuses a second type on a topic
    rclpy.init(context=team)
    other = Node("team_stack", context=team)
    try:
        assert not list(prediction.waitables)  # no event handler on any publisher or subscription
        status = next_status(executor, inbox, "/opponent_prediction")
        assert "publisher" not in status.message and "subscription" not in status.message
        other.create_publisher(VehicleStateArray, "opponents", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        other.create_publisher(String, "track", 1)
        other.create_subscription(String, "predictions", lambda _: None, 1)
        deadline = time.monotonic() + 10.0
        found = ""
        while time.monotonic() < deadline and found.count("/team_stack") < 3:
            found = next_status(executor, inbox, "/opponent_prediction").message
        assert "publisher /team_stack on /opponents: incompatible QoS (Best effort publisher and reliable subscription)" in found
        assert "publisher /team_stack on /track: type std_msgs/msg/String, this node's is hybrid_planner_msgs/msg/Track" in found
        assert "subscription /team_stack on /predictions: type std_msgs/msg/String" in found
        assert next_status(executor, inbox, "/opponent_prediction").level >= DiagnosticStatus.WARN
        assert len(prediction.health.endpoints.reported) == 3  # each logged once, however many periods it lasts
    finally:
        other.destroy_node()
        rclpy.try_shutdown(context=team)
        for node in (prediction, listener):
            executor.remove_node(node)
            node.destroy_node()


def test_a_node_reports_its_publishers_matches_as_they_change_and_the_simulator_reads_them(ros):
    """Health's ``matched`` fact, which the simulator waits on before its first step instead of a blind settle:
    each publisher's matched subscriptions, reported at once when a subscriber matches."""
    from hybrid_planner_msgs.msg import PredictionArray

    from hybrid_planner_ros.nodes.simulator import NodeReports

    prediction, listener, executor, inbox = prediction_and_listener()
    reports = NodeReports(expected=[])  # a node that is not managed reports its matches too
    listener.create_subscription(DiagnosticArray, "/diagnostics", reports.on_diagnostics, 50)
    try:
        matched = values(next_status(executor, inbox, "/opponent_prediction"))["matched"]
        assert "/predictions=0" in matched.split(";")
        started = time.monotonic()
        listener.create_subscription(PredictionArray, "predictions", lambda _: None, 1)
        deadline = started + 10.0
        while time.monotonic() < deadline and reports.matched.get("/opponent_prediction", {}).get("/predictions") != 1:
            executor.spin_once(timeout_sec=0.01)
        assert reports.matched["/opponent_prediction"]["/predictions"] == 1
        assert time.monotonic() - started < 0.9  # at once, not at the next 1 s report
        assert not reports.unmatched(["/opponent_prediction"], listener.count_subscribers)
        assert reports.unmatched(["/opponent_prediction"], lambda topic: 2 if topic == "/predictions" else 0) == [
            "/opponent_prediction's publisher of /predictions matched 1 of 2 subscriptions"
        ]
        assert reports.unmatched(["/irp_inference"], listener.count_subscribers) == ["/irp_inference has not reported its publishers"]
    finally:
        for node in (prediction, listener):
            executor.remove_node(node)
            node.destroy_node()


def test_the_simulator_waits_on_the_publishers_of_its_wait_for_topics_too(ros):
    """A graph started by hand (autostart nodes, no manage_nodes) names the topics it needs in wait_for_topics:
    their publishers are the nodes whose matches the simulator waits for."""
    from hybrid_planner_ros.nodes.simulator import SimulatorNode

    prediction, listener, executor, _ = prediction_and_listener()
    sim = SimulatorNode(executor=executor, parameter_overrides=[Parameter("wait_for_topics", value="predictions")])
    executor.add_node(sim)
    try:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not sim.publishers_of(sim.wait_for_topics):
            executor.spin_once(timeout_sec=0.05)
        assert sim.publishers_of(sim.wait_for_topics) == {"/opponent_prediction"}
        assert sim.publishers_of(["no_such_topic"]) == set()
    finally:
        for node in (prediction, listener, sim):
            executor.remove_node(node)
            node.destroy_node()
