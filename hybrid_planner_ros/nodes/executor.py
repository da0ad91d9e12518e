"""LeanExecutor: rclpy's single-threaded executor without its per-message overhead, for the graph's nodes.

rclpy's executor (Jazzy, 7.1.x) rebuilds its wait set from every entity of its nodes on every wait, creates a
new rcl timer for every wait with a timeout, wraps every callback in a Task and a coroutine, and triggers its
own guard condition twice per callback, so that the wait after each message wakes at once and rebuilds the
set again for nothing. In the graph race that was a quarter to a third of every node's CPU
(docs/benchmarks.md, "graph"). This executor keeps the same entities and the same order of execution (per
node: timers, subscriptions, guard conditions, clients, services) and the same rcl wait, but:

- it keeps the lists of handles and the rcl wait set between waits, rebuilt only when the executor is woken
  (rclpy wakes it whenever a node creates or destroys an entity, and on add_node / remove_node);
- it passes the timeout to the rcl wait itself, with no timer;
- it runs every ready callback of one wait, plainly, in the calling thread.

Whatever it does not do itself it hands to rclpy's own implementation, unchanged: a node with waitables
(QoS event handlers, actions), a coroutine callback, a task made with ``create_task`` (a future's done
callbacks). The nodes create their endpoints without event handlers (nodes/endpoints.py), so their waits take
the lean path.
"""

from __future__ import annotations

import contextlib
import inspect
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.utilities import timeout_sec_to_nsec


@dataclass
class _Entities:
    """One wait's entities, in the order rclpy runs them, and the rcl wait set sized for them."""

    timers: list = field(default_factory=list)
    subscriptions: list = field(default_factory=list)
    guards: list = field(default_factory=list)
    clients: list = field(default_factory=list)
    services: list = field(default_factory=list)
    lean: bool = True  # False: something only rclpy's own implementation runs (module doc)
    handles: tuple = ()  # the handles of subscriptions, clients, services, timers and guards, in that order
    wait_set: Any = None  # rclpy's _rclpy.WaitSet (a pybind11 class without stubs)


class LeanExecutor(SingleThreadedExecutor):
    """A SingleThreadedExecutor that waits and runs callbacks without rclpy's per-wait rebuild (module doc)."""

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._entities: _Entities | None = None
        self._held: ExitStack | None = None  # the handles of the entities of the last gather, in use

    def _release(self) -> None:
        """Let go of the handles of the last gather (destroys deferred meanwhile happen here)."""
        held, self._held = self._held, None
        if held is not None:
            held.close()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._entities = None
        done = super().shutdown(timeout_sec)
        self._release()
        return done

    # Everything that changes the entities wakes the executor: each wake makes the next wait rebuild them.
    def wake(self) -> None:
        self._entities = None
        super().wake()

    def add_node(self, node) -> bool:
        self._entities = None
        return super().add_node(node)

    def remove_node(self, node) -> None:
        self._entities = None
        super().remove_node(node)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._spin_once_impl(timeout_sec)

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        timeout = getattr(timeout_sec, "timeout", timeout_sec)  # a TimeoutObject from spin_until_future_complete
        deadline_ns = None if timeout is None or timeout < 0 else time.monotonic_ns() + timeout_sec_to_nsec(timeout)
        while not self._is_shutdown:
            left_ns = -1 if deadline_ns is None else max(0, deadline_ns - time.monotonic_ns())
            entities = self._entities or self._gather()
            with self._tasks_lock:
                tasks = bool(self._tasks)
            if tasks or not entities.lean or wait_condition():
                super()._spin_once_impl(None if deadline_ns is None else left_ns / 1e9, wait_condition)
                return
            self._cb_iter = None  # rclpy's own wait generator must not resume on a wait set of before
            ready = self._wait(entities, left_ns)
            if ready is not None and self._run_ready(entities, *ready):
                return
            if left_ns == 0:
                return

    def _gather(self) -> _Entities:
        self._release()
        entities = _Entities()
        for node in self.get_nodes():
            entities.timers += node.timers
            entities.subscriptions += node.subscriptions
            entities.guards += node.guards
            entities.clients += node.clients
            entities.services += node.services
            if any(True for _ in node.waitables):  # rclpy's entity properties are generators
                entities.lean = False
        # Held from here to the next rebuild (or shutdown): a handle destroyed meanwhile (by a callback, or
        # between spins) is freed only then, never while the wait set points at it.
        held = ExitStack()
        groups = (entities.subscriptions, entities.clients, entities.services, entities.timers, entities.guards)
        for group in groups:
            for entity in list(group):
                try:
                    held.enter_context(entity.handle)
                except InvalidHandle:  # destroyed already: not waited on
                    group.remove(entity)
        entities.handles = tuple([e.handle for e in group] for group in groups)
        self._held = held
        callbacks = [e.callback for e in (*entities.timers, *entities.subscriptions, *entities.guards, *entities.services)]
        if any(inspect.iscoroutinefunction(c) for c in callbacks):
            entities.lean = False
        entities.wait_set = _rclpy.WaitSet(
            len(entities.subscriptions),
            len(entities.guards) + 2,  # the executor's own guard and its SIGINT guard
            len(entities.timers),
            len(entities.clients),
            len(entities.services),
            0,
            self._context.handle,
        )
        self._entities = entities
        return entities

    def _wait(self, entities: _Entities, timeout_ns: int):
        """One rcl wait; the ready entities' handles, or None where the executor was woken (to rebuild)."""
        wait_set = entities.wait_set
        context_handle: Any = self._context.handle
        with context_handle:
            subscriptions, clients, services, timers, guards = entities.handles
            wait_set.clear_entities()
            for handle in subscriptions:
                wait_set.add_subscription(handle)
            for handle in clients:
                wait_set.add_client(handle)
            for handle in services:
                wait_set.add_service(handle)
            for handle in timers:
                wait_set.add_timer(handle)
            for handle in guards:
                wait_set.add_guard_condition(handle)
            wait_set.add_guard_condition(self._guard.handle)
            wait_set.add_guard_condition(self._sigint_gc.handle)
            wait_set.wait(timeout_ns)
            if self._is_shutdown:
                return None
            if not self._context.ok():
                raise ExternalShutdownException()
            guards_ready = set(wait_set.get_ready_entities("guard_condition"))
            if self._guard.handle.pointer in guards_ready and self._entities is None:
                return None
            return (
                set(wait_set.get_ready_entities("timer")),
                set(wait_set.get_ready_entities("subscription")),
                guards_ready,
                set(wait_set.get_ready_entities("client")),
                set(wait_set.get_ready_entities("service")),
            )

    def _run_ready(self, entities: _Entities, timers, subscriptions, guards, clients, services) -> bool:
        """Run the callbacks of every ready entity, in rclpy's order; whether any ran. A callback that creates or
        destroys an entity ends the batch: the rest is taken after the rebuild (a message stays queued, a timer
        ready), except a guard condition's trigger, which the wait has consumed and is given back."""
        ran = False
        guards_run: set[int] = set()
        batch = (
            (entities.timers, timers, self._run_timer),
            (entities.subscriptions, subscriptions, self._run_subscription),
            (entities.guards, guards, self._run_guard),
            (entities.clients, clients, self._run_client),
            (entities.services, services, self._run_service),
        )
        for group, ready, run in batch:
            for entity in group:
                if self._entities is not entities:
                    for guard in entities.guards:
                        with contextlib.suppress(InvalidHandle):
                            if guard.handle.pointer in guards and guard.handle.pointer not in guards_run:
                                guard.trigger()
                    return ran
                try:
                    if entity.handle.pointer not in ready:
                        continue
                    if group is entities.guards:
                        guards_run.add(entity.handle.pointer)
                    ran = run(entity) or ran
                except InvalidHandle:
                    pass  # destroyed by a callback of this batch
        return ran

    @staticmethod
    def _run_timer(timer) -> bool:
        with timer.handle:
            if not timer.handle.is_timer_ready():  # a cancelled timer can show as ready (rcl)
                return False
            timer.handle.call_timer()
        timer.callback()
        return True

    @staticmethod
    def _run_subscription(subscription) -> bool:
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return False
        if subscription._callback_type is Subscription.CallbackType.MessageOnly:
            subscription.callback(taken[0])
        else:
            subscription.callback(*taken)
        return True

    @staticmethod
    def _run_guard(guard) -> bool:
        if guard.callback is not None:
            guard.callback()
        return True

    def _run_client(self, client) -> bool:
        with client.handle:
            header, response = client.handle.take_response(client.srv_type.Response)
        if header is None:
            return False
        try:
            future = client.get_pending_request(header.request_id.sequence_number)
        except KeyError:
            return True  # the request was cancelled
        future._set_executor(self)
        future.set_result(response)
        return True

    @staticmethod
    def _run_service(service) -> bool:
        with service.handle:
            request, header = service.handle.service_take_request(service.srv_type.Request)
        if header is None:
            return False
        service.send_response(service.callback(request, service.srv_type.Response()), header)
        return True
