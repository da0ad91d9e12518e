"""What a node reports on /diagnostics (diagnostic_msgs/DiagnosticArray), once a second of wall time.

One DiagnosticStatus per node, named after the node: for every input the age of its newest message and
its rate over the last period (wall clock: sim time may stand still while the simulator waits), the
node's counters (plans, fallbacks, ...), its latency (median and max over the last period, when it has
one), fixed facts (model loaded, track), and the last error with its age. Level: ERROR when the last error
is younger than ``error_hold_s``; WARN when an input is older than ``stale_after_s`` (or never came), a
warn counter grew in the last period, or another node's endpoint cannot talk to one of this node's (QoS or
type, nodes/endpoints.py: the check that replaces rclpy's default event handlers); OK otherwise.

The timer runs on the steady clock, so /diagnostics comes on time whether or not /clock runs.
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Header

from hybrid_planner_ros.nodes.endpoints import EndpointCheck

DIAGNOSTICS_TOPIC = "/diagnostics"  # absolute, as diagnostic aggregators expect
PERIOD_S = 1.0
STALE_AFTER_S = 1.0
ERROR_HOLD_S = 5.0
MATCH_CHECK_S = 0.02  # how often the matched fact is checked for a change (a few calls; published only on change)
UNWATCHED_TOPICS = ("/parameter_events", "/rosout", DIAGNOSTICS_TOPIC)  # rclpy's and our own reports: not a race's messages


class Health:
    """A node's health for /diagnostics (module doc). ``inputs``: the input names, reported from the start
    (never received: WARN); ``warn_counters``: counters whose growth in a period is a WARN (e.g. fallbacks)."""

    def __init__(self, node: Node, inputs: tuple[str, ...] = (), warn_counters: tuple[str, ...] = (), period_s: float = PERIOD_S) -> None:
        self.node = node
        self.period_s = period_s
        self.last_seen: dict[str, float | None] = {name: None for name in inputs}
        self.in_period: Counter = Counter()
        self.counters: Counter = Counter()
        self.counters_at_last_report: Counter = Counter()
        self.warn_counters = warn_counters
        self.latencies_ms: list[float] = []
        self.facts: dict[str, str] = {}
        self.last_error: tuple[str, float] | None = None
        self.endpoints = EndpointCheck(node)
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.matched: str | None = None
        # Checked often until the first input comes (a race starts only once everything has matched), then with
        # each report: in a race the timer would be one more wake-up in every node, every few steps.
        self.match_timer = node.create_timer(MATCH_CHECK_S, self.report_matches, clock=Clock(clock_type=ClockType.STEADY_TIME)) if inputs else None

    def received(self, name: str) -> None:
        self.last_seen[name] = time.monotonic()
        self.in_period[name] += 1
        if self.match_timer is not None:
            self.match_timer.cancel()
            self.match_timer = None

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] += n

    def latency(self, ms: float) -> None:
        self.latencies_ms.append(float(ms))

    def fact(self, key: str, value: object) -> None:
        self.facts[key] = str(value)

    def track_built(self, name: str, length_m: float) -> None:
        """The ``track`` fact, published now rather than at the next period: a simulator that brings the graph
        up waits for it (SimulatorNode.tracks_reported)."""
        self.fact("track", f"{name} ({length_m:.1f} m)")
        self.publish()

    def report_matches(self) -> None:
        """The ``matched`` fact: how many subscriptions each of the node's publishers has matched, as
        'topic=count;...', published as soon as it changes. A message sent before its subscriber is matched is
        lost; a simulator that brings the graph up waits until every publisher of the nodes it manages has
        matched every subscription it sees on the graph (SimulatorNode.wait_for_graph), which it cannot see
        from its own publishers."""
        if self.report_matches_quietly():
            self.publish()

    def report_matches_quietly(self) -> bool:
        """Update the ``matched`` fact; whether it changed."""
        counts = sorted((p.topic_name, p.get_subscription_count()) for p in self.node.publishers if p.topic_name not in UNWATCHED_TOPICS)
        matched = ";".join(f"{topic}={count}" for topic, count in counts)
        if matched == self.matched:
            return False
        self.matched = matched
        self.fact("matched", matched)
        return True

    def noted(self, text: str) -> str:
        """Keep ``text`` as the last error and give it back, for the caller's own log line
        (``get_logger().error(health.noted(...))``: rclpy throttles per calling line, so the call stays there)."""
        self.last_error = (text, time.monotonic())
        return text

    def status(self) -> DiagnosticStatus:
        """The node's DiagnosticStatus now; starts a new period (rates, latency, counter growth)."""
        now = time.monotonic()
        values, level, problems = [], DiagnosticStatus.OK, []
        for name, seen in self.last_seen.items():
            age = None if seen is None else now - seen
            values.append(KeyValue(key=f"{name} age [s]", value="never" if age is None else f"{age:.3f}"))
            values.append(KeyValue(key=f"{name} rate [Hz]", value=f"{self.in_period[name] / self.period_s:.1f}"))
            if age is None or age > STALE_AFTER_S:
                level = max(level, DiagnosticStatus.WARN)
                problems.append(f"no {name}" if age is None else f"{name} {age:.1f} s old")
        for name in sorted(self.counters):
            values.append(KeyValue(key=name, value=str(self.counters[name])))
            if name in self.warn_counters and self.counters[name] > self.counters_at_last_report[name]:
                level = max(level, DiagnosticStatus.WARN)
                problems.append(f"{self.counters[name] - self.counters_at_last_report[name]} {name}")
        if self.latencies_ms:
            values.append(KeyValue(key="latency median [ms]", value=f"{float(np.median(self.latencies_ms)):.3f}"))
            values.append(KeyValue(key="latency max [ms]", value=f"{max(self.latencies_ms):.3f}"))
        values += [KeyValue(key=k, value=v) for k, v in self.facts.items()]
        for fault in self.endpoints.faults():
            level = max(level, DiagnosticStatus.WARN)
            problems.append(fault)
        if self.last_error is not None:
            text, when = self.last_error
            values += [KeyValue(key="last error", value=text), KeyValue(key="last error age [s]", value=f"{now - when:.1f}")]
            if now - when < ERROR_HOLD_S:
                level = DiagnosticStatus.ERROR
                problems.insert(0, text)
        self.in_period.clear()
        self.latencies_ms = []
        self.counters_at_last_report = Counter(self.counters)
        return DiagnosticStatus(
            level=level, name=self.node.get_fully_qualified_name(), message="; ".join(problems) or "OK", hardware_id="", values=values
        )

    def publish(self) -> None:
        self.report_matches_quietly()
        self.pub.publish(DiagnosticArray(header=Header(stamp=self.node.get_clock().now().to_msg()), status=[self.status()]))
