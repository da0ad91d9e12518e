"""sampling_planner: plans a trajectory for one car on each new ego state (or at a fixed rate).

Inputs (relative names): track (latched Track), the ego state from one source (``ego_input``: ego/state
as VehicleState, or ego/odom as Odometry; one source, so one plan per state), irp (Path), strategy
(StrategyParams), predictions (PredictionArray), opponents (VehicleStateArray, for the weight schedule).
Outputs: trajectory (Trajectory) and trajectory_path (Path for RViz, published while something subscribes).

Every setting is a parameter from config/sampling_planner.yaml (``planner.*``, ``schedule.*`` and the
node's own); ``ros2 param set`` of any of them is checked as a whole and used from the next cycle, or
refused with the reason. The weight of J_strat is the core's: ``planner.w_strat``, times the schedule's
factor of the opponents' gaps (planning/schedule.py), 0 in ``mode`` baseline. Bad inputs never raise out of
a callback: no track -> no plan and a warning; stale or missing IRP -> w = 0 with a throttled warning; NaN
or off-track state -> a logged error and a braking trajectory.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from hybrid_planner_msgs.msg import PredictionArray, StrategyParams, Track, Trajectory, VehicleState, VehicleStateArray
from nav_msgs.msg import Path

from hybrid_planner_ros.nodes.cdr import PathPoints
from hybrid_planner_ros.nodes.common import (
    LATCHED_QOS,
    LATEST_QOS,
    WAIT_SLACK_S,
    on_grid,
    NodeSettings,
    NodeStartupError,
    restart_wait,
    run_node,
    subscribe_odometry,
    wait_timer,
)
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.nodes.managed import ManagedNode
from hybrid_planner_ros.nodes.conversions import (
    frenet_from_pose,
    path_points_from_bytes,
    path_to_irp,
    plan_to_path_bytes,
    plan_to_trajectory_bytes,
    pose_from_vehicle_state,
    predictions_from_msg,
    s_to_stamp,
    stamp_to_s,
    states_to_frenet,
    track_msg_to_reference,
)
from hybrid_planner_ros.planning.config import PlannerConfig
from hybrid_planner_ros.planning.ego_state import is_off_track
from hybrid_planner_ros.planning.planner import SamplingPlanner
from hybrid_planner_ros.planning.schedule import WStratSchedule
from hybrid_planner_ros.planning.types import IRP, FrenetState
from hybrid_planner_ros.settings import setting
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle

THROTTLE_S = 2.0
LAST_GOOD_MAX_AGE_S = 1.0  # an invalid ego state brakes from the last valid one only while it is this recent [s]
MODES = ("hybrid", "baseline")


@dataclass(frozen=True)
class PlannerNodeSettings:
    """The node's own parameters (the planner's and the schedule's are PlannerConfig and WStratSchedule)."""

    mode: str = setting("'hybrid': J_strat with the IRP and p_vel from StrategyParams; 'baseline': w_strat = 0 and the node's p_vel", choices=MODES)
    agent_id: str = setting("id written into each Trajectory")
    frame_id: str = setting("frame of the published poses")
    ego_input: str = setting(
        "ego state source: 'state' (VehicleState on ego/state) or 'odom' (Odometry on ego/odom)", choices=("state", "odom"), read_only=True
    )
    vehicle_file: str = setting("vehicle YAML; '' = config/vehicle_eav24.yaml", read_only=True)
    use_strategy_speed: bool = setting("hybrid: scale the target speed by p_vel from StrategyParams")
    p_vel: float = setting("target speed scale when no fresh StrategyParams is there", "", 0.1, 2.0)
    wait_for_predictions_s: float = setting(
        "lockstep: hold a state until predictions as new as it arrive, at most this long (wall); 0 = never", "s", 0.0, 60.0
    )
    wait_for_irp_s: float = setting(
        "lockstep, hybrid: hold a state until an IRP (and opponents, with the schedule) as new as it arrives; 0 = never", "s", 0.0, 60.0
    )
    irp_timeout_s: float = setting("IRP, strategy and opponents older than this (vs the ego state) are stale", "s", 0.0, 60.0)
    prediction_timeout_s: float = setting("predictions older than this are ignored", "s", 0.0, 60.0)
    offtrack_tolerance_m: float = setting("car centre this far beyond an edge counts as off track", "m", 0.0, 50.0)
    plan_rate_hz: float = setting(
        "0 = plan on each new ego state (lockstep); > 0 = plan at this rate on the newest state", "Hz", 0.0, 1000.0, read_only=True
    )
    plan_period_s: float = setting(
        "lockstep: plan only the ego states stamped at multiples of this (a simulator's replanning instants); 0 = every state",
        "s",
        0.0,
        60.0,
        read_only=True,
    )
    autostart: bool = setting("configure and activate at start (false: wait for the lifecycle transitions)", read_only=True)


class SamplingPlannerNode(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("sampling_planner", **kwargs)
        self.settings = NodeSettings(self, "sampling_planner", PlannerNodeSettings, {"planner": PlannerConfig, "schedule": WStratSchedule})
        own = self.settings.node
        try:
            self.vehicle = load_vehicle(own.vehicle_file or None)
        except (ConfigError, ValueError) as err:
            raise NodeStartupError(str(err)) from None
        optional = ("irp", "strategy") if own.mode == "hybrid" else ()
        self.health = Health(self, inputs=("ego", "predictions", "opponents", *optional), warn_counters=("fallbacks", "braking"))
        self.lockstep = own.plan_rate_hz <= 0.0
        self.start(own.autostart)

    def reset_state(self) -> None:
        self.reference: Reference | None = None
        self.planner: SamplingPlanner | None = None
        self.planner_version = -1
        self.irp_msg: PathPoints | None = None
        self.irp: IRP | None = None
        self.strategy: StrategyParams | None = None
        self.predictions: PredictionArray | None = None
        self.opponents: VehicleStateArray | None = None
        self.pending_pose: dict | None = None
        self.last_good_state: FrenetState | None = None
        self.last_good_t_s = 0.0
        self.last_s: float | None = None
        self.held_since = 0.0

    def configure(self) -> None:
        own = self.settings.node
        self.create_subscription(Track, "track", self.on_track, LATCHED_QOS)
        if own.ego_input == "odom":
            subscribe_odometry(self, "ego/odom", own.frame_id, self.on_pose, self.health.noted)
        else:
            self.create_subscription(VehicleState, "ego/state", lambda m: self.on_pose(pose_from_vehicle_state(m)), LATEST_QOS)
        self.create_subscription(Path, "irp", self.on_irp, LATEST_QOS, raw=True)  # read as arrays (nodes/cdr.py)
        self.create_subscription(StrategyParams, "strategy", self.on_strategy, LATEST_QOS)
        self.create_subscription(PredictionArray, "predictions", self.on_predictions, LATEST_QOS)
        self.create_subscription(VehicleStateArray, "opponents", self.on_opponents, LATEST_QOS)
        self.traj_pub = self.create_lifecycle_publisher(Trajectory, "trajectory", LATEST_QOS)
        self.path_pub = self.create_lifecycle_publisher(Path, "trajectory_path", LATEST_QOS)
        if not self.lockstep:
            self.create_timer(1.0 / own.plan_rate_hz, self.on_timer)
        else:
            # Planning is event-driven (each input's callback tries); this timer only ends a wait that ran out.
            # It runs only while a state is held, on the wall clock: the sim clock stands still while the
            # simulator waits for us.
            self.wait_timer = wait_timer(self, self.plan_when_ready)

    @property
    def hybrid(self) -> bool:
        return self.settings.node.mode == "hybrid" and self.settings["planner"].w_strat > 0.0

    def current_planner(self) -> SamplingPlanner | None:
        """The planner for the track and the current ``planner.*`` settings (rebuilt after a change)."""
        if self.reference is None:
            return None
        if self.planner is None or self.planner_version != self.settings.version:
            config = self.settings["planner"]
            if self.planner is None or self.planner.config != config:
                self.planner = SamplingPlanner.create(self.reference, self.vehicle, config)
            self.planner_version = self.settings.version
        return self.planner

    def track_reference(self) -> Reference:
        """The track, for the steps of a plan (planning starts only once it is known)."""
        if self.reference is None:
            raise RuntimeError("sampling_planner: a plan step ran before the track arrived")
        return self.reference

    # -- inputs ---------------------------------------------------------------------------------------
    def on_track(self, msg: Track) -> None:
        try:
            ref = self.reference = track_msg_to_reference(msg)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"ignoring invalid Track message: {err}"))
            return
        self.planner, self.irp = None, None
        self.current_planner()  # its tables take seconds on a long track: build them now, not in the first cycle
        self.health.track_built(ref.name, ref.length_m)  # after the tables: it says the planner is ready
        w = self.settings["planner"].w_strat
        schedule = " with the schedule" if self.settings["schedule"].enabled else ""
        self.get_logger().info(f"planning on track '{ref.name}' ({ref.length_m:.1f} m), {self.settings.node.mode} planner, w_strat = {w:g}{schedule}")

    def on_irp(self, data: bytes) -> None:
        self.health.received("irp")
        try:
            points = path_points_from_bytes(data)
        except ValueError as err:
            self.get_logger().error(f"ignoring an IRP that is not a Path: {err}", throttle_duration_sec=THROTTLE_S)
            return
        self.irp_msg, self.irp = points, None  # projected onto the track lazily, once per message, when a plan needs it
        self.plan_when_ready()

    def on_strategy(self, msg: StrategyParams) -> None:
        self.health.received("strategy")
        self.strategy = msg
        self.plan_when_ready()

    def on_predictions(self, msg: PredictionArray) -> None:
        self.health.received("predictions")
        self.predictions = msg
        self.plan_when_ready()

    def on_opponents(self, msg: VehicleStateArray) -> None:
        self.health.received("opponents")
        self.opponents = msg
        self.plan_when_ready()

    def on_pose(self, pose: dict) -> None:
        self.health.received("ego")
        period = self.settings.node.plan_period_s
        if self.lockstep and period > 0.0 and not on_grid(pose["t_s"], 1.0 / period):
            return  # a state between the planning instants: nobody waits for its trajectory
        self.pending_pose = pose
        self.held_since = time.monotonic()
        if self.lockstep:
            self.plan_when_ready()
            if self.pending_pose is not None:
                own = self.settings.node
                restart_wait(self.wait_timer, max(own.wait_for_predictions_s, own.wait_for_irp_s))

    def missing_inputs(self, t_s: float) -> list[str]:
        """Inputs a held lockstep state still waits for (none when waiting is off)."""
        own = self.settings.node
        missing = []
        if own.wait_for_predictions_s > 0.0 and not _as_new(self.predictions, t_s):
            missing.append("predictions")
        if own.wait_for_irp_s > 0.0 and self.hybrid:
            if not _as_new(self.irp_msg, t_s):
                missing.append("IRP")
            if own.use_strategy_speed and not _as_new(self.strategy, t_s):
                missing.append("strategy")
            if self.settings["schedule"].enabled and not _as_new(self.opponents, t_s):
                missing.append("opponents")
        return missing

    def plan_when_ready(self) -> None:
        pose = self.pending_pose
        if not self.lockstep or pose is None:
            return
        missing = self.missing_inputs(pose["t_s"])
        if missing:
            waited = time.monotonic() - self.held_since
            own = self.settings.node
            if waited < max(own.wait_for_predictions_s, own.wait_for_irp_s) - WAIT_SLACK_S:
                return
            self.get_logger().warn(f"planning without up-to-date {' and '.join(missing)} after {waited:.2f} s", throttle_duration_sec=THROTTLE_S)
        self.pending_pose = None
        self.wait_timer.cancel()
        self.plan_and_publish(pose)

    def on_timer(self) -> None:
        if self.pending_pose is not None:
            pose, self.pending_pose = self.pending_pose, None
            self.plan_and_publish(pose)

    # -- planning -------------------------------------------------------------------------------------
    def plan_and_publish(self, pose: dict) -> None:
        if not self.active:
            return  # inactive: inputs are kept, nothing is planned or published
        planner = self.current_planner()
        if planner is None:
            self.get_logger().warn("no track received yet: not planning", throttle_duration_sec=THROTTLE_S)
            return
        started = time.perf_counter()
        ref = planner.reference
        if pose["s_hint_m"] is None:
            pose = {**pose, "s_hint_m": self.last_s}
        try:
            # A source that knows the exact Frenet state (the simulator) sends it; otherwise project the pose.
            state = frenet_from_pose(pose, ref)
        except ValueError as err:
            age = None if self.last_good_state is None else pose["t_s"] - self.last_good_t_s
            if age is not None and age > LAST_GOOD_MAX_AGE_S:
                self.get_logger().error(
                    self.health.noted(f"invalid ego state ({err}); the last valid one is {age:.1f} s old, too old to brake from: not publishing"),
                    throttle_duration_sec=THROTTLE_S,
                )
                return
            self.get_logger().error(
                self.health.noted(f"invalid ego state ({err}): braking from the last valid one"), throttle_duration_sec=THROTTLE_S
            )
            self.publish_braking(self.last_good_state, pose["t_s"], started)
            return
        if is_off_track(ref, state, self.settings.node.offtrack_tolerance_m):
            self.get_logger().error(
                self.health.noted(f"ego off track at s = {state.s_m:.1f} m, d = {state.d_m:.2f} m: braking"), throttle_duration_sec=THROTTLE_S
            )
            self.publish_braking(state, pose["t_s"], started)
            return
        self.last_good_state, self.last_good_t_s, self.last_s = state, pose["t_s"], state.s_m
        self.note_unusual_motion(pose, state)
        w_strat, irp = self.current_irp(pose["t_s"])
        p_vel = self.current_p_vel(pose["t_s"])
        if w_strat > 0.0:
            w_strat, p_vel = self.scheduled(w_strat, p_vel, state, pose["t_s"])
        predictions = self.current_predictions(pose["t_s"])
        try:
            result = planner.plan(state, predictions, irp, p_vel, w_strat)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"planning failed ({err}): braking"))
            self.publish_braking(state, pose["t_s"], started)
            return
        if result.fallback:
            self.health.count("fallbacks")
            self.get_logger().warn("no feasible candidate: took the least-violating one", throttle_duration_sec=THROTTLE_S)
        if result.evasive:
            self.health.count("evasive")  # a count on /diagnostics, not a warning: the check did its job
        self.publish(result, pose["t_s"], started)

    def note_unusual_motion(self, pose: dict, state: FrenetState) -> None:
        """A negative speed is planned as 0 and a car moving against the race line from s_dot = 0 (the planner
        does not reverse): said once each, since they are deliberate, not errors."""
        if pose["v_mps"] < 0.0:
            self.get_logger().warn(f"ego speed {pose['v_mps']:.2f} m/s is negative: planning from 0 (said once)", once=True)
        elif pose["v_mps"] > 0.5 and state.s_dot_mps == 0.0:
            self.get_logger().warn("ego moves against the race line's direction: planning from s_dot = 0 (said once)", once=True)

    def current_irp(self, now_s: float):
        """(w_strat, IRP): the configured weight with a fresh IRP; 0 and None in baseline mode or without one."""
        if not self.hybrid:
            return 0.0, None
        if self.irp_msg is None:
            self.get_logger().warn("no IRP yet: planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
            return 0.0, None
        age = now_s - stamp_to_s(self.irp_msg.header.stamp)
        if age > self.settings.node.irp_timeout_s:
            self.get_logger().warn(f"IRP is {age:.2f} s old: planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
            return 0.0, None
        if self.irp is None:
            try:
                self.irp = path_to_irp(self.irp_msg, self.track_reference())
            except ValueError as err:
                self.get_logger().warn(f"unusable IRP ({err}): planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
                self.irp_msg = None
                return 0.0, None
        return self.settings["planner"].w_strat, self.irp

    def scheduled(self, w_strat: float, p_vel: float, state: FrenetState, now_s: float) -> tuple[float, float]:
        """w_strat times the schedule's factor of the opponents' gaps and p_vel under its no-brake-test rule
        (planning/schedule.py); with the schedule on and no fresh opponents, those of an empty track (w = 0)."""
        schedule = self.settings["schedule"]
        if not schedule.enabled:
            return w_strat, p_vel
        msg = self.opponents
        if msg is None or now_s - stamp_to_s(msg.header.stamp) > self.settings.node.irp_timeout_s:
            return 0.0, p_vel
        ref = self.track_reference()
        _, others, skipped = states_to_frenet(msg, ref)
        if skipped:
            self.get_logger().warn(f"ignoring opponents with invalid states: {', '.join(skipped)}", throttle_duration_sec=THROTTLE_S)
        situation = (state.s_m, state.s_dot_mps, [o.s_m for o in others], [o.s_dot_mps for o in others], ref.length_m)
        return schedule.weight(w_strat, *situation), schedule.speed_scale(p_vel, *situation)

    def current_p_vel(self, now_s: float) -> float:
        own = self.settings.node
        if own.mode != "hybrid" or not own.use_strategy_speed or self.strategy is None:
            return own.p_vel
        fresh = now_s - stamp_to_s(self.strategy.header.stamp) <= own.irp_timeout_s
        # A race-line-only IRP carries no speed strategy: keep this node's own p_vel.
        valid = math.isfinite(self.strategy.p_vel) and self.strategy.p_vel > 0.0 and not self.strategy.raceline_only
        return self.strategy.p_vel if fresh and valid else own.p_vel

    def current_predictions(self, now_s: float):
        msg = self.predictions
        if msg is None or now_s - stamp_to_s(msg.header.stamp) > self.settings.node.prediction_timeout_s:
            return None
        try:
            return predictions_from_msg(msg, now_s)
        except ValueError as err:
            self.get_logger().warn(f"ignoring invalid predictions: {err}", throttle_duration_sec=THROTTLE_S)
            return None

    def publish_braking(self, state: FrenetState | None, t_s: float, started: float) -> None:
        if state is None:
            self.get_logger().error(
                self.health.noted("no valid ego state seen yet: nothing to brake from, not publishing"), throttle_duration_sec=THROTTLE_S
            )
            return
        planner = self.current_planner()
        if planner is None:
            raise RuntimeError("sampling_planner: braking before the track arrived (there is no planner)")
        self.health.count("braking")
        self.publish(planner.braking_trajectory(state), t_s, started)

    def publish(self, result, t_s: float, started: float) -> None:
        stamp = s_to_stamp(t_s)
        elapsed_ms = (time.perf_counter() - started) * 1e3
        own = self.settings.node
        self.health.count("plans")
        self.health.latency(elapsed_ms)
        self.traj_pub.publish(plan_to_trajectory_bytes(result, own.agent_id, own.frame_id, stamp, elapsed_ms))
        if self.path_pub.get_subscription_count():  # for a viewer or a recorder: built only when one listens
            self.path_pub.publish(plan_to_path_bytes(result, own.frame_id, stamp))


def _as_new(msg, t_s: float) -> bool:
    """Whether a stamped message exists and is at least as new as ``t_s``."""
    return msg is not None and stamp_to_s(msg.header.stamp) >= t_s - 1e-9


def main(args: list[str] | None = None) -> int:
    return run_node("sampling_planner", SamplingPlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
