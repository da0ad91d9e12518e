"""Managed (ROS 2 lifecycle) nodes: sampling_planner, irp_inference and opponent_prediction.

The standard states and transitions (``ros2 lifecycle set /sampling_planner configure`` and the
<node>/change_state, get_state services):

* unconfigured -> configure -> inactive: ``configure()`` builds what the node runs on (its subscriptions,
  publishers and timers; irp_inference loads its model). Parameters are declared and checked when the node
  is made, so a bad one stops it before any transition.
* inactive -> activate -> active: it publishes. deactivate: back to inactive; inputs are still received
  and kept (the last ego state, IRP, predictions), nothing is planned or published, so activate goes on
  from where it was. cleanup: everything configure built is destroyed and the kept state dropped.

``autostart`` (config/<node>.yaml, true by default) configures and activates the node when it is made, so
``ros2 run`` and every earlier command behave as before; a configure that fails then stops the node with
its one-line error (NodeStartupError), as a bad parameter does. /diagnostics runs in every state.
Endpoints come without rclpy's default event handlers (nodes/endpoints.py).
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, LifecyclePublisher, LifecycleState, TransitionCallbackReturn

from hybrid_planner_ros.nodes.common import NodeStartupError
from hybrid_planner_ros.nodes.endpoints import QuietEndpoints


class ManagedNode(QuietEndpoints, LifecycleNode):
    """Base of the managed nodes (module doc): subclasses implement ``configure`` and ``reset_state`` and
    call ``start`` at the end of their constructor."""

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.active = False
        self._configure_error = ""
        self._autostarting = False
        self._built: tuple[list, list, list] = ([], [], [])

    def configure(self) -> None:
        """Create the subscriptions, publishers (``create_lifecycle_publisher``) and timers; raise
        NodeStartupError (or ValueError, FileNotFoundError) with one line when the node cannot run."""
        raise NotImplementedError

    def reset_state(self) -> None:
        """Forget every input received (made and cleaned-up nodes start from nothing)."""

    def start(self, autostart: bool) -> None:
        self.reset_state()
        if not autostart:
            return
        self._autostarting = True  # a failure is the startup error's one line, not a log line as well
        try:
            configured = self.trigger_configure() == TransitionCallbackReturn.SUCCESS
        finally:
            self._autostarting = False
        if not configured:
            raise NodeStartupError(self._configure_error or "configure failed")
        self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        before = (set(self._subscriptions), set(self._publishers), set(self._timers))
        try:
            self.configure()
        except (NodeStartupError, ValueError, FileNotFoundError) as err:
            self._configure_error = str(err)
            if not self._autostarting:
                self.get_logger().error(f"configure failed: {err}")
            self._destroy_built(before)
            return TransitionCallbackReturn.FAILURE
        self._built = (
            [s for s in self._subscriptions if s not in before[0]],
            [p for p in self._publishers if p not in before[1]],
            [t for t in self._timers if t not in before[2]],
        )
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return super().on_shutdown(state)

    def _teardown(self) -> None:
        self.active = False
        subscriptions, publishers, timers = self._built
        for subscription in subscriptions:
            self.destroy_subscription(subscription)
        for publisher in publishers:
            if isinstance(publisher, LifecyclePublisher):
                self.destroy_lifecycle_publisher(publisher)
            else:
                self.destroy_publisher(publisher)
        for timer in timers:
            self.destroy_timer(timer)
        self._built = ([], [], [])
        self.reset_state()

    def _destroy_built(self, before: tuple[set, set, set]) -> None:
        self._built = (
            [s for s in self._subscriptions if s not in before[0]],
            [p for p in self._publishers if p not in before[1]],
            [t for t in self._timers if t not in before[2]],
        )
        self._teardown()
