"""simulator: owns time. Runs one episode of the core Simulator in lockstep with the planner nodes.

Each step of dt (sim time t): publish /clock t; publish every agent's <id>/odom and <id>/state and the
opponents array (every agent but the ego); plan the other cars for the step (``Simulator.plan_ahead``, while
the graph plans the ego); at a replanning step wait for the ego's Trajectory stamped t
(on <ego>/trajectory; after ``trajectory_timeout_s`` of wall time the last one is reused and a warning
logged); then step the core Simulator. The other cars drive the baseline planner inside the simulator
(w_strat = 0), exactly as in a core run. At the end the episode's metrics go to ``race_summary``
(std_msgs/String, JSON, latched) and to ``summary_file``. Every step also publishes /tf: map -> <id>/base_link
for every car (tf2_msgs/TFMessage).

``ego_control`` 'drive': the ego is driven by the AckermannDriveStamped commands on <ego>/drive (a
tracking_controller node between planner and simulator, as on a car): every step waits for the command
stamped with its state and applies its steering angle and acceleration; the trajectory is still waited for
at replanning steps (the Frenet start of the next plan comes from it). The same seed gives the same result as the
core run of the same scenario (see docs/simulator.md for the one caveat).
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np
import rclpy
from ackermann_msgs.msg import AckermannDriveStamped
from diagnostic_msgs.msg import DiagnosticArray
from hybrid_planner_msgs.msg import StrategyParams, Trajectory, VehicleState, VehicleStateArray
from lifecycle_msgs.msg import Transition as LifecycleTransition
from lifecycle_msgs.srv import ChangeState
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from hybrid_planner_ros.nodes.endpoints import QuietNode, node_path
from hybrid_planner_ros.nodes.executor import LeanExecutor
from hybrid_planner_ros.nodes.common import BOOKKEEPING_TOPICS, LATCHED_QOS, LATEST_QOS, NodeSettings, NodeStartupError, run_node
from hybrid_planner_ros.nodes.health import DIAGNOSTICS_TOPIC, Health
from hybrid_planner_ros.nodes.cdr import transforms_cdr, vehicle_state_array_cdr, vehicle_state_cdr
from hybrid_planner_ros.nodes.conversions import (
    car_state,
    odometry_msg,
    s_to_stamp,
    stamp_to_s,
    header_stamp_s,
    trajectory_bytes_to_plan,
)
from hybrid_planner_ros.sim.config import CollisionMode, TrackingMode, load_sim_config
from hybrid_planner_ros.sim.episodes import ExternalPolicy, build_scenario, scenario_policies
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle
from hybrid_planner_ros.settings import setting
from hybrid_planner_ros.sim.simulator import Simulator


MessageT = TypeVar("MessageT")  # wait_for_stamped: what a latest-message getter gives

MATCH_TIMEOUT_S = 5.0  # wall time to wait for the subscriptions to our topics to match before the first step


WAIT_BETWEEN_REPLANS = ("trajectory", "strategy", "none")


@dataclass(frozen=True)
class SimulatorNodeSettings:
    """The simulator node's parameters (values in config/simulator.yaml); all are read at start (read-only:
    a live change is refused, not ignored)."""

    scenario: str = setting("'T1', 'T5' or 'random' (then episode_index picks one of the set)", choices=("T1", "T5", "random"), read_only=True)
    episode_index: int = setting("index into the randomized set (scenario 'random')", "", 0, 1_000_000, read_only=True)
    track: str = setting("vendored track name or centre-line CSV path (its safe race line is computed and cached)", read_only=True)
    raceline_csv: str = setting("race-line CSV for a CSV track; '' = the computed safe line", read_only=True)
    seed: int = setting("episode seed", "", 0, 2**31 - 1, read_only=True)
    duration_s: float = setting("episode length; 0 = the scenario's own", "s", 0.0, 86_400.0, read_only=True)
    ego_id: str = setting("id of the externally planned car (its trajectory comes over the graph)", read_only=True)
    frame_id: str = setting("frame of the published poses", read_only=True)
    trajectory_timeout_s: float = setting("wall time to wait for the ego's trajectory before reusing the last", "s", 0.01, 600.0, read_only=True)
    max_consecutive_timeouts: int = setting(
        "end the episode with an error after this many steps in a row without the ego's trajectory", "", 1, 1_000_000, read_only=True
    )
    wait_between_replans: str = setting(
        "what answers a state between two replanning steps before the next step: 'trajectory' (the ego's, from a planner that "
        "plans every state), 'strategy' (the IRP node's StrategyParams for it, for a planner that plans the replanning steps "
        "only, plan_period_s: the IRP node's warm start carries over from state to state, so it must see every one) or 'none'",
        choices=WAIT_BETWEEN_REPLANS,
        read_only=True,
    )
    summary_file: str = setting("write the episode's metrics as JSON here ('' = do not)", read_only=True)
    startup_timeout_s: float = setting("wall time to wait for the ego planner to appear", "s", 0.0, 3600.0, read_only=True)
    settle_s: float = setting(
        "wall time between the graph being ready (every publisher matched, those of the managed nodes and of wait_for_topics as "
        "they report) and the first step; a graph with neither needs more (about 1.5 s), for its nodes to match each other",
        "s",
        0.0,
        600.0,
        read_only=True,
    )
    wait_for_topics: str = setting(
        "comma-separated topics that must have a publisher before the first step (e.g. 'irp,predictions': "
        "nodes that load a model publish only once it is loaded), whose publishers' reported matches are then waited for too; empty: none",
        read_only=True,
    )
    wait_for_subscriber: str = setting(
        "a node (e.g. 'recorder') that must subscribe to wait_for_subscriber_topics before the first step; '' = none", read_only=True
    )
    wait_for_subscriber_topics: str = setting(
        "comma-separated topics that wait_for_subscriber must subscribe to, of those that have a publisher once the managed "
        "nodes are up; '' = every topic that has one (a recorder of every topic)",
        read_only=True,
    )
    manage_nodes: str = setting(
        "comma-separated managed (lifecycle) nodes that the simulator configures and activates before the "
        "first step, in this order, through their change_state services (started with autostart false); "
        "'' = none",
        read_only=True,
    )
    sim_config: str = setting("core simulator settings YAML; '' = config/sim.yaml", read_only=True)
    collision_mode: str = setting(
        "'evaluation' (count) or 'data_generation' (penalise speeds)", choices=("evaluation", "data_generation"), read_only=True
    )
    ego_control: str = setting(
        "'trajectory': the simulator tracks the ego's trajectory itself; 'drive': it applies the "
        "AckermannDriveStamped commands on <ego>/drive (a tracking_controller node), one per step",
        choices=("trajectory", "drive"),
        read_only=True,
    )


@dataclass
class NodeReports:
    """The /diagnostics facts the start-up waits on: which managed node (``expected``) has built its track
    (``track``), and how many subscriptions each node's publishers have matched (``matched``, 'topic=count;...',
    Health), of every node that reports it."""

    expected: list[str]
    tracks: set[str] = field(default_factory=set)
    matched: dict[str, dict[str, int]] = field(default_factory=dict)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == "track" and status.name in self.expected:
                    self.tracks.add(status.name)
                elif kv.key == "matched":
                    pairs = (item.rpartition("=") for item in kv.value.split(";") if item)
                    self.matched[status.name] = {topic: int(count) for topic, _, count in pairs}

    def unmatched(self, reporters: list[str], count_subscribers) -> list[str]:
        """One line per node of ``reporters`` that has not reported, or per publisher of theirs with fewer matches
        than the subscriptions ``count_subscribers`` (the graph) shows on its topic."""
        lines = []
        for name in reporters:
            if name not in self.matched:
                lines.append(f"{name} has not reported its publishers")
                continue
            for topic, count in self.matched[name].items():
                if count < (seen := count_subscribers(topic)):
                    lines.append(f"{name}'s publisher of {topic} matched {count} of {seen} subscriptions")
        return lines


class SimulatorNode(QuietNode):
    """``executor``: the executor ``run`` spins while it waits (e.g. one shared with the other nodes in a
    test); None = an executor of its own."""

    def __init__(self, executor=None, **kwargs) -> None:
        super().__init__("simulator", **kwargs)
        self.executor_ = executor
        self.own_executor: LeanExecutor | None = None
        self.settings = NodeSettings(self, "simulator", SimulatorNodeSettings, {})
        own = self.settings.node
        self.seed, self.ego_id, self.frame_id = own.seed, own.ego_id, own.frame_id
        self.timeout_s, self.max_consecutive_timeouts = own.trajectory_timeout_s, own.max_consecutive_timeouts
        self.wait_between_replans, self.summary_file = own.wait_between_replans, own.summary_file
        self.startup_timeout_s, self.settle_s = own.startup_timeout_s, own.settle_s
        self.wait_for_topics = [t.strip() for t in own.wait_for_topics.split(",") if t.strip()]
        self.wait_for_subscriber = own.wait_for_subscriber
        self.wait_for_subscriber_topics = [t.strip() for t in own.wait_for_subscriber_topics.split(",") if t.strip()]
        self.manage_nodes = [n.strip() for n in own.manage_nodes.split(",") if n.strip()]
        self.lifecycle_transitions: dict[str, list[str]] = {}
        self.startup_marks: dict[str, float] = {}  # milestone -> unix time (mark)
        scenario_name, episode_index, track, raceline_csv = own.scenario, own.episode_index, own.track, own.raceline_csv
        duration_s, sim_config_file, collision_mode = own.duration_s, own.sim_config, own.collision_mode
        self.drive_control = own.ego_control == "drive"
        try:
            config = load_sim_config(sim_config_file or None)
            config = replace(config, collision_mode=CollisionMode(collision_mode))
            self.ref, self.vehicle = cached_reference(track, raceline_csv or None), cached_vehicle()
            self.scenario = build_scenario(scenario_name, self.ref, self.vehicle, episode_index, duration_s)
        except (ValueError, FileNotFoundError) as err:
            raise NodeStartupError(str(err)) from None
        if self.drive_control and config.tracking is not TrackingMode.KINEMATIC:
            raise NodeStartupError("ego_control 'drive' needs the kinematic tracking of config/sim.yaml (tracking: kinematic)")
        if self.ego_id != self.scenario.agent_ids[config.ego_index]:
            raise NodeStartupError(f"ego_id '{self.ego_id}' is not the scenario's ego '{self.scenario.agent_ids[config.ego_index]}'")
        self.external = ExternalPolicy()
        policies = scenario_policies(self.scenario, ego_policy=self.external, ego_index=config.ego_index, opponent_planner=config.opponent_planner)
        self.sim = Simulator(self.ref, self.vehicle, self.scenario, policies, config, self.seed)
        self.config = config
        self.clock_pub = self.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.odom_pubs = {a: self.create_publisher(Odometry, f"{a}/odom", LATEST_QOS) for a in self.scenario.agent_ids}
        self.state_pubs = {a: self.create_publisher(VehicleState, f"{a}/state", LATEST_QOS) for a in self.scenario.agent_ids}
        self.opponents_pub = self.create_publisher(VehicleStateArray, "opponents", LATEST_QOS)
        self.summary_pub = self.create_publisher(String, "race_summary", LATCHED_QOS)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", QoSProfile(depth=100))
        self.drive = None
        self.drive_timeouts = 0
        if self.drive_control:
            self.create_subscription(AckermannDriveStamped, f"{self.ego_id}/drive", self.on_drive, LATEST_QOS)
        self.trajectory: bytes | None = None  # the last Trajectory, as CDR bytes
        # Taken as bytes and read with numpy (nodes/cdr.py): 31 TrajectoryPoint objects a step otherwise.
        self.create_subscription(Trajectory, f"{self.ego_id}/trajectory", self.on_trajectory, LATEST_QOS, raw=True)
        self.strategy: bytes | None = None  # the last StrategyParams, as CDR bytes (only its stamp is read)
        if self.wait_between_replans == "strategy":
            self.create_subscription(StrategyParams, "strategy", self.on_strategy, LATEST_QOS, raw=True)
        self.strategy_timeouts = 0
        self.timeouts = 0
        self.consecutive_timeouts = 0
        # /diagnostics: steps, the ego's answers (trajectory and drive timeouts warn), the episode
        self.health = Health(self, inputs=("ego trajectory",), warn_counters=("trajectory timeouts", "drive timeouts", "strategy timeouts"))
        self.health.fact("scenario", self.scenario.name)
        self.health.fact("ego control", own.ego_control)
        self.get_logger().info(f"scenario {self.scenario.name}: {self.scenario.n_agents} cars, {self.scenario.duration_s:.1f} s, seed {self.seed}")

    def spin(self, timeout_s: float) -> None:
        if self.executor_ is None:
            self.executor_ = self.own_executor = LeanExecutor()
            self.executor_.add_node(self)
        self.executor_.spin_once(timeout_sec=timeout_s)

    def destroy_node(self) -> None:
        if self.own_executor is not None:
            self.own_executor.shutdown()  # it holds our entities' handles until then
        super().destroy_node()

    def on_trajectory(self, data: bytes) -> None:
        self.health.received("ego trajectory")
        self.trajectory = data

    def on_strategy(self, data: bytes) -> None:
        self.strategy = data

    def wait_for_stamped(
        self, latest: Callable[[], MessageT | None], stamp_s: Callable[[MessageT], float], t_s: float, poll_s: float
    ) -> MessageT | None:
        """The message ``latest()`` returns once its stamp (``stamp_s``) is t, spinning ``poll_s`` between looks;
        None after trajectory_timeout_s. The callers wait for a stamp, not for any message: a late answer to the
        state before must not stand for this one."""
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            message = latest()
            if message is not None and abs(stamp_s(message) - t_s) < 1e-6:
                return message
            self.spin(poll_s)
        return None

    def wait_for_strategy(self, t_s: float) -> None:
        """Wait for the IRP node's StrategyParams stamped t (``wait_between_replans`` 'strategy'); after the timeout the
        step goes on, warned and counted."""
        if self.wait_for_stamped(lambda: self.strategy, header_stamp_s, t_s, 0.01) is not None:
            return
        self.strategy_timeouts += 1
        self.health.count("strategy timeouts")
        self.get_logger().warn(f"no strategy for t = {t_s:.2f} s after {self.timeout_s:.1f} s: stepping on")

    def on_drive(self, msg: AckermannDriveStamped) -> None:
        self.drive = msg

    def wait_for_drive(self, t_s: float) -> tuple[float, float] | None:
        """The ego's (steering angle, acceleration) commanded for the state at t; None after the timeout (then the
        simulator tracks the plan itself for this step, warned)."""
        msg = self.wait_for_stamped(lambda: self.drive, lambda m: stamp_to_s(m.header.stamp), t_s, 0.002)
        if msg is not None:
            return float(msg.drive.steering_angle), float(msg.drive.acceleration)
        self.drive_timeouts += 1
        self.health.count("drive timeouts")
        self.get_logger().warn(f"no drive command for t = {t_s:.2f} s after {self.timeout_s:.1f} s: tracking the plan in the simulator for this step")
        return None

    def publish_states(self, t_s: float) -> None:
        stamp = s_to_stamp(t_s)
        sec, nanosec, frame = stamp.sec, stamp.nanosec, self.frame_id
        obs = self.sim.observation(predict=False)  # the prediction node predicts; the core's is for its own opponents
        cars = [
            car_state(agent, obs.x_m[i], obs.y_m[i], obs.yaw_rad[i], obs.v_mps[i], obs.a_mps2[i], obs.frenet_state(i))
            for i, agent in enumerate(self.scenario.agent_ids)
        ]
        # As CDR bytes (nodes/cdr.py): building the message objects was most of a step's publishing.
        others = [car for i, car in enumerate(cars) if i != self.config.ego_index]
        # The opponents first: prediction and IRP nodes react to them before the ego state triggers the plan.
        self.opponents_pub.publish(vehicle_state_array_cdr(others, frame, sec, nanosec))
        self.tf_pub.publish(transforms_cdr([(f"{car.agent_id}/base_link", car.x_m, car.y_m, car.yaw_rad) for car in cars], frame, sec, nanosec))
        for car in cars:
            if self.odom_pubs[car.agent_id].get_subscription_count():  # built only for a listener
                self.odom_pubs[car.agent_id].publish(odometry_msg(car.agent_id, frame, stamp, car.x_m, car.y_m, car.yaw_rad, car.v_mps))
            self.state_pubs[car.agent_id].publish(vehicle_state_cdr(car, frame, sec, nanosec))

    def wait_for_trajectory(self, t_s: float, use: bool) -> None:
        """Wait for the ego's trajectory stamped t; ``use`` hands it to the simulator (a replanning step)."""
        data = self.wait_for_stamped(lambda: self.trajectory, header_stamp_s, t_s, 0.01)
        if data is not None:
            self.consecutive_timeouts = 0
            try:
                _, plan = trajectory_bytes_to_plan(data)
                if use:
                    self.external.set_plan(plan)
                return
            except ValueError as err:
                self.get_logger().error(f"unusable ego trajectory ({err}); reusing the last one")
        self.timeouts += 1
        self.consecutive_timeouts += 1
        self.health.count("trajectory timeouts")
        self.get_logger().warn(f"no ego trajectory for t = {t_s:.2f} s after {self.timeout_s:.1f} s: reusing the last one")
        if use and not self.external.has_plan():
            raise NodeStartupError("the ego planner never answered: is sampling_planner running on this graph?")
        if self.consecutive_timeouts >= self.max_consecutive_timeouts:
            raise NodeStartupError(
                f"no ego trajectory for {self.consecutive_timeouts} steps in a row (up to t = {t_s:.2f} s): "
                "the planner stopped answering; ending the episode"
            )

    def wait_for_graph(self) -> None:
        """Until the managed nodes are active and have built their tracks, the ego planner subscribes to the ego
        state and publishes trajectories, every topic of ``wait_for_topics`` has a publisher, every subscription
        to our topics has matched and every publisher of the managed nodes has matched every subscription the
        graph shows on its topic; then ``settle_s``."""
        deadline = time.monotonic() + self.startup_timeout_s
        self.mark("simulator_up")
        with self.node_reports() as reports:  # listening from before the bring-up: a node reports its track once it has built it
            self.bring_up(self.manage_nodes, deadline)
            self.mark("nodes_activated")
            while waiting := sorted(set(reports.expected) - reports.tracks):
                if time.monotonic() > deadline:
                    raise NodeStartupError(
                        f"{', '.join(waiting)} did not report a track after {self.startup_timeout_s:.0f} s; is track_server running?"
                    )
                self.spin(0.05)
            self.mark("tracks_built")
            self.wait_for_endpoints(deadline)
            self.mark("subscriptions_matched")
            # A message from prediction or IRP to the planner (or from any of them to a recorder) sent before its
            # publisher has matched is lost, and the race differs from the same race run again: wait until each
            # managed node, and each publisher of wait_for_topics, reports that its publishers have matched every
            # subscription we see on their topics.
            reporters = sorted(set(reports.expected) | self.publishers_of(self.wait_for_topics))
            match_deadline = time.monotonic() + MATCH_TIMEOUT_S
            while unmatched := reports.unmatched(reporters, self.count_subscribers):
                if time.monotonic() > match_deadline:
                    self.get_logger().warn(f"{'; '.join(unmatched)} after {MATCH_TIMEOUT_S:.0f} s (incompatible QoS?): starting anyway")
                    break
                self.spin(0.01)
            self.mark("publishers_matched")
        end = time.monotonic() + self.settle_s
        while time.monotonic() < end:
            self.spin(0.05)

    def wait_for_endpoints(self, deadline: float) -> None:
        """The planner, a controller, ``wait_for_topics``, a recorder's subscriptions, and every subscription to
        our own topics matched."""
        topic_state, topic_traj = f"{self.ego_id}/state", f"{self.ego_id}/trajectory"
        while not (self.count_subscribers(topic_state) > 0 and self.count_publishers(topic_traj) > 0):
            if time.monotonic() > deadline:
                raise NodeStartupError(
                    f"no planner on the graph after {self.startup_timeout_s:.0f} s (nobody subscribes to {topic_state} and publishes {topic_traj})"
                )
            self.spin(0.05)
        topic_odom, topic_drive = f"{self.ego_id}/odom", f"{self.ego_id}/drive"
        while self.drive_control and not (self.count_subscribers(topic_odom) > 0 and self.count_publishers(topic_drive) > 0):
            if time.monotonic() > deadline:
                raise NodeStartupError(
                    f"no controller on the graph after {self.startup_timeout_s:.0f} s (ego_control drive: nobody "
                    f"subscribes to {topic_odom} and publishes {topic_drive}); is tracking_controller running?"
                )
            self.spin(0.05)
        while missing := [t for t in self.wait_for_topics if self.count_publishers(t) == 0]:
            if time.monotonic() > deadline:
                raise NodeStartupError(
                    f"no publisher of {', '.join(missing)} after {self.startup_timeout_s:.0f} s "
                    f"(wait_for_topics); is that node running on this graph?"
                )
            self.spin(0.05)
        # A recorder subscribes to a topic only after it has discovered a publisher of it, and some publishers
        # appear only at their node's configure: without this wait the bag can lack a race's first messages.
        every_topic_deadline = time.monotonic() + MATCH_TIMEOUT_S
        while self.wait_for_subscriber and (missing := self.unsubscribed_topics()):
            if not self.wait_for_subscriber_topics and time.monotonic() > every_topic_deadline:
                self.get_logger().warn(
                    f"{self.wait_for_subscriber} does not subscribe to {', '.join(missing)} after {MATCH_TIMEOUT_S:.0f} s "
                    "(a message type it cannot load?): starting anyway"
                )
                break
            if time.monotonic() > deadline:
                raise NodeStartupError(
                    f"{self.wait_for_subscriber} does not subscribe to {', '.join(missing)} after "
                    f"{self.startup_timeout_s:.0f} s (wait_for_subscriber); is it running on this graph?"
                )
            self.spin(0.02)
        # A message published before a subscription has matched is lost, and a lost first state changes the
        # race: wait until every subscription the graph shows on our topics has matched our publisher. One
        # that never matches (a QoS it cannot get) is warned about after MATCH_TIMEOUT_S, not waited for.
        match_deadline = time.monotonic() + MATCH_TIMEOUT_S
        while unmatched := self.unmatched_topics():
            if time.monotonic() > match_deadline:
                self.get_logger().warn(
                    f"subscriptions of {', '.join(unmatched)} not matched after {MATCH_TIMEOUT_S:.0f} s (incompatible QoS?): starting anyway"
                )
                break
            self.spin(0.01)

    def publishers_of(self, topics: list[str]) -> set[str]:
        """The fully qualified names of the nodes that publish ``topics`` (the graph's view)."""
        return {node_path(info) for topic in topics for info in self.get_publishers_info_by_topic(self.resolve_topic_name(topic))}

    def mark(self, milestone: str) -> None:
        """The wall time (unix) a start-up milestone was reached, for the summary's start-up breakdown."""
        self.startup_marks[milestone] = time.time()

    def bring_up(self, names: list[str], deadline: float) -> None:
        """configure then activate the managed nodes ``names`` (in our namespace) through their change_state
        services, as ``ros2 lifecycle set`` does: each transition asked of every node at once, so that one node's
        slow configure (its track tables, its model) does not hold up the others'. A node that is not there or
        refuses stops the race with one line."""
        clients = {name: self.create_client(ChangeState, f"{name}/change_state") for name in names}
        try:
            while missing := [name for name, client in clients.items() if not client.service_is_ready()]:
                if time.monotonic() > deadline:
                    raise NodeStartupError(
                        f"no lifecycle service {clients[missing[0]].srv_name} after {self.startup_timeout_s:.0f} s "
                        f"(manage_nodes): is {missing[0]} running on this graph with autostart false?"
                    )
                self.spin(0.05)
            for label, transition in (("configure", LifecycleTransition.TRANSITION_CONFIGURE), ("activate", LifecycleTransition.TRANSITION_ACTIVATE)):
                request = ChangeState.Request(transition=LifecycleTransition(id=transition))
                futures = {name: client.call_async(request) for name, client in clients.items()}
                while waiting := [name for name, future in futures.items() if not future.done()]:
                    if time.monotonic() > deadline:
                        raise NodeStartupError(f"{waiting[0]} did not answer {clients[waiting[0]].srv_name} after {self.startup_timeout_s:.0f} s")
                    self.spin(0.02)
                for name, future in futures.items():
                    if not future.result().success:
                        raise NodeStartupError(f"{name} refused {label} (its log says why)")
                    self.lifecycle_transitions.setdefault(name, []).append(label)
        finally:
            for client in clients.values():
                self.destroy_client(client)

    @contextlib.contextmanager
    def node_reports(self):
        """What the managed nodes report on /diagnostics while the graph comes up (NodeReports). A node turns the
        latched track into its reference (the planner its tables too) in its own callback, seconds on a loaded
        start; a first state that comes before that is not predicted or planned, and the race differs from the
        same race run again."""
        namespace = self.get_namespace().rstrip("/")
        reports = NodeReports(expected=[f"{namespace}/{name}" for name in self.manage_nodes])
        subscription = self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, reports.on_diagnostics, 50)
        try:
            yield reports
        finally:
            self.destroy_subscription(subscription)

    def unsubscribed_topics(self) -> list[str]:
        """The topics with a publisher that the node wait_for_subscriber does not subscribe to yet: of
        wait_for_subscriber_topics, or of every topic on the graph but its bookkeeping when that is empty. A
        topic nobody publishes is left out: a recorder cannot subscribe to it before it has a publisher."""
        if self.wait_for_subscriber_topics:
            names = [self.resolve_topic_name(topic) for topic in self.wait_for_subscriber_topics]
        else:
            names = [name for name, _ in self.get_topic_names_and_types() if name not in BOOKKEEPING_TOPICS]
        return [
            name
            for name in names
            if self.count_publishers(name) > 0
            and self.wait_for_subscriber not in {info.node_name for info in self.get_subscriptions_info_by_topic(name)}
        ]

    def unmatched_topics(self) -> list[str]:
        """Our topics with subscriptions on the graph that our publisher has not matched yet."""
        publishers = [self.clock_pub, self.opponents_pub, self.tf_pub, *self.state_pubs.values(), *self.odom_pubs.values()]
        return [p.topic_name for p in publishers if p.get_subscription_count() < self.count_subscribers(p.topic_name)]

    def run(self) -> dict:
        self.wait_for_graph()
        n_steps = int(round(self.scenario.duration_s / self.config.dt_s))
        replan_every = self.config.replan_steps
        wall_start = time.monotonic()
        first_step_unix_s = time.time()  # for start-up figures (hybrid-bench graph); never feeds the episode
        # Where a step's wall time goes (hybrid-bench graph): publishing, planning the other cars (while the
        # graph plans the ego, on the other core), waiting for the state's answer (the ego's trajectory, or between
        # replanning steps what wait_between_replans names: what is left of every hop and node behind it), and the
        # core step.
        phases: dict[str, list[float]] = {"publish": [], "plan_others": [], "wait_for_trajectory": [], "core_step": []}
        while self.sim.step_count < n_steps and rclpy.ok():
            t_s = self.sim.time_s
            started = time.perf_counter()
            self.clock_pub.publish(Clock(clock=s_to_stamp(t_s)))
            self.publish_states(t_s)
            published = time.perf_counter()
            self.sim.plan_ahead(skip=(self.config.ego_index,))
            planned = time.perf_counter()
            replan = self.sim.step_count % replan_every == 0
            if replan or self.wait_between_replans == "trajectory":
                self.wait_for_trajectory(t_s, use=replan)
            elif self.wait_between_replans == "strategy":
                self.wait_for_strategy(t_s)
            command = self.wait_for_drive(t_s) if self.drive_control else None
            self.spin(0.0)
            answered = time.perf_counter()
            if command is None:
                self.sim.step()
            else:
                self.sim.step(ego_command=command)
            self.health.count("steps")
            for name, seconds in zip(phases, (published - started, planned - published, answered - planned, time.perf_counter() - answered)):
                phases[name].append(seconds)
        self.clock_pub.publish(Clock(clock=s_to_stamp(self.sim.time_s)))
        self.publish_states(self.sim.time_s)
        summary = {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "wall_s": round(time.monotonic() - wall_start, 2),
            "first_step_unix_s": first_step_unix_s,
            "startup_marks_unix_s": self.startup_marks,
            "trajectory_timeouts": self.timeouts,
            **({"strategy_timeouts": self.strategy_timeouts} if self.wait_between_replans == "strategy" else {}),
            "agent_ids": list(self.scenario.agent_ids),
            "ego_control": self.settings.node.ego_control,
            **({"drive_timeouts": self.drive_timeouts} if self.drive_control else {}),
            "lifecycle_transitions": self.lifecycle_transitions,
            "step_wall_ms": {name: _median_p95_ms(values) for name, values in phases.items()},
            "metrics": asdict(self.sim.metrics()),
        }
        text = json.dumps(summary)
        self.summary_pub.publish(String(data=text))
        if self.summary_file:
            Path(self.summary_file).parent.mkdir(parents=True, exist_ok=True)
            Path(self.summary_file).write_text(json.dumps(summary, indent=2) + "\n")
        self.get_logger().info(f"episode done: {text}")
        return summary


def _median_p95_ms(seconds: list[float]) -> dict:
    if not seconds:
        return {"median": None, "p95": None, "total_s": 0.0}
    values = np.asarray(seconds) * 1e3
    return {
        "median": round(float(np.median(values)), 3),
        "p95": round(float(np.percentile(values, 95)), 3),
        "total_s": round(float(values.sum()) / 1e3, 3),
    }


def _run_episode(node: SimulatorNode) -> None:
    node.run()
    # Keep the latched summary available a moment for late subscribers.
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        node.spin(0.05)


def main(args: list[str] | None = None) -> int:
    return run_node("simulator", SimulatorNode, args, body=_run_episode)


if __name__ == "__main__":
    sys.exit(main())
