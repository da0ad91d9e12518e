"""Publishers and subscriptions without rclpy's default QoS event handlers, and the check that replaces them.

rclpy gives every publisher and subscription two event handlers by default (incompatible QoS, incompatible
type), each a Python Waitable that its executor adds to the wait set, and asks whether it is ready, on every
wait. They were half of the sampling planner's wait-set entries (22 of 43) and cost a node about a third of its
CPU per message taken (scripts/executor_probes.py; docs/benchmarks.md, "graph"). ``QuietEndpoints`` creates endpoints without them
(a caller's own ``event_callbacks`` are kept), and ``EndpointCheck`` finds the same faults from the ROS graph
on the node's 1 Hz health timer: a publisher whose QoS or type cannot reach one of the node's subscriptions,
or a subscriber that the node's publishers cannot reach. Each is logged once, as rclpy's default would, and
stays a WARN on /diagnostics while it lasts.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSCompatibility, qos_check_compatible


class QuietEndpoints:
    """Mixin before rclpy's Node (or LifecycleNode): endpoints without the default event handlers (module doc)."""

    def create_subscription(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)  # type: ignore[misc]

    def create_publisher(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)  # type: ignore[misc]

    def create_lifecycle_publisher(self, *args: Any, **kwargs: Any):
        """LifecycleNode's: it calls Node.create_publisher directly, past the override above."""
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_lifecycle_publisher(*args, **kwargs)  # type: ignore[misc]


def type_name(msg_type: Any) -> str:
    """'pkg/msg/Name' of a generated message class, as the ROS graph names topic types."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


class EndpointCheck:
    """The faults the default event handlers would have logged, found from the ROS graph (module doc)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.reported: set[tuple[str, str, bytes]] = set()

    def faults(self) -> list[str]:
        """One line per endpoint of another node that cannot talk to one of ours now; logs each new one once.
        Both sides' QoS are read from the graph, where an unset deadline or lease reads as infinite."""
        node = self.node
        found: list[tuple[tuple[str, str, bytes], str]] = []
        subscriptions, publishers = node.get_subscriptions_info_by_topic, node.get_publishers_info_by_topic
        # (our endpoints, our side's graph query, the peers' query, the peers' kind, whether ours is the subscriber)
        sides = (
            (list(node.subscriptions), subscriptions, publishers, "publisher", True),
            (list(node.publishers), publishers, subscriptions, "subscription", False),
        )
        for endpoints, own_query, peer_query, kind, we_subscribe in sides:
            for topic, msg_type in {e.topic_name: e.msg_type for e in endpoints}.items():
                ours, theirs = self._split(own_query(topic), peer_query(topic))
                for peer in theirs:
                    pairs = [(peer.qos_profile, own.qos_profile) if we_subscribe else (own.qos_profile, peer.qos_profile) for own in ours]
                    problem = self._problem(msg_type, peer.topic_type, [qos_check_compatible(pub, sub) for pub, sub in pairs])
                    if problem:
                        found.append(((topic, kind, bytes(peer.endpoint_gid)), f"{kind} {node_path(peer)} on {topic}: {problem}"))
        for key, text in found:
            if key not in self.reported:
                self.reported.add(key)
                node.get_logger().warning(f"{text}; no messages pass between it and this node")
        return [text for _, text in found]

    def _split(self, own_side: list, other_side: list) -> tuple[list, list]:
        """This node's endpoints of one side, and the other nodes' endpoints of the other side."""
        name, namespace = self.node.get_name(), self.node.get_namespace()

        def mine(info) -> bool:
            return info.node_name == name and info.node_namespace == namespace

        return [e for e in own_side if mine(e)], [e for e in other_side if not mine(e)]

    @staticmethod
    def _problem(own_type: Any, peer_type: str, checks: list[tuple[QoSCompatibility, str]]) -> str:
        """The fault between a peer and this node's endpoints on its topic ('' = none): another type, or a
        QoS that none of them is compatible with."""
        if peer_type != type_name(own_type):
            return f"type {peer_type}, this node's is {type_name(own_type)}"
        if checks and all(compatibility == QoSCompatibility.ERROR for compatibility, _ in checks):
            return f"incompatible QoS ({checks[0][1].removeprefix('ERROR: ').rstrip(';')})"
        return ""


def node_path(info) -> str:
    """'/namespace/name' of the node of a graph endpoint info (TopicEndpointInfo)."""
    namespace = info.node_namespace.rstrip("/")
    return f"{namespace}/{info.node_name}" if info.node_name else "(unknown node)"


class QuietNode(QuietEndpoints, Node):
    """rclpy's Node with QuietEndpoints: the base of the graph's plain (not managed) nodes."""
