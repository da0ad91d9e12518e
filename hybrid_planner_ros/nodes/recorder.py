"""recorder: writes topics as serialized CDR into a rosbag2-layout MCAP bag (no deserialisation).

Topics come from the ``topics`` parameter, or every topic on the graph when it is empty (rediscovered every
``discovery_period_s``). Each message is stamped with its receive time on ``stamp_clock``: 'system' (the
default, as ``ros2 bag record`` does without --use-sim-time: the bag's starting_time is the wall time of
the first message, and a simulated race keeps its sim time in its recorded /clock and the headers) or
'node' (the node clock: sim time with use_sim_time). SIGINT or SIGTERM closes the bag cleanly (summary and metadata.yaml written).
"""

from __future__ import annotations

import importlib
import sys
import time
from functools import partial

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from hybrid_planner_ros.bag.writer import SplitBagWriter, TopicSpec, make_qos
from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.common import BOOKKEEPING_TOPICS, NodeStartupError, declare, run_node
from hybrid_planner_ros.nodes.health import Health


def message_class(type_name: str):
    """'pkg/msg/Type' -> the Python message class (ImportError/AttributeError for unknown types)."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class Recorder(QuietNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        topics = declare(self, "recorder", "topics", "topics to record; [''] or [] = every topic on the graph")
        output = declare(self, "recorder", "output", "bag folder to create (must not exist); '' = bags/recording_<wall time>")
        split_mb = declare(self, "recorder", "split_max_mb", "start a new split after this many MB of messages; 0 = no size split [MB]", 0.0, 1e6)
        split_s = declare(
            self, "recorder", "split_max_duration_s", "start a new split after this long (stamp_clock); 0 = no time split [s]", 0.0, 1e7
        )
        self.discovery_period_s = declare(self, "recorder", "discovery_period_s", "how often the graph is searched for the topics [s]", 0.01, 60.0)
        flush_period_s = declare(
            self,
            "recorder",
            "flush_period_s",
            "write what was received to disk this often (a SIGKILL loses at most about this much); 0 = only at 1 MiB chunks [s]",
            0.0,
            60.0,
        )
        stamp_clock = declare(
            self,
            "recorder",
            "stamp_clock",
            "'system' (receive time on the wall clock, as ros2 bag record) or 'node' (the node clock: sim time with use_sim_time)",
        )
        if stamp_clock not in ("system", "node"):
            raise NodeStartupError(f"parameter stamp_clock must be 'system' or 'node', got {stamp_clock!r}")
        self.stamp_clock = Clock(clock_type=ClockType.SYSTEM_TIME) if stamp_clock == "system" else self.get_clock()
        self.wanted = {t if t.startswith("/") else "/" + t for t in topics if t}
        path = output or f"bags/recording_{time.strftime('%Y%m%d_%H%M%S')}"
        try:
            self.writer = SplitBagWriter(path, int(split_mb * 1e6), int(split_s * 1e9))
        except (FileExistsError, OSError) as err:
            raise NodeStartupError(str(err)) from None
        self.subscriptions_by_topic: dict[str, Subscription | None] = {}  # None: a topic not recorded
        self.health = Health(self, warn_counters=("topics not recorded",))  # /diagnostics: messages written, what was refused
        self.health.fact("bag", path)
        self.discover()
        # Wall clock: under use_sim_time the sim clock may not run yet while topics appear.
        self.create_timer(self.discovery_period_s, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if flush_period_s > 0.0:
            self.create_timer(flush_period_s, self.writer.flush, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording {'all topics' if not self.wanted else sorted(self.wanted)} to {path}")

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or topic in BOOKKEEPING_TOPICS or (self.wanted and topic not in self.wanted):
                continue
            if not types:
                continue
            type_name = types[0]
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            latched = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
            try:
                cls = message_class(type_name)
                self.writer.add_topic(TopicSpec(topic, type_name, make_qos(reliable, latched)))
            except (ImportError, AttributeError, ValueError) as err:
                self.get_logger().warn(self.health.noted(f"not recording {topic} ({type_name}): {err}"))
                self.health.count("topics not recorded")
                self.subscriptions_by_topic[topic] = None
                continue
            qos = QoSProfile(
                depth=100,
                history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            self.subscriptions_by_topic[topic] = self.create_subscription(cls, topic, partial(self.on_message, topic), qos, raw=True)

    def on_message(self, topic: str, data: bytes) -> None:
        self.writer.write(topic, self.stamp_clock.now().nanoseconds, data)
        self.health.count("messages")

    def destroy_node(self) -> None:
        self.writer.close()
        # The context may already be shut down (SIGINT), so not through the ROS logger.
        print(f"recorder: bag closed: {self.writer.message_count} messages in {[str(p) for p in self.writer.paths]}", file=sys.stderr)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node("recorder", Recorder, args)


if __name__ == "__main__":
    sys.exit(main())
