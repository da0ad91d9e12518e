"""sampling_planner: plans a trajectory for one car on each new ego state (or at a fixed rate).

Inputs (relative names): track (latched Track), ego/odom (Odometry) or ego/state (VehicleState),
irp (Path), strategy (StrategyParams), predictions (PredictionArray). Outputs: trajectory (Trajectory) and
trajectory_path (Path for RViz). Bad inputs never raise out of a callback: no track -> no plan and a
warning; stale or missing IRP -> w_strat = 0 with a throttled warning; NaN or off-track state -> a logged
error and a braking trajectory.
"""

from __future__ import annotations

import math
import sys
import time

from hybrid_planner_msgs.msg import PredictionArray, StrategyParams, Track, Trajectory, VehicleState
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS, NodeStartupError, declare, run_node
from hybrid_planner_ros.nodes.conversions import (
    path_to_irp,
    plan_to_path,
    plan_to_trajectory_msg,
    pose_from_odometry,
    pose_from_vehicle_state,
    predictions_from_msg,
    s_to_stamp,
    stamp_to_s,
    track_msg_to_reference,
)
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.planning.ego_state import frenet_state_from_pose, is_off_track
from hybrid_planner_ros.planning.planner import SamplingPlanner
from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle

THROTTLE_S = 2.0


class SamplingPlannerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("sampling_planner", **kwargs)
        self.agent_id = declare(self, "agent_id", "ego", "id written into each Trajectory")
        self.frame_id = declare(self, "frame_id", "map", "frame of the published poses")
        config_file = declare(self, "planner_config", "", "planner YAML; '' = config/planner.yaml")
        vehicle_file = declare(self, "vehicle_file", "", "vehicle YAML; '' = config/vehicle_eav24.yaml")
        try:
            self.config = load_planner_config(config_file or None)
            self.vehicle = load_vehicle(vehicle_file or None)
        except (ConfigError, ValueError) as err:
            raise NodeStartupError(str(err)) from None
        self.w_strat = declare(self, "w_strat", float(self.config.w_strat), "weight of J_strat = int |d - d_IRP| ds; 0 = baseline planner [1/m^2]")
        if not (math.isfinite(self.w_strat) and self.w_strat >= 0):
            raise NodeStartupError(f"w_strat must be a finite number >= 0, got {self.w_strat}")
        self.use_strategy_speed = declare(self, "use_strategy_speed", True, "scale the target speed by p_vel from StrategyParams")
        self.p_vel = declare(self, "p_vel", 1.0, "target speed scale when no fresh StrategyParams is there [-]")
        if not (math.isfinite(self.p_vel) and self.p_vel > 0):
            raise NodeStartupError(f"p_vel must be a finite number > 0, got {self.p_vel}")
        self.irp_timeout_s = declare(self, "irp_timeout_s", 0.5, "IRP and strategy older than this (vs the ego state) are stale [s]")
        self.prediction_timeout_s = declare(self, "prediction_timeout_s", 0.5, "predictions older than this are ignored [s]")
        self.offtrack_tolerance_m = declare(self, "offtrack_tolerance_m", 1.0, "car centre this far beyond an edge counts as off track [m]")
        rate_hz = declare(self, "plan_rate_hz", 0.0, "0 = plan on each new ego state (lockstep); > 0 = plan at this rate on the newest state [Hz]")
        self.wait_for_predictions_s = declare(self, "wait_for_predictions_s", 0.0,
                                              "lockstep: hold a state until predictions as new as it arrive, at most this long (wall time); 0 = never wait [s]")
        self.wait_for_irp_s = declare(self, "wait_for_irp_s", 0.0,
                                      "lockstep, w_strat > 0: hold a state until an IRP as new as it arrives, at most this long (wall time); 0 = never wait [s]")

        self.planner: SamplingPlanner | None = None
        self.irp_msg: Path | None = None
        self.irp = None
        self.strategy: StrategyParams | None = None
        self.predictions: PredictionArray | None = None
        self.pending_pose: dict | None = None
        self.last_good_state: FrenetState | None = None
        self.last_s: float | None = None

        self.create_subscription(Track, "track", self.on_track, LATCHED_QOS)
        self.create_subscription(Odometry, "ego/odom", lambda m: self.on_pose(pose_from_odometry(m)), LATEST_QOS)
        self.create_subscription(VehicleState, "ego/state", lambda m: self.on_pose(pose_from_vehicle_state(m)), LATEST_QOS)
        self.create_subscription(Path, "irp", self.on_irp, LATEST_QOS)
        self.create_subscription(StrategyParams, "strategy", self.on_strategy, LATEST_QOS)
        self.create_subscription(PredictionArray, "predictions", self.on_predictions, LATEST_QOS)
        self.traj_pub = self.create_publisher(Trajectory, "trajectory", LATEST_QOS)
        self.path_pub = self.create_publisher(Path, "trajectory_path", LATEST_QOS)
        self.lockstep = rate_hz <= 0.0
        self.held_since = 0.0
        if not self.lockstep:
            self.create_timer(1.0 / rate_hz, self.on_timer)
        elif self.wait_for_predictions_s > 0.0 or self.wait_for_irp_s > 0.0:
            # Wall clock: with use_sim_time the sim clock stands still while the simulator waits for us.
            self.create_timer(0.005, self.plan_when_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- inputs ---------------------------------------------------------------------------------------
    def on_track(self, msg: Track) -> None:
        try:
            ref = track_msg_to_reference(msg)
        except ValueError as err:
            self.get_logger().error(f"ignoring invalid Track message: {err}")
            return
        self.planner = SamplingPlanner.create(ref, self.vehicle, self.config)
        self.irp = None
        self.get_logger().info(f"planning on track '{ref.name}' ({ref.length_m:.1f} m), w_strat = {self.w_strat:g}")

    def on_irp(self, msg: Path) -> None:
        self.irp_msg, self.irp = msg, None  # converted lazily, once per message, when a plan needs it
        self.plan_when_ready()

    def on_strategy(self, msg: StrategyParams) -> None:
        self.strategy = msg

    def on_predictions(self, msg: PredictionArray) -> None:
        self.predictions = msg
        self.plan_when_ready()

    def on_pose(self, pose: dict) -> None:
        self.pending_pose = pose
        self.held_since = time.monotonic()
        if self.lockstep:
            self.plan_when_ready()

    def missing_inputs(self, t_s: float) -> list[str]:
        """Inputs a held lockstep state still waits for (none when waiting is off)."""
        missing = []
        if self.wait_for_predictions_s > 0.0 and (self.predictions is None or stamp_to_s(self.predictions.header.stamp) < t_s - 1e-9):
            missing.append("predictions")
        if self.wait_for_irp_s > 0.0 and self.w_strat > 0.0 and (self.irp_msg is None or stamp_to_s(self.irp_msg.header.stamp) < t_s - 1e-9):
            missing.append("IRP")
        return missing

    def plan_when_ready(self) -> None:
        pose = self.pending_pose
        if not self.lockstep or pose is None:
            return
        missing = self.missing_inputs(pose["t_s"])
        if missing:
            waited = time.monotonic() - self.held_since
            if waited < max(self.wait_for_predictions_s, self.wait_for_irp_s):
                return
            self.get_logger().warn(f"planning without up-to-date {' and '.join(missing)} after {waited:.2f} s", throttle_duration_sec=THROTTLE_S)
        self.pending_pose = None
        self.plan_and_publish(pose)

    def on_timer(self) -> None:
        if self.pending_pose is not None:
            pose, self.pending_pose = self.pending_pose, None
            self.plan_and_publish(pose)

    # -- planning -------------------------------------------------------------------------------------
    def plan_and_publish(self, pose: dict) -> None:
        if self.planner is None:
            self.get_logger().warn("no track received yet: not planning", throttle_duration_sec=THROTTLE_S)
            return
        started = time.perf_counter()
        ref = self.planner.reference
        hint = pose["s_hint_m"] if pose["s_hint_m"] is not None else self.last_s
        try:
            # A source that knows the exact Frenet state (the simulator) sends it; otherwise project the pose.
            state = pose["frenet"] or frenet_state_from_pose(ref, pose["x_m"], pose["y_m"], pose["yaw_rad"], pose["v_mps"], pose["a_mps2"], hint)
        except ValueError as err:
            self.get_logger().error(f"invalid ego state ({err}): braking")
            self.publish_braking(self.last_good_state, pose["t_s"], started)
            return
        if is_off_track(ref, state, self.offtrack_tolerance_m):
            self.get_logger().error(f"ego off track at s = {state.s_m:.1f} m, d = {state.d_m:.2f} m: braking", throttle_duration_sec=THROTTLE_S)
            self.publish_braking(state, pose["t_s"], started)
            return
        self.last_good_state, self.last_s = state, state.s_m
        w_strat, irp = self.current_irp(pose["t_s"])
        p_vel = self.current_p_vel(pose["t_s"])
        predictions = self.current_predictions(pose["t_s"])
        try:
            result = self.planner.plan(state, predictions, irp, p_vel, w_strat)
        except ValueError as err:
            self.get_logger().error(f"planning failed ({err}): braking")
            self.publish_braking(state, pose["t_s"], started)
            return
        if result.fallback:
            self.get_logger().warn("no feasible candidate: took the least-violating one", throttle_duration_sec=THROTTLE_S)
        self.publish(result, pose["t_s"], started)

    def current_irp(self, now_s: float):
        if self.w_strat == 0.0:
            return 0.0, None
        if self.irp_msg is None:
            self.get_logger().warn("no IRP yet: planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
            return 0.0, None
        age = now_s - stamp_to_s(self.irp_msg.header.stamp)
        if age > self.irp_timeout_s:
            self.get_logger().warn(f"IRP is {age:.2f} s old: planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
            return 0.0, None
        if self.irp is None:
            try:
                self.irp = path_to_irp(self.irp_msg, self.planner.reference)
            except ValueError as err:
                self.get_logger().warn(f"unusable IRP ({err}): planning with w_strat = 0", throttle_duration_sec=THROTTLE_S)
                self.irp_msg = None
                return 0.0, None
        return self.w_strat, self.irp

    def current_p_vel(self, now_s: float) -> float:
        if not self.use_strategy_speed or self.strategy is None:
            return self.p_vel
        fresh = now_s - stamp_to_s(self.strategy.header.stamp) <= self.irp_timeout_s
        # A race-line-only IRP carries no speed strategy: keep this node's own p_vel.
        valid = math.isfinite(self.strategy.p_vel) and self.strategy.p_vel > 0.0 and not self.strategy.raceline_only
        return self.strategy.p_vel if fresh and valid else self.p_vel

    def current_predictions(self, now_s: float):
        msg = self.predictions
        if msg is None or now_s - stamp_to_s(msg.header.stamp) > self.prediction_timeout_s:
            return None
        try:
            return predictions_from_msg(msg, now_s)
        except ValueError as err:
            self.get_logger().warn(f"ignoring invalid predictions: {err}", throttle_duration_sec=THROTTLE_S)
            return None

    def publish_braking(self, state: FrenetState | None, t_s: float, started: float) -> None:
        if state is None:
            self.get_logger().error("no valid ego state seen yet: nothing to brake from, not publishing")
            return
        self.publish(self.planner.braking_trajectory(state), t_s, started)

    def publish(self, result, t_s: float, started: float) -> None:
        stamp = s_to_stamp(t_s)
        elapsed_ms = (time.perf_counter() - started) * 1e3
        self.traj_pub.publish(plan_to_trajectory_msg(result, self.agent_id, self.frame_id, stamp, elapsed_ms))
        self.path_pub.publish(plan_to_path(result, self.frame_id, stamp))


def main(args: list[str] | None = None) -> int:
    return run_node("sampling_planner", SamplingPlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
