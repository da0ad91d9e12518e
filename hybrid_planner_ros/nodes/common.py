"""Small helpers shared by the nodes: QoS profiles, typed parameter declaration, the Jazzy main idiom."""

from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Track topics: reliable and latched, so a subscriber that starts late still gets them.
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# State, IRP and trajectories: only the newest matters.
LATEST_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER, float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


_ARRAY_TYPES = {str: ParameterType.PARAMETER_STRING_ARRAY, float: ParameterType.PARAMETER_DOUBLE_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY}


def declare(node: Node, name: str, default, description: str):
    """Declare a typed parameter with a description and return its value (lists: a non-empty default)."""
    kind = _ARRAY_TYPES[type(default[0])] if isinstance(default, list) else _TYPES[type(default)]
    descriptor = ParameterDescriptor(description=description, type=kind)
    return node.declare_parameter(name, default, descriptor).value


class NodeStartupError(RuntimeError):
    """Raised in a node's constructor for a bad configuration; main() prints it as one line and exits 1."""


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None,
             body: Callable[[Node], None] | None = None) -> int:
    """Jazzy idiom: init, construct, spin until shutdown (or run ``body(node)``), destroy; startup errors
    become one line + exit 1."""
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        (body or rclpy.spin)(node)
    except NodeStartupError as err:
        print(f"{name}: error: {' '.join(str(err).split())}", file=sys.stderr)  # one line, whatever the cause
        return 1
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
