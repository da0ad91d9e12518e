"""irp_inference: the guidance engine (theta*, the IRP and p_vel) on every tick of a 20 Hz timer.

Inputs: track (latched), the ego state from one source (``ego_input``: ego/state as VehicleState or
ego/odom as Odometry), opponents (VehicleStateArray). Outputs on every tick of a ``rate_hz`` timer on the
node clock (sim time under use_sim_time): irp (nav_msgs/Path, frame map) and strategy (StrategyParams:
theta*, Phi, iterations, solve time), both stamped with the time of the ego state they were computed from.
What the guidance is, opponent selection, staleness, warm start and the race-line fallback included, is
``game.guidance.GuidanceEngine``, the code the simulator's GameIRP runs; this node only converts messages.
Every setting is a parameter from config/irp_inference.yaml (``guidance.*``, ``ascent.*``, ``irp.*``);
``ros2 param set`` takes effect from the next tick or is refused with the reason. A missing or broken
model stops the node at start, unless ``raceline_only`` is set. The node reads the model's potential as
numpy arrays (``game.potential.load_potential``: a cached snapshot keyed by the file's SHA-256), so that it
imports torch only the first time it meets a model file.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace

from hybrid_planner_msgs.msg import StrategyParams, Track, VehicleState, VehicleStateArray
from nav_msgs.msg import Path
from std_msgs.msg import Header

from hybrid_planner_ros.game.guidance import GuidanceConfig, GuidanceEngine
from hybrid_planner_ros.game.inference import AscentConfig
from hybrid_planner_ros.game.irp import AgentState, IRPConfig
from hybrid_planner_ros.game.potential import PotentialWeights, load_potential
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
    agent_state_from_pose,
    agent_states_from_msg,
    pose_from_vehicle_state,
    s_to_stamp,
    stamp_to_s,
    track_msg_to_reference,
)
from hybrid_planner_ros.nodes.cdr import path_cdr
from hybrid_planner_ros.paths import default_model_path
from hybrid_planner_ros.settings import setting
from hybrid_planner_ros.track import Reference

THROTTLE_S = 2.0


@dataclass(frozen=True)
class IRPNodeSettings:
    """The node's own parameters (the game step's are GuidanceConfig, AscentConfig and IRPConfig)."""

    model_file: str = setting("trained game model (.pt); '' = models/game_model.pt of this package", read_only=True)
    raceline_only: bool = setting("publish the race line as IRP (no model needed)", read_only=True)
    rate_hz: float = setting("IRP rate on the node clock", "Hz", 0.1, 1000.0, read_only=True)
    frame_id: str = setting("frame of the IRP poses")
    ego_input: str = setting(
        "ego state source: 'state' (VehicleState on ego/state) or 'odom' (Odometry on ego/odom)", choices=("state", "odom"), read_only=True
    )
    stale_after_s: float = setting("an ego state older than this (node clock) gives no IRP", "s", 0.0, 60.0)
    sync_state: bool = setting(
        "lockstep (sim time): compute on every ego state stamped on the tick grid k / rate_hz, instead of on a timer", read_only=True
    )
    solve_period_s: float = setting(
        "theta* is solved on the ticks at multiples of this period; the ticks between rebuild the IRP "
        "from the newest states with the last theta*; 0 = solve on every tick",
        "s",
        0.0,
        10.0,
    )
    wait_for_opponents_s: float = setting(
        "lockstep: hold a tick until opponents as new as the ego state arrive, at most this long (wall); 0 = never wait", "s", 0.0, 60.0
    )
    autostart: bool = setting("configure and activate at start (false: wait for the lifecycle transitions)", read_only=True)


class IRPInference(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("irp_inference", **kwargs)
        self.settings = NodeSettings(self, "irp_inference", IRPNodeSettings, {"guidance": GuidanceConfig, "ascent": AscentConfig, "irp": IRPConfig})
        self.model: PotentialWeights | None = None
        self.health = Health(self, inputs=("ego", "opponents"))
        self.health.fact("model", "not loaded (unconfigured)")
        self.start(self.settings.node.autostart)

    def reset_state(self) -> None:
        self.engine: GuidanceEngine | None = None
        self.engine_version = -1
        self.reference: Reference | None = None
        self.ego: dict | None = None
        self.opponents: VehicleStateArray | None = None
        self.last_computed_t_s: float | None = None
        self.last_solve_t_s: float | None = None
        self.pending: dict | None = None  # lockstep: the ego state of a tick that waits for its opponents
        self.pending_since = 0.0

    def configure(self) -> None:
        own = self.settings.node
        self.model = None
        if not own.raceline_only:
            path = own.model_file or str(default_model_path())
            try:
                self.model = load_potential(path)
            except (FileNotFoundError, ValueError) as err:
                raise NodeStartupError(f"{err} (set raceline_only:=true to run without a model)") from None
        self.health.fact("model", "none (raceline_only)" if self.model is None else (own.model_file or str(default_model_path())))
        self.create_subscription(Track, "track", self.on_track, LATCHED_QOS)
        if own.ego_input == "odom":
            subscribe_odometry(self, "ego/odom", own.frame_id, self.on_ego, self.health.noted)
        else:
            self.create_subscription(VehicleState, "ego/state", lambda m: self.on_ego(pose_from_vehicle_state(m)), LATEST_QOS)
        self.create_subscription(VehicleStateArray, "opponents", self.on_opponents, LATEST_QOS)
        self.irp_pub = self.create_lifecycle_publisher(Path, "irp", LATEST_QOS)
        self.strategy_pub = self.create_lifecycle_publisher(StrategyParams, "strategy", LATEST_QOS)
        if not own.sync_state:
            self.create_timer(1.0 / own.rate_hz, self.on_tick)
        else:
            # Event-driven (the ego and opponents callbacks try); this timer only ends a wait that ran out. It
            # runs only while a tick is pending, on the wall clock: the sim clock stands still meanwhile.
            self.wait_timer = wait_timer(self, self.compute_when_ready)
        mode = "race line only" if own.raceline_only else f"model {own.model_file or default_model_path()}"
        self.get_logger().info(f"IRP at {own.rate_hz:g} Hz, {mode}")

    def current_engine(self) -> GuidanceEngine:
        """The engine for the track and the current game settings (settings swapped in after a change,
        keeping the warm start)."""
        if self.engine is None:
            if self.reference is None:
                raise RuntimeError("irp_inference: the guidance engine was asked for before the track arrived")
            self.engine = GuidanceEngine(self.model, self.reference, self._ascent(), self.settings["guidance"])
        elif self.engine_version != self.settings.version:
            self.engine.ascent, self.engine.config = self._ascent(), self.settings["guidance"]
        self.engine_version = self.settings.version
        return self.engine

    def _ascent(self) -> AscentConfig:
        return replace(self.settings["ascent"], irp=self.settings["irp"])

    def on_track(self, msg: Track) -> None:
        try:
            ref = self.reference = track_msg_to_reference(msg)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"ignoring invalid Track message: {err}"))
            return
        # The engine now, not at the first solve: it compiles (or loads) the ascent's and the IRP's kernels, seconds
        # on a cold numba cache, which cost a race its first states' guidance when it came after the start. The
        # graph starts once the track is reported built.
        self.engine = None
        self.current_engine()
        self.health.track_built(ref.name, ref.length_m)

    def on_opponents(self, msg: VehicleStateArray) -> None:
        self.health.received("opponents")
        self.opponents = msg
        self.compute_when_ready()

    def on_ego(self, pose: dict) -> None:
        self.health.received("ego")
        self.ego = pose
        if self.settings.node.sync_state and on_grid(pose["t_s"], self.settings.node.rate_hz):
            self.pending, self.pending_since = pose, time.monotonic()
            self.compute_when_ready()
            if self.pending is not None:
                restart_wait(self.wait_timer, self.settings.node.wait_for_opponents_s)

    def compute_when_ready(self) -> None:
        """Lockstep: compute the pending tick once the opponents of its instant are in (or the wait ran out),
        whichever topic's message the executor hands over first."""
        pose = self.pending
        if pose is None or self.reference is None:
            return
        fresh = self.opponents is not None and stamp_to_s(self.opponents.header.stamp) >= pose["t_s"] - 1e-9
        waited = time.monotonic() - self.pending_since
        if not fresh and waited < self.settings.node.wait_for_opponents_s - WAIT_SLACK_S:
            return
        if not fresh and self.settings.node.wait_for_opponents_s > 0.0:
            self.get_logger().warn(
                f"no opponents for t = {pose['t_s']:.2f} s after {waited:.2f} s: using the last ones", throttle_duration_sec=THROTTLE_S
            )
        self.pending = None
        self.wait_timer.cancel()
        self.ego = pose
        self.compute_and_publish()

    def on_tick(self) -> None:
        now_s = self.get_clock().now().nanoseconds * 1e-9
        if self.reference is None or self.ego is None:
            self.get_logger().warn("waiting for the track and the ego state", throttle_duration_sec=THROTTLE_S)
            return
        own = self.settings.node
        if now_s - self.ego["t_s"] > own.stale_after_s:
            self.get_logger().warn("ego state is stale: no IRP", throttle_duration_sec=THROTTLE_S)
            return
        self.compute_and_publish()

    def compute_and_publish(self) -> None:
        if not self.active:
            return  # inactive: inputs are kept, no IRP is computed or published
        pose, ref = self.ego, self.reference
        if pose is None or ref is None:  # the callers wait for both
            raise RuntimeError("irp_inference: an IRP was asked for before the track and an ego state arrived")
        t_s = pose["t_s"]
        if self.last_computed_t_s == t_s:
            return  # one IRP per ego state
        try:
            ego = agent_state_from_pose(pose, ref)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"invalid ego state ({err}): no IRP"), throttle_duration_sec=THROTTLE_S)
            return
        opponents: list[AgentState] = []
        opponents_t_s: float | None = None
        if self.opponents is not None:
            opponents, skipped = agent_states_from_msg(self.opponents, ref)
            opponents_t_s = stamp_to_s(self.opponents.header.stamp)
            if skipped:
                self.get_logger().warn(f"ignoring opponents with invalid states: {', '.join(skipped)}", throttle_duration_sec=THROTTLE_S)
        started = time.perf_counter()
        engine = self.current_engine()
        period = self.settings.node.solve_period_s
        due = (
            period <= 0.0
            or self.last_solve_t_s is None
            or t_s < self.last_solve_t_s
            or (on_grid(t_s, 1.0 / period) if self.settings.node.sync_state else t_s - self.last_solve_t_s >= period - 1e-6)
        )
        try:
            if due:
                guidance = engine.step(t_s, ego, opponents, opponents_t_s)
                self.last_solve_t_s = t_s
            else:
                guidance = engine.refresh(t_s, ego, opponents, opponents_t_s)
        except ValueError as err:  # a state the checks passed but the game step cannot use: no IRP, never a crash
            self.get_logger().error(self.health.noted(f"no IRP for the state at t = {t_s:.3f} s: {err}"), throttle_duration_sec=THROTTLE_S)
            self.last_computed_t_s = t_s
            return
        stamp = s_to_stamp(t_s)
        params = StrategyParams(header=Header(frame_id=self.settings.node.frame_id, stamp=stamp))
        theta = guidance.theta
        if theta is None:  # guidance.raceline_only
            params.p_vel, params.raceline_only = 1.0, True
        else:
            params.p_vel, params.p_amp, params.p_decay, params.p_block = theta.p_vel, theta.p_amp, theta.p_decay, theta.p_block
            params.potential, params.iterations = guidance.phi, guidance.iterations
        params.solve_time_ms = (time.perf_counter() - started) * 1e3
        self.health.latency(params.solve_time_ms)
        self.health.count("raceline-only IRPs" if guidance.raceline_only else "game IRPs")
        self.last_computed_t_s = t_s
        path = guidance.irp
        # As CDR bytes (nodes/cdr.py): a Path of Python objects per pose took milliseconds per IRP.
        self.irp_pub.publish(path_cdr(path.x_m, path.y_m, path.yaw_rad, self.settings.node.frame_id, stamp.sec, stamp.nanosec))
        self.strategy_pub.publish(params)


def main(args: list[str] | None = None) -> int:
    return run_node("irp_inference", IRPInference, args)


if __name__ == "__main__":
    sys.exit(main())
