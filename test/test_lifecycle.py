"""The managed nodes through their lifecycle services (what `ros2 lifecycle set/get` calls): configure,
activate, deactivate and cleanup of sampling_planner, and a failing configure of irp_inference."""

import pytest
import rclpy
from hybrid_planner_msgs.msg import Trajectory
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.parameter import Parameter

from hybrid_planner_ros.nodes.common import NodeStartupError
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from test_sampling_planner_node import Harness, odometry


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


class Lifecycle:
    """Clients of a node's <node>/get_state and <node>/change_state services, spun on the harness's executor."""

    def __init__(self, h: Harness, node_name: str) -> None:
        self.h = h
        self.get = h.node.create_client(GetState, f"/{node_name}/get_state")
        self.change = h.node.create_client(ChangeState, f"/{node_name}/change_state")
        assert h.spin_until(lambda: self.get.service_is_ready() and self.change.service_is_ready())

    def _call(self, client, request):
        future = client.call_async(request)
        assert self.h.spin_until(future.done)
        return future.result()

    def state(self) -> str:
        return self._call(self.get, GetState.Request()).current_state.label

    def transition(self, transition_id: int) -> bool:
        return self._call(self.change, ChangeState.Request(transition=Transition(id=transition_id))).success


def topics(node) -> set[str]:
    """The node's own subscriptions and publishers, less the lifecycle, parameter, log and diagnostics ones."""
    names = {s.topic_name for s in node.subscriptions} | {p.topic_name for p in node.publishers}
    return {n for n in names if not n.startswith(("/rosout", "/parameter_events", "/diagnostics")) and "transition_event" not in n}


def test_the_planner_plans_only_while_active_and_keeps_its_state_when_deactivated(ros, yas):
    h = Harness({"autostart": False})
    try:
        life = Lifecycle(h, "sampling_planner")
        assert life.state() == "unconfigured"
        assert topics(h.planner) == set()  # nothing built before configure
        assert life.transition(Transition.TRANSITION_CONFIGURE) and life.state() == "inactive"
        h.send_track(yas)  # configured: it subscribes and keeps the track
        assert h.plan(odometry(yas, 500.0, 0.0, 50.0, 1.0), timeout_s=1.0) is None  # inactive: nothing planned
        assert life.transition(Transition.TRANSITION_ACTIVATE) and life.state() == "active"
        assert h.plan(odometry(yas, 505.0, 0.0, 50.0, 1.1)) is not None
        assert life.transition(Transition.TRANSITION_DEACTIVATE) and life.state() == "inactive"
        assert h.plan(odometry(yas, 510.0, 0.0, 50.0, 1.2), timeout_s=1.0) is None
        reference = h.planner.reference
        assert life.transition(Transition.TRANSITION_ACTIVATE)
        assert h.planner.reference is reference  # the track was kept: no new Track message needed
        assert h.plan(odometry(yas, 515.0, 0.0, 50.0, 1.3)) is not None
        assert life.transition(Transition.TRANSITION_DEACTIVATE) and life.transition(Transition.TRANSITION_CLEANUP)
        assert life.state() == "unconfigured" and h.planner.reference is None
        assert topics(h.planner) == set()  # cleanup destroyed what configure built
    finally:
        h.close()


def test_the_shipped_default_starts_active(ros, yas):
    h = Harness()
    try:
        assert Lifecycle(h, "sampling_planner").state() == "active"
        h.send_track(yas)
        assert isinstance(h.plan(odometry(yas, 500.0, 0.0, 50.0, 1.0)), Trajectory)
    finally:
        h.close()


def test_a_failing_configure_leaves_the_node_unconfigured_and_autostart_makes_it_a_startup_error(ros, tmp_path):
    from rclpy.lifecycle import TransitionCallbackReturn

    missing = str(tmp_path / "none.pt")
    node = IRPInference(parameter_overrides=[Parameter("autostart", value=False), Parameter("model_file", value=missing)])
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert node._state_machine.current_state[1] == "unconfigured" and "model file not found" in node._configure_error
        assert topics(node) == set()
    finally:
        node.destroy_node()
    with pytest.raises(NodeStartupError, match="model file not found"):
        IRPInference(parameter_overrides=[Parameter("model_file", value=missing)])
