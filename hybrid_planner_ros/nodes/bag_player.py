"""bag_player: replays a recorded bag by publishing its serialized messages, paced by the bag's clock.

/clock follows the bag time (from the bag's own /clock if it has one, else each message's log time), so
nodes with use_sim_time run on the recorded time. Options: rate factor, loop, topic include/exclude, start
offset. A missing, foreign or corrupt bag stops the node with one clear line. /tf: a bag that recorded it
(a race since the simulator publishes it) replays it as it is; for one without it, ``publish_tf`` derives
map -> <id>/base_link from each replayed VehicleState (and each car of a VehicleStateArray), as the
simulator publishes it.
"""

from __future__ import annotations

import sys
import time

from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from builtin_interfaces.msg import Time
from rosbags.interfaces import ConnectionExtRosbag2
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from hybrid_planner_ros.bag.reading import BagError, UndecodableMessage, decode, open_reader, read_messages
from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.common import NodeStartupError, declare, run_node
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.nodes.conversions import base_link_transform, quaternion_to_yaw, s_to_stamp
from hybrid_planner_ros.nodes.recorder import message_class

TICK_S = 0.005
STATE_TYPES = ("hybrid_planner_msgs/msg/VehicleState", "hybrid_planner_msgs/msg/VehicleStateArray")
THROTTLE_S = 2.0  # at most one line per this per kind of problem [s]


class BagPlayer(QuietNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("bag_player", **kwargs)
        self.bag = declare(self, "bag_player", "bag", "bag folder to play (required)")
        self.rate = declare(self, "bag_player", "rate", "playback speed factor (2.0 = twice as fast) [-]", 0.001, 1000.0)
        self.loop = declare(self, "bag_player", "loop", "start over at the end")
        include = declare(self, "bag_player", "include_topics", "only these topics; [''] = all")
        exclude = declare(self, "bag_player", "exclude_topics", "never these topics")
        self.start_offset_s = declare(self, "bag_player", "start_offset_s", "skip this much bag time from the start [s]", 0.0, 1e9)
        self.publish_clock = declare(self, "bag_player", "publish_clock", "publish /clock from the bag time")
        publish_tf = declare(self, "bag_player", "publish_tf", "a bag without /tf: publish map -> <id>/base_link from its vehicle states")
        self.start_delay_s = declare(
            self,
            "bag_player",
            "start_delay_s",
            "wait up to this long (wall) before the first message; ends once every played topic has a subscriber [s]",
            0.0,
            3600.0,
        )
        self.linger_s = declare(
            self, "bag_player", "linger_s", "wall time to stay up after the last message (latched topics reach late subscribers) [s]", 0.0, 3600.0
        )
        self.ended_at: float | None = None
        if not self.bag:
            raise NodeStartupError("parameter 'bag' is required (a rosbag2 folder)")
        if not self.rate > 0:
            raise NodeStartupError(f"rate must be > 0, got {self.rate}")
        try:
            reader = open_reader(self.bag)
            connections = list(reader.connections)
            self.bag_start_ns = reader.start_time
            reader.close()
        except BagError as err:
            raise NodeStartupError(str(err)) from None
        self.include = {t for t in include if t}
        self.exclude = {t for t in exclude if t}
        self.topics = [c for c in connections if (not self.include or c.topic in self.include) and c.topic not in self.exclude]
        self.has_clock = any(c.topic == "/clock" for c in self.topics)
        self.publishers_by_topic: dict[str, Publisher] = {}
        for conn in self.topics:
            try:
                cls = message_class(conn.msgtype)
            except (ImportError, AttributeError, ValueError):
                raise NodeStartupError(f"{self.bag}: topic {conn.topic} has type {conn.msgtype}, which is not installed") from None
            if not isinstance(conn.ext, ConnectionExtRosbag2):  # what a rosbag2 reader's connections have
                raise NodeStartupError(f"{self.bag}: topic {conn.topic} is not a rosbag2 connection")
            qos_list = conn.ext.offered_qos_profiles
            latched = bool(qos_list) and qos_list[0].durability.name == "TRANSIENT_LOCAL"
            qos = QoSProfile(
                depth=10,
                history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            self.publishers_by_topic[conn.topic] = self.create_publisher(cls, conn.topic, qos)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self.publish_clock and not self.has_clock else None
        has_tf = any(c.topic == "/tf" for c in connections)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", 100) if publish_tf and not has_tf else None
        self.published = 0
        self.damaged = 0
        self.health = Health(self, warn_counters=("damaged messages",))  # /diagnostics: messages published, damaged ones
        self.health.fact("bag", self.bag)
        self.restart()
        self.create_timer(TICK_S, self.tick)
        self.get_logger().info(f"playing {self.bag}: {len(self.topics)} topics at rate {self.rate:g}{' (loop)' if self.loop else ''}")

    def restart(self) -> None:
        self.messages = read_messages(self.bag, [c.topic for c in self.topics])
        self.pending: tuple[str, str, int, bytes] | None = None  # the next message, once read
        self.start_ns = self.bag_start_ns + int(self.start_offset_s * 1e9)
        self.wall_start = time.monotonic() + (self.start_delay_s if self.published == 0 else 0.0)

    def _damaged(self, topic: str, msgtype: str, timestamp_ns: int, raw: bytes) -> bool:
        """True (and logged, throttled) for a message whose data does not decode as its type: a subscriber
        would fail on it. A type the bag tools' type store does not know is passed on unchecked."""
        try:
            decode(raw, msgtype)
        except UndecodableMessage as err:
            if err.unknown_type:
                return False
            self.damaged += 1
            self.health.count("damaged messages")
            self.get_logger().error(f"{topic}: message at {timestamp_ns} ns not published: {err}", throttle_duration_sec=THROTTLE_S)
            return True
        return False

    def publish_tf(self, msg, msgtype: str) -> None:
        """map (the state's frame) -> <id>/base_link for the state, or for every car of an array."""
        states = msg.states if msgtype.endswith("VehicleStateArray") else [msg]
        transforms = []
        for state in states:
            stamp = Time(sec=state.header.stamp.sec, nanosec=state.header.stamp.nanosec)
            frame = state.header.frame_id or "map"  # a state without a frame is in the track's
            p = state.pose.position
            transforms.append(base_link_transform(state.id, frame, stamp, p.x, p.y, quaternion_to_yaw(state.pose.orientation)))
        if transforms:
            if self.tf_pub is None:
                raise RuntimeError("publish_tf without a /tf publisher (there is one where the bag has no /tf and publish_tf is set)")
            self.tf_pub.publish(TFMessage(transforms=transforms))

    def tick(self) -> None:
        if self.ended_at is not None:
            if time.monotonic() - self.ended_at >= self.linger_s:
                raise SystemExit(1 if self.damaged else 0)
            return
        if time.monotonic() < self.wall_start:
            if not all(pub.get_subscription_count() > 0 for pub in self.publishers_by_topic.values()):
                return
            self.wall_start = time.monotonic()  # everyone is listening: start now
        bag_now_ns = self.start_ns + int((time.monotonic() - self.wall_start) * self.rate * 1e9)
        try:
            while True:
                if self.pending is None:
                    self.pending = next(self.messages)
                topic, msgtype, timestamp, raw = self.pending
                if timestamp < self.start_ns:
                    self.pending = None
                    continue
                if timestamp > bag_now_ns:
                    break
                if self._damaged(topic, msgtype, timestamp, raw):
                    self.pending = None
                    continue
                if self.clock_pub is not None:
                    self.clock_pub.publish(Clock(clock=s_to_stamp(timestamp * 1e-9)))
                self.publishers_by_topic[topic].publish(raw)
                self.published += 1
                self.health.count("messages")
                if self.tf_pub is not None and msgtype in STATE_TYPES:
                    self.publish_tf(decode(raw, msgtype), msgtype)
                self.pending = None
        except StopIteration:
            if self.loop:
                self.restart()
            else:
                damaged = f", {self.damaged} damaged messages not published" if self.damaged else ""
                (self.get_logger().error if self.damaged else self.get_logger().info)(f"end of bag: {self.published} messages published{damaged}")
                self.ended_at = time.monotonic()
        except BagError as err:
            self.get_logger().error(str(err))
            raise SystemExit(1) from None


def main(args: list[str] | None = None) -> int:
    try:
        return run_node("bag_player", BagPlayer, args)
    except SystemExit as done:
        return int(done.code or 0)


if __name__ == "__main__":
    sys.exit(main())
