"""irp_inference: theta* by gradient ascent on the learned potential, and the IRP built from it, at 20 Hz.

Inputs: track (latched), ego/state (VehicleState), opponents (VehicleStateArray). Outputs on every tick of
a ``rate_hz`` timer on the node clock (sim time under use_sim_time): irp (nav_msgs/Path, frame map) and
strategy (StrategyParams: theta*, Phi, iterations, solve time). Both are stamped with the time of the ego
state they were computed from. No opponent within range (or fresh): the IRP is the race line. A missing or
broken model stops the node at start, unless ``raceline_only`` is set.
"""

from __future__ import annotations

import math
import sys
import time

from hybrid_planner_msgs.msg import StrategyParams, Track, VehicleState, VehicleStateArray
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Header

from hybrid_planner_ros.game.inference import AscentConfig, solve
from hybrid_planner_ros.game.irp import AgentState, IRPConfig, Theta, build_irp, wrap_gap
from hybrid_planner_ros.game.model import GameModel
from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS, NodeStartupError, declare, run_node
from hybrid_planner_ros.nodes.conversions import quaternion_to_yaw, stamp_to_s, track_msg_to_reference, xy_to_path
from hybrid_planner_ros.paths import default_model_path

THROTTLE_S = 2.0


class IRPInference(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("irp_inference", **kwargs)
        model_file = declare(self, "model_file", "", "trained game model (.pt); '' = models/game_model.pt of this package")
        self.raceline_only = declare(self, "raceline_only", False, "publish the race line as IRP (no model needed)")
        rate_hz = declare(self, "rate_hz", 20.0, "IRP rate on the node clock [Hz]")
        self.frame_id = declare(self, "frame_id", "map", "frame of the IRP poses")
        self.range_m = declare(self, "opponent_range_m", 100.0, "opponents farther than this along the track are ignored [m]")
        self.stale_s = declare(self, "stale_after_s", 0.5, "opponent and ego data older than this (node clock) are ignored [s]")
        self.sync_state = declare(self, "sync_state", False, "lockstep: compute a tick once the ego state of that tick has arrived")
        iterations = declare(self, "max_iterations", 20, "gradient-ascent iterations at most [-]")
        self.joint = declare(self, "joint_ascent", False, "ascend all agents' theta jointly and apply the ego's")
        if not rate_hz > 0:
            raise NodeStartupError(f"rate_hz must be > 0, got {rate_hz}")
        self.model = None
        if not self.raceline_only:
            path = model_file or str(default_model_path())
            try:
                self.model = GameModel.load(path)
            except (FileNotFoundError, ValueError) as err:
                raise NodeStartupError(f"{err} (set raceline_only:=true to run without a model)") from None
        self.ascent = AscentConfig(max_iterations=iterations, joint=self.joint)
        self.irp_config = IRPConfig()
        self.reference = None
        self.ego: VehicleState | None = None
        self.opponents: VehicleStateArray | None = None
        self.theta_prev = None
        self.pending_tick_s: float | None = None
        self.last_computed_stamp = None
        self.create_subscription(Track, "track", self.on_track, LATCHED_QOS)
        self.create_subscription(VehicleState, "ego/state", self.on_ego, LATEST_QOS)
        self.create_subscription(VehicleStateArray, "opponents", self.on_opponents, LATEST_QOS)
        self.irp_pub = self.create_publisher(Path, "irp", LATEST_QOS)
        self.strategy_pub = self.create_publisher(StrategyParams, "strategy", LATEST_QOS)
        self.create_timer(1.0 / rate_hz, self.on_tick)
        mode = "race line only" if self.raceline_only else f"model {model_file or default_model_path()}"
        self.get_logger().info(f"IRP at {rate_hz:g} Hz, {mode}")

    def on_track(self, msg: Track) -> None:
        try:
            self.reference = track_msg_to_reference(msg)
        except ValueError as err:
            self.get_logger().error(f"ignoring invalid Track message: {err}")

    def on_opponents(self, msg: VehicleStateArray) -> None:
        self.opponents = msg

    def on_ego(self, msg: VehicleState) -> None:
        self.ego = msg
        if self.pending_tick_s is not None and stamp_to_s(msg.header.stamp) >= self.pending_tick_s - 1e-9:
            self.pending_tick_s = None
            self.compute_and_publish()

    def on_tick(self) -> None:
        now_s = self.get_clock().now().nanoseconds * 1e-9
        if self.reference is None or self.ego is None:
            self.get_logger().warn("waiting for the track and the ego state", throttle_duration_sec=THROTTLE_S)
            return
        if self.sync_state and stamp_to_s(self.ego.header.stamp) < now_s - 1e-9:
            self.pending_tick_s = now_s  # computed as soon as the state of this tick arrives
            return
        if now_s - stamp_to_s(self.ego.header.stamp) > self.stale_s:
            self.get_logger().warn("ego state is stale: no IRP", throttle_duration_sec=THROTTLE_S)
            return
        self.compute_and_publish()

    def agent_state(self, msg: VehicleState) -> AgentState:
        ref = self.reference
        s = msg.s if msg.frenet_valid else float(ref.to_frenet(msg.pose.position.x, msg.pose.position.y)[0])
        d = msg.d if msg.frenet_valid else float(ref.to_frenet(msg.pose.position.x, msg.pose.position.y)[1])
        heading_err = quaternion_to_yaw(msg.pose.orientation) - float(ref.heading(s))
        return AgentState(s_m=s, d_m=d, v_mps=max(msg.v, 0.0), heading_err_rad=math.atan2(math.sin(heading_err), math.cos(heading_err)))

    def relevant_opponents(self, ego: AgentState, stamp_s: float) -> list[AgentState]:
        msg = self.opponents
        if msg is None or stamp_s - stamp_to_s(msg.header.stamp) > self.stale_s:
            return []
        out = []
        for state in msg.states:
            try:
                agent = self.agent_state(state)
            except ValueError:
                continue
            if abs(float(wrap_gap(agent.s_m - ego.s_m, self.reference.length_m))) <= self.range_m:
                out.append(agent)
        return out

    def compute_and_publish(self) -> None:
        ego_msg = self.ego
        stamp = ego_msg.header.stamp
        if self.last_computed_stamp == (stamp.sec, stamp.nanosec):
            return  # one IRP per ego state
        started = time.perf_counter()
        try:
            ego = self.agent_state(ego_msg)
        except ValueError as err:
            self.get_logger().error(f"invalid ego state ({err}): no IRP", throttle_duration_sec=THROTTLE_S)
            return
        opponents = self.relevant_opponents(ego, stamp_to_s(stamp))
        params = StrategyParams(header=Header(frame_id=self.frame_id, stamp=stamp))
        if self.model is None or not opponents:
            path = build_irp(self.reference, ego, [], Theta.middle(), self.irp_config)
            params.p_vel, params.raceline_only = 1.0, True
            theta = None
        else:
            result = solve(self.model, self.reference, ego, opponents, self.theta_prev, self.ascent)
            self.theta_prev = result.thetas if self.joint else result.theta
            path, theta = result.irp, result.theta
            params.p_vel, params.p_amp, params.p_decay, params.p_block = theta.p_vel, theta.p_amp, theta.p_decay, theta.p_block
            params.potential, params.iterations = float(result.phi), int(result.iterations)
        params.solve_time_ms = (time.perf_counter() - started) * 1e3
        self.last_computed_stamp = (stamp.sec, stamp.nanosec)
        self.irp_pub.publish(xy_to_path(path.x_m, path.y_m, path.yaw_rad, self.frame_id, stamp))
        self.strategy_pub.publish(params)


def main(args: list[str] | None = None) -> int:
    return run_node("irp_inference", IRPInference, args)


if __name__ == "__main__":
    sys.exit(main())
