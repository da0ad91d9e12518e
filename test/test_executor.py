"""LeanExecutor runs what rclpy's SingleThreadedExecutor runs: messages in order, timers, services, clients,
parameter and lifecycle services, entities made or destroyed while it spins, tasks and futures; and a node with
waitables goes to rclpy's own implementation."""

import time

import pytest
import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import GetParameters
from rclpy.exceptions import InvalidHandle
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.node import Node
from std_msgs.msg import Int32

from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.executor import LeanExecutor


@pytest.fixture()
def ros():
    rclpy.init()
    executor = LeanExecutor()
    yield executor
    executor.shutdown()
    rclpy.try_shutdown()


def spin_until(executor, done, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not done():
        assert time.monotonic() < deadline, "timed out"
        executor.spin_once(timeout_sec=0.05)


def test_messages_arrive_in_order_on_the_lean_path(ros):
    node = QuietNode("lean_sub", start_parameter_services=False)
    got = []
    node.create_subscription(Int32, "lean_numbers", lambda m: got.append(m.data), 1000)
    pub = node.create_publisher(Int32, "lean_numbers", 1000)
    ros.add_node(node)
    spin_until(ros, lambda: pub.get_subscription_count() > 0)
    for i in range(200):
        pub.publish(Int32(data=i))
    spin_until(ros, lambda: len(got) == 200)
    assert got == list(range(200))
    assert ros._entities is not None and ros._entities.lean


def test_a_raw_subscription_gets_the_serialized_bytes(ros):
    node = QuietNode("lean_raw", start_parameter_services=False)
    got = []
    node.create_subscription(Int32, "lean_raw", got.append, 10, raw=True)
    pub = node.create_publisher(Int32, "lean_raw", 10)
    ros.add_node(node)
    spin_until(ros, lambda: pub.get_subscription_count() > 0)
    pub.publish(Int32(data=7))
    spin_until(ros, lambda: got)
    assert isinstance(got[0], bytes) and got[0][-4:] == (7).to_bytes(4, "little")


def test_a_timeout_without_work_returns_after_the_timeout(ros):
    node = QuietNode("lean_idle", start_parameter_services=False)
    ros.add_node(node)
    started = time.monotonic()
    ros.spin_once(timeout_sec=0.1)
    assert 0.09 <= time.monotonic() - started < 1.0
    started = time.monotonic()
    ros.spin_once(timeout_sec=0.0)
    assert time.monotonic() - started < 0.05


def test_timers_fire_and_a_cancelled_one_does_not(ros):
    node = QuietNode("lean_timer", start_parameter_services=False)
    fired, cancelled = [], []
    node.create_timer(0.01, lambda: fired.append(1))
    node.create_timer(0.01, lambda: cancelled.append(1)).cancel()
    ros.add_node(node)
    spin_until(ros, lambda: len(fired) >= 5)
    assert not cancelled


def test_entities_made_and_destroyed_while_spinning_are_seen(ros):
    node = QuietNode("lean_changes", start_parameter_services=False)
    ros.add_node(node)
    ros.spin_once(timeout_sec=0.0)
    got, dropped = [], []
    sub = node.create_subscription(Int32, "lean_late", dropped.append, 10)
    pub = node.create_publisher(Int32, "lean_late", 10)
    spin_until(ros, lambda: pub.get_subscription_count() > 0)
    node.destroy_subscription(sub)
    node.create_subscription(Int32, "lean_late", lambda m: got.append(m.data), 10)
    spin_until(ros, lambda: pub.get_subscription_count() > 0)
    pub.publish(Int32(data=3))
    spin_until(ros, lambda: got)
    assert got == [3] and not dropped
    with pytest.raises(InvalidHandle):  # held while the wait set had it, freed at the rebuild after its destroy
        with sub.handle:
            pass


def test_services_clients_and_futures(ros):
    server = QuietNode("lean_server", start_parameter_services=False)
    client_node = QuietNode("lean_client", start_parameter_services=False)

    def answer(request, response):
        response.current_state.label = "done"
        return response

    server.create_service(GetState, "lean_service", answer)
    client = client_node.create_client(GetState, "lean_service")
    ros.add_node(server)
    ros.add_node(client_node)
    spin_until(ros, client.service_is_ready)
    future = client.call_async(GetState.Request())
    called_back = []
    future.add_done_callback(lambda f: called_back.append(f.result().current_state.label))  # runs as an executor task
    ros.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and future.result().current_state.label == "done"
    spin_until(ros, lambda: called_back)
    assert called_back == ["done"]


def test_parameter_and_lifecycle_services_answer(ros):
    class Managed(LifecycleNode):
        def on_configure(self, state):
            self.configured = True
            return TransitionCallbackReturn.SUCCESS

    managed = Managed("lean_managed")
    managed.declare_parameter("gain", 2.5)
    asker = QuietNode("lean_asker", start_parameter_services=False)
    ros.add_node(managed)
    ros.add_node(asker)
    params = asker.create_client(GetParameters, "lean_managed/get_parameters")
    change = asker.create_client(ChangeState, "lean_managed/change_state")
    state = asker.create_client(GetState, "lean_managed/get_state")
    spin_until(ros, lambda: params.service_is_ready() and change.service_is_ready() and state.service_is_ready())
    future = params.call_async(GetParameters.Request(names=["gain"]))
    ros.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result().values[0].double_value == 2.5
    future = change.call_async(ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE)))
    ros.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result().success and managed.configured
    future = state.call_async(GetState.Request())
    ros.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result().current_state.label == "inactive"


def test_a_node_with_waitables_goes_to_rclpys_implementation_and_still_gets_its_messages(ros):
    node = Node("lean_default_events", start_parameter_services=False)  # rclpy's QoS event handlers are waitables
    got = []
    node.create_subscription(Int32, "lean_events", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(Int32, "lean_events", 10)
    ros.add_node(node)
    spin_until(ros, lambda: pub.get_subscription_count() > 0)
    pub.publish(Int32(data=11))
    spin_until(ros, lambda: got)
    assert got == [11] and not ros._entities.lean


def test_spin_returns_at_shutdown(ros):
    node = QuietNode("lean_spin", start_parameter_services=False)
    node.create_timer(0.01, rclpy.shutdown)
    ros.add_node(node)
    ros.spin()
    assert not rclpy.ok()


def test_a_callback_that_changes_the_entities_loses_none_of_the_other_ready_messages(ros):
    node = QuietNode("lean_batch", start_parameter_services=False)
    got = []

    def first(msg):
        got.append(("a", msg.data))
        node.create_timer(10.0, lambda: None)  # wakes the executor: the batch ends, the rest is taken after the rebuild

    node.create_subscription(Int32, "lean_batch_a", first, 10)
    node.create_subscription(Int32, "lean_batch_b", lambda m: got.append(("b", m.data)), 10)
    pub_a, pub_b = node.create_publisher(Int32, "lean_batch_a", 10), node.create_publisher(Int32, "lean_batch_b", 10)
    ros.add_node(node)
    spin_until(ros, lambda: pub_a.get_subscription_count() > 0 and pub_b.get_subscription_count() > 0)
    pub_a.publish(Int32(data=1))
    pub_b.publish(Int32(data=2))
    time.sleep(0.05)  # both ready before one wait
    spin_until(ros, lambda: len(got) == 2)
    assert got == [("a", 1), ("b", 2)]


@pytest.mark.parametrize("name", ["sampling_planner", "irp_inference", "opponent_prediction", "track_server", "simulator"])
def test_every_node_of_the_graph_waits_on_the_lean_path(ros, name):
    from rclpy.parameter import Parameter

    from hybrid_planner_ros.nodes.irp_inference import IRPInference
    from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
    from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode
    from hybrid_planner_ros.nodes.simulator import SimulatorNode
    from hybrid_planner_ros.nodes.track_server import TrackServer

    classes = {
        "sampling_planner": SamplingPlannerNode,
        "irp_inference": IRPInference,
        "opponent_prediction": OpponentPredictionNode,
        "track_server": TrackServer,
        "simulator": SimulatorNode,
    }
    overrides = [Parameter("raceline_only", value=True)] if name == "irp_inference" else []
    node = classes[name](parameter_overrides=overrides)
    ros.add_node(node)
    ros.spin_once(timeout_sec=0.0)
    assert ros._entities is not None and ros._entities.lean, f"{name} has a waitable or a coroutine callback"
    assert ros._entities.subscriptions or ros._entities.timers
    ros.remove_node(node)
    node.destroy_node()
