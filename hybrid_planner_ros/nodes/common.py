"""Small helpers shared by the nodes: QoS profiles, typed parameter declaration, the Jazzy main idiom."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable, TypeVar

import rclpy
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from tf2_msgs.msg import TFMessage

from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.frames import FrameTree
from hybrid_planner_ros.nodes.conversions import WrongFrameError, pose_from_odometry
from hybrid_planner_ros.nodes.executor import LeanExecutor
from hybrid_planner_ros.settings import ParamSpec, build, node_defaults, specs

NodeT = TypeVar("NodeT", bound=Node)  # run_node: the factory's node is the one its body gets

# The period a wait timer is made with; restart_wait sets it to the wait's limit (never shorter than this).
WAIT_CHECK_S = 0.005
# A wait counts as run out this close to its limit, so that the timer firing at the limit always ends it.
WAIT_SLACK_S = 1e-3


# Graph bookkeeping topics: a recorder of "every topic" skips them, so nobody waits for it to subscribe to them.
BOOKKEEPING_TOPICS = frozenset({"/parameter_events", "/rosout"})


def on_grid(t_s: float, rate_hz: float) -> bool:
    """Whether t_s is a tick instant k / rate_hz (to 1 us): the ticks of a lockstep race, t = 0 included."""
    k = round(t_s * rate_hz)
    return abs(t_s - k / rate_hz) < 1e-6


def wait_timer(node: Node, callback: Callable[[], None]) -> Timer:
    """The timer that ends a held input's wait, created stopped (start it with ``restart_wait``). On the wall
    clock: in a lockstep race the sim clock stands still while the simulator waits for the node."""
    timer = node.create_timer(WAIT_CHECK_S, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))
    timer.cancel()
    return timer


def restart_wait(timer: Timer, limit_s: float) -> None:
    """Start the timer that ends a held state's wait once ``limit_s`` has passed. The inputs' own callbacks end
    the wait when they come, so the timer fires once, at the limit, instead of polling every few ms: each
    firing is a wake-up and a rebuild of rclpy's wait set (docs/benchmarks.md, "graph")."""
    period_ns = int(round(max(limit_s, WAIT_CHECK_S) * 1e9))
    if timer.timer_period_ns != period_ns:
        timer.timer_period_ns = period_ns  # the limit is a live parameter
    timer.reset()


# Track topics: reliable and latched, so a subscriber that starts late still gets them.
LATCHED_QOS = QoSProfile(
    depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
# /tf_static: latched, and every transform kept (each publisher sends its own once).
LATCHED_STATIC_QOS = QoSProfile(
    depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
# State, IRP and trajectories: only the newest matters.
LATEST_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


_ARRAY_TYPES = {str: ParameterType.PARAMETER_STRING_ARRAY, float: ParameterType.PARAMETER_DOUBLE_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY}


_TYPE_NAMES = {bool: "a bool (true/false)", int: "an integer", float: "a double (write 10.0, not 10)", str: "a string"}


def _declare(node: Node, name: str, default, descriptor: ParameterDescriptor, kind_text: str):
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        raise NodeStartupError(f"parameter {name} must be {kind_text}") from None
    except InvalidParameterValueException as err:
        raise NodeStartupError(f"parameter {name}: {err}") from None


def declare(node: Node, node_name: str, name: str, description: str, low: float | None = None, high: float | None = None):
    """Declare a read-only parameter of a node that is not on the settings model (list-valued ones: the
    recorder, the bag player) and return its value: the default from config/<node_name>.yaml (the one
    source), the type from that default (lists: from their first item), ``low``..``high`` as its range. A
    start-up value of the wrong type or out of the range is a NodeStartupError naming the parameter."""
    defaults = node_defaults(node_name)
    if name not in defaults:
        raise NodeStartupError(f"config/{node_name}.yaml has no default for {name}")
    default = defaults[name]
    kind = _ARRAY_TYPES[type(default[0])] if isinstance(default, list) else _TYPES[type(default)]
    descriptor = ParameterDescriptor(description=description, type=kind, read_only=True)
    if low is not None and high is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
        elif isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    return _declare(node, name, default, descriptor, _TYPE_NAMES.get(type(default), "a list"))


def descriptor_of(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of a setting: type, 'description [unit]', range, allowed strings, read-only."""
    meta = spec.setting
    descriptor = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind], description=meta.text(), read_only=meta.read_only)
    if spec.kind is float and meta.low is not None and meta.high is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(meta.low), to_value=float(meta.high), step=0.0)]
    elif spec.kind is int and meta.low is not None and meta.high is not None:
        descriptor.integer_range = [IntegerRange(from_value=int(meta.low), to_value=int(meta.high), step=1)]
    if meta.choices:
        descriptor.additional_constraints = "one of: " + ", ".join(meta.choices)
    return descriptor


class NodeSettings:
    """A node's parameters, all from its config/<node>.yaml: the node's own settings dataclass (plain names)
    and one core settings dataclass per section (dotted names, e.g. ``planner.w_strat``).

    Each is declared with its descriptor (type, unit, range). Every change, at start or from ``ros2 param
    set``, is checked by building the dataclasses from the whole new set of values; a change that fails is
    refused with the reason (SetParametersResult), one that passes replaces ``current`` at once, so the
    node uses it from its next cycle. ``version`` counts accepted changes (a node rebuilds what depends on
    a section when it sees a new version).
    """

    def __init__(self, node: Node, node_name: str, own: type, sections: dict[str, type]) -> None:
        defaults = node_defaults(node_name)
        try:
            all_specs = specs(own, defaults)
            for section, cls in sections.items():
                all_specs += specs(cls, defaults.get(section) or {}, f"{section}.")
        except ConfigError as err:
            raise NodeStartupError(f"config/{node_name}.yaml: {err}") from None
        self.own, self.sections = own, dict(sections)
        self.specs = {spec.name: spec for spec in all_specs}
        self.values: dict[str, Any] = {}
        overrides = getattr(node, "_parameter_overrides", {})  # rclpy's start-up values (-p, params files)
        for spec in all_specs:
            given = overrides.get(spec.name)
            if spec.kind is float and given is not None and given.type_ == Parameter.Type.INTEGER:
                overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE, float(given.value))  # -p w:=10 means 10.0
            self.values[spec.name] = _declare(node, spec.name, spec.default, descriptor_of(spec), _TYPE_NAMES[spec.kind])
        try:
            self.current = self._build(self.values)
        except ConfigError as err:
            raise NodeStartupError(str(err)) from None
        self.version = 0
        node.add_on_set_parameters_callback(self._on_set)

    def _build(self, values: dict[str, Any]) -> dict[str, Any]:
        out = {"": build(self.own, {k: v for k, v in values.items() if "." not in k}, "parameters")}
        for section, cls in self.sections.items():
            prefix = f"{section}."
            out[section] = build(cls, {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}, "parameters")
        return out

    def _on_set(self, parameters) -> SetParametersResult:
        merged = dict(self.values)
        for parameter in parameters:
            if parameter.name in self.specs:  # others (use_sim_time, ...) are rclpy's own
                merged[parameter.name] = parameter.value
        if merged == self.values:
            return SetParametersResult(successful=True)
        try:
            built = self._build(merged)
        except ConfigError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.values, self.current = merged, built
        self.version += 1
        return SetParametersResult(successful=True)

    @property
    def node(self):
        """The node's own settings."""
        return self.current[""]

    def __getitem__(self, section: str):
        return self.current[section]


class NodeStartupError(RuntimeError):
    """Raised in a node's constructor for a bad configuration; main() prints it as one line and exits 1."""


def spin(node: Node) -> None:
    """Spin ``node`` until shutdown on a LeanExecutor (nodes/executor.py): rclpy.spin's loop without its
    per-message rebuild of the wait set."""
    executor = LeanExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    finally:
        executor.remove_node(node)
        executor.shutdown()


def run_node(name: str, factory: Callable[[], NodeT], args: list[str] | None = None, body: Callable[[NodeT], None] | None = None) -> int:
    """Jazzy idiom: init, construct, spin until shutdown (or run ``body(node)``), destroy; startup errors
    become one line + exit 1."""
    # rclpy's own SIGINT handler shuts the context down and then chains to Python's; a KeyboardInterrupt
    # raised from there can land inside a message conversion and surface as a RuntimeError, so Python's
    # part is a no-op and the shutdown alone ends the spin.
    signal.signal(signal.SIGINT, lambda *_: None)
    rclpy.init(args=args)
    node: NodeT | None = None
    profile = _profiler()
    try:
        node = factory()
        with profile or contextlib.nullcontext():
            (body or spin)(node)
    except NodeStartupError as err:
        print(f"{name}: error: {' '.join(str(err).split())}", file=sys.stderr)  # one line, whatever the cause
        return 1
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # An rcl call that raced the shutdown (publish on a closed context): it is the shutdown, not a fault.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        if profile is not None:
            _dump_profile(profile, name)
    return 0


PROFILE_DIR_ENV = "HYBRID_PROFILE_DIR"


def _profiler():
    """A cProfile.Profile over the node's spin when $HYBRID_PROFILE_DIR is set (docs/benchmarks.md, "graph"), else None."""
    if not os.environ.get(PROFILE_DIR_ENV):
        return None
    import cProfile

    return cProfile.Profile(time.process_time)  # CPU time: what each process costs the machine


def _dump_profile(profile, name: str) -> None:
    directory = Path(os.environ[PROFILE_DIR_ENV])
    directory.mkdir(parents=True, exist_ok=True)
    profile.dump_stats(str(directory / f"{name}.prof"))


class WrongFrameLog:
    """One error line per wrong frame: a stream of poses in another frame than the track's says so once
    per frame name, not at its message rate. ``noted`` is passed each text first (a node's Health.noted:
    its last error on /diagnostics)."""

    def __init__(self, node: Node, noted: Callable[[str], str] = str) -> None:
        self.node, self.noted = node, noted
        self.reported: set[str] = set()

    def error(self, frame_id: str, text: str) -> None:
        if frame_id not in self.reported:
            self.reported.add(frame_id)
            self.node.get_logger().error(self.noted(text))


def frame_tree(node: Node) -> FrameTree:
    """The node's /tf tree: /tf and /tf_static (latched) subscribed on first use, one tree per node."""
    tree = getattr(node, "_hybrid_frame_tree", None)
    if tree is None:
        tree = FrameTree()
        setattr(node, "_hybrid_frame_tree", tree)  # a Node has no slot for it (read by getattr above)

        def on_tf(msg: TFMessage) -> None:
            for t in msg.transforms:
                r, v = t.transform.rotation, t.transform.translation
                try:
                    tree.set_transform(t.header.frame_id, t.child_frame_id, (v.x, v.y, v.z), (r.x, r.y, r.z, r.w))
                except ValueError as err:
                    node.get_logger().error(f"/tf: {err}: ignored", throttle_duration_sec=2.0)

        node.create_subscription(TFMessage, "/tf", on_tf, QoSProfile(depth=100))
        node.create_subscription(TFMessage, "/tf_static", on_tf, LATCHED_STATIC_QOS)
    return tree


def subscribe_odometry(node: Node, topic: str, frame_id: str, callback: Callable[[dict], None], noted: Callable[[str], str] = str) -> None:
    """Odometry on ``topic`` to ``callback`` as conversions.pose_from_odometry's dict. A pose in another
    frame than ``frame_id`` is transformed through /tf when the tree connects the two (``frame_tree``);
    otherwise it is dropped (nothing planned from it), said once per wrong frame (WrongFrameLog)."""
    wrong_frames = WrongFrameLog(node, noted)
    frames = frame_tree(node)

    def on_odometry(msg: Odometry) -> None:
        try:
            pose = pose_from_odometry(msg, frame_id, frames)
        except WrongFrameError as err:
            wrong_frames.error(msg.header.frame_id, str(err))
            return
        callback(pose)

    node.create_subscription(Odometry, topic, on_odometry, LATEST_QOS)
