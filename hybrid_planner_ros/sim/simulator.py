"""The N-agent simulator: fixed-step integration, periodic replanning, collisions, off-track handling.

One step of dt (``Simulator.step``), for all agents at once:
1. every replan_steps steps (or right after a state was changed by a penalty in IDEAL mode) each due agent's
   policy gets the Observation (Frenet and map states, every car's prediction) and returns a trajectory;
2. motion: KINEMATIC: pure pursuit + speed control -> kinematic single-track model;
   IDEAL: the car is placed on its trajectory at (time since the plan + dt);
3. Frenet (s, d) of the new poses; a car whose centre is beyond an edge is put back on the edge (heading
   turned parallel to the race line if it pointed outwards) and its speed scaled by offtrack_speed_factor;
   each entry into that state is an off-track event;
4. collisions: separating-axis overlap c of every pair of 5.2 x 1.9 m rectangles; a new contact is an event.
   DATA_GENERATION: per step of contact the rear car's speed *= exp(-rear_penalty c), the front car's
   *= exp(-front_penalty c) (front/rear by the wrapped s difference); EVALUATION: nothing changes;
5. progress += wrapped ds; the ego's smallest centre distance and clearance to any car are kept.
Every new ego contact of step 4 is also kept as a ``ContactEvent`` (sim/contacts.py: both cars' Frenet
states, gap, closing speeds, overlap, lateral moves over the last 0.5 s); recording it changes nothing.
No clock is read; the episode is a pure function of the scenario, policies, config and seed.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.planning.types import PlanResult
from hybrid_planner_ros.prediction import predict_opponents
from hybrid_planner_ros.prediction import warm_up as warm_up_prediction
from hybrid_planner_ros.sim.contacts import CONTACT_LOOKBACK_S, ContactEvent
from hybrid_planner_ros.sim.config import CollisionMode, SimConfig, StartAcceleration, TrackingMode
from hybrid_planner_ros.sim import kernels
from hybrid_planner_ros.sim.controller import tracking_commands
from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.sim.dynamics import AgentStates, BicycleParams, slip_angle, step_bicycle
from hybrid_planner_ros.sim.geometry import pair_indices, rectangle_clearance, screened_overlap
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.sim.metrics import EpisodeMetrics, ranks
from hybrid_planner_ros.sim.policies import Observation, Policy
from hybrid_planner_ros.sim.scenarios import Scenario
from hybrid_planner_ros.sim.trajectory import Trajectory, TrajectoryBatch
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]


def frenet_derivatives(ref: Reference, s_m: FloatArray, d_m: FloatArray, course_rad: FloatArray, v_mps: FloatArray, a_mps2: FloatArray) -> FloatArray:
    """(s_dot, s_ddot, d_dot, d_ddot) (4, n) of cars at Frenet (s, d) moving along ``course_rad`` (the direction
    of the centre's velocity, yaw + slip angle) with speed v and tangential acceleration a.

    With dpsi = course - psi_ref(s): s_dot = v cos(dpsi) / (1 - kappa d), d_dot = v sin(dpsi),
    s_ddot = a cos(dpsi) / (1 - kappa d), d_ddot = a sin(dpsi) (curvature-rate terms neglected);
    1 - kappa d is floored at 0.1 and s_dot at 0.
    """
    dpsi = wrap_angle(course_rad - ref.heading(s_m))
    scale = np.maximum(1.0 - ref.interp(ref.kappa_1pm, s_m) * d_m, 0.1)
    c, s = np.cos(dpsi), np.sin(dpsi)
    return np.stack([np.maximum(v_mps * c / scale, 0.0), a_mps2 * c / scale, v_mps * s, a_mps2 * s])


def initial_agent_states(ref: Reference, scenario: Scenario, wheelbase_m: float) -> AgentStates:
    """Map states from the scenario's Frenet states: yaw = psi_ref + atan2(d_dot, s_dot (1 - kappa d)),
    v = |(s_dot (1 - kappa d), d_dot)|, a = s_ddot, steering atan(L kappa_ref) (already in the bend)."""
    s = np.array([st.s_m for st in scenario.initial_states])
    d = np.array([st.d_m for st in scenario.initial_states])
    s_dot = np.array([st.s_dot_mps for st in scenario.initial_states])
    d_dot = np.array([st.d_dot_mps for st in scenario.initial_states])
    kappa = ref.interp(ref.kappa_1pm, s)
    along = s_dot * (1.0 - kappa * d)
    x, y = ref.to_cartesian(s, d)
    return AgentStates(
        x_m=x,
        y_m=y,
        yaw_rad=wrap_angle(ref.heading(s) + np.arctan2(d_dot, along)),
        v_mps=np.hypot(along, d_dot),
        a_mps2=np.array([st.s_ddot_mps2 for st in scenario.initial_states]),
        steer_rad=np.arctan(wheelbase_m * kappa),
    )


@dataclass(frozen=True)
class EpisodeLog:
    """States over the episode: t (n_steps + 1,) [s]; the rest (n_steps + 1, n_agents)."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    v_mps: FloatArray
    s_m: FloatArray
    d_m: FloatArray
    progress_m: FloatArray


@dataclass(frozen=True)
class EpisodeResult:
    """One episode: the scenario's name, the seed it ran with, its metrics, (with record_log) its log, and
    every new ego contact in time order (one per event of metrics.ego_collision_events)."""

    scenario_name: str
    seed: int
    metrics: EpisodeMetrics
    log: EpisodeLog | None = None
    contacts: tuple[ContactEvent, ...] = ()


class Simulator:
    """Mutable state of one running episode; build, then ``run()`` (or ``step()`` repeatedly)."""

    def __init__(
        self, ref: Reference, vehicle: VehicleParams, scenario: Scenario, policies: Sequence[Policy], config: SimConfig | None = None, seed: int = 0
    ) -> None:
        self.config = config if config is not None else SimConfig()
        n = scenario.n_agents
        if len(policies) != n:
            raise ValueError(f"need one policy per agent: {n} agents, {len(policies)} policies")
        if not self.config.ego_index < n:
            raise ValueError(f"ego_index {self.config.ego_index} out of range for {n} agents")
        if not all(callable(p) for p in policies):
            raise ValueError("every policy must be callable (agent_index, observation) -> trajectory")
        self.ref, self.vehicle, self.scenario, self.policies = ref, vehicle, scenario, list(policies)
        self.params = BicycleParams.from_vehicle(vehicle, self.config.rear_axle_to_centre_m)
        if self.config.tracking is TrackingMode.KINEMATIC:
            kernels.warm_up()  # compile or load the step's kernels now, not in the first step
        warm_up_prediction()
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        for index, policy in enumerate(self.policies):
            reset = getattr(policy, "reset", None)
            if callable(reset):
                reset(index, self.rng)
        self.step_count = 0
        self.time_s = 0.0
        self.states = initial_agent_states(ref, scenario, vehicle.wheelbase_m)
        self.s_m = np.array([st.s_m for st in scenario.initial_states])
        self.d_m = np.array([st.d_m for st in scenario.initial_states])
        self._plan_frenet = np.array(
            [
                [st.s_dot_mps for st in scenario.initial_states],
                [st.s_ddot_mps2 for st in scenario.initial_states],
                [st.d_dot_mps for st in scenario.initial_states],
                [st.d_ddot_mps2 for st in scenario.initial_states],
            ]
        )
        self._frenet_from_plan = np.ones(n, dtype=bool)  # derivatives above valid (scenario or IDEAL plan)
        self.progress_m = np.zeros(n)
        self._start_offset_m = wrap_gap(self.s_m - self.s_m[self.config.ego_index], ref.length_m)
        self._trajectories: list[Trajectory | None] = [None] * n
        self._batch: TrajectoryBatch | None = None
        self._plan_time_s = np.zeros(n)
        self._force_replan = np.zeros(n, dtype=bool)
        self._ahead: tuple[int, Observation, dict[int, PlanResult | Trajectory]] | None = None  # plan_ahead's (step, observation, results)
        self._pairs = pair_indices(n)
        self._contact = np.zeros(self._pairs[0].size, dtype=bool)
        self._offtrack = np.zeros(n, dtype=bool)
        self.collision_events = np.zeros(n, dtype=np.int64)
        self.ego_collision_events = 0
        self.offtrack_events = np.zeros(n, dtype=np.int64)
        self.fallbacks = np.zeros(n, dtype=np.int64)
        self.min_centre_distance_m = np.inf
        self.min_clearance_m = np.inf
        self.max_penetration_m = 0.0
        self.contacts: list[ContactEvent] = []
        # (s, d) of the last states, newest last: the previous step's and the lookback's for ContactEvent
        self._frenet_history: deque[tuple[FloatArray, FloatArray]] = deque(maxlen=max(int(round(CONTACT_LOOKBACK_S / self.config.dt_s)), 1))
        self._frenet_history.append((self.s_m.copy(), self.d_m.copy()))
        self._log: list[tuple] = []
        self._update_gaps(screened_overlap(*self._pair_poses(), vehicle.length_m, vehicle.width_m))
        if self.config.record_log:
            self._record()

    # -- observation and planning ---------------------------------------------------------------------
    def _frenet_now(self) -> FloatArray:
        """(s_dot, s_ddot, d_dot, d_ddot) (4, n) for the planner.

        IDEAL: the plan's values where valid (no penalty since), else from the pose. KINEMATIC: from the
        measured pose, speed and course; with StartAcceleration.PLANNED s_ddot and d_ddot from the current plan.
        """
        st = self.states
        course = st.yaw_rad + slip_angle(st.steer_rad, self.params) if self.config.tracking is TrackingMode.KINEMATIC else st.yaw_rad
        derived = frenet_derivatives(self.ref, self.s_m, self.d_m, course, st.v_mps, st.a_mps2)
        if self.config.tracking is TrackingMode.KINEMATIC and self.config.start_acceleration is StartAcceleration.PLANNED and self._batch is not None:
            planned = self._batch.sample_frenet(self.time_s - self._plan_time_s)
            has = self._batch.has_frenet
            derived[1] = np.where(has, np.nan_to_num(planned[2]), derived[1])
            derived[3] = np.where(has, np.nan_to_num(planned[5]), derived[3])
        return np.where(self._frenet_from_plan[None, :], self._plan_frenet, derived)

    def observation(self, predict: bool = True) -> Observation:
        """All agents' states now, with every car's prediction (config.prediction, and config.opponents_prediction
        where set; None with ``predict`` off, for a caller that only publishes the states)."""
        s_dot, s_ddot, d_dot, d_ddot = self._frenet_now()
        st = self.states
        prediction = predict_opponents(self.ref, self.s_m, self.d_m, s_dot, self.config.prediction, d_dot, s_ddot) if predict else None
        theirs = self.config.opponents_prediction
        opponents = predict_opponents(self.ref, self.s_m, self.d_m, s_dot, theirs, d_dot, s_ddot) if predict and theirs is not None else None
        return Observation(
            self.time_s,
            self.scenario.agent_ids,
            self.s_m.copy(),
            s_dot,
            s_ddot,
            self.d_m.copy(),
            d_dot,
            d_ddot,
            st.x_m.copy(),
            st.y_m.copy(),
            st.yaw_rad.copy(),
            st.v_mps.copy(),
            st.a_mps2.copy(),
            self.progress_m.copy(),
            prediction,
            opponents,
            self.config.ego_index,
        )

    def _due(self) -> NDArray[np.bool_]:
        """The agents that the coming step replans: the forced ones and, at a replanning step, all."""
        due = self._force_replan.copy()
        if self.step_count % self.config.replan_steps == 0:
            due[:] = True
        return due

    def plan_ahead(self, skip: tuple[int, ...] = ()) -> None:
        """Call now the policies that the coming ``step`` would call (every due agent's but those in ``skip``) on
        the observation it would build; that step then takes these results, the same trajectories. For a caller
        with something to wait for meanwhile: the simulator node plans the other cars while the graph plans the
        ego (the policy in ``skip``, whose plan comes later)."""
        due = self._due()
        if not due.any():
            self._ahead = None
            return
        obs = self.observation()
        self._ahead = (self.step_count, obs, {int(i): self.policies[i](int(i), obs) for i in np.flatnonzero(due) if int(i) not in skip})

    def _replan(self, due: NDArray[np.bool_]) -> None:
        ahead, self._ahead = self._ahead, None
        obs, planned_ahead = (ahead[1], ahead[2]) if ahead is not None and ahead[0] == self.step_count else (self.observation(), {})
        st = self.states
        for i in np.flatnonzero(due):
            result = planned_ahead[int(i)] if int(i) in planned_ahead else self.policies[i](int(i), obs)
            if isinstance(result, PlanResult):
                self.fallbacks[i] += int(result.fallback)
                trajectory = Trajectory.from_plan(
                    result,
                    obs.frenet_state(int(i)),
                    float(st.x_m[i]),
                    float(st.y_m[i]),
                    float(st.yaw_rad[i]),
                    float(st.v_mps[i]),
                    float(st.a_mps2[i]),
                    self.ref.length_m,
                )
            elif isinstance(result, Trajectory):
                trajectory = result
            else:
                raise ValueError(f"policy of agent {i} returned {type(result).__name__}, expected PlanResult or Trajectory")
            self._trajectories[i] = trajectory
            self._plan_time_s[i] = self.time_s
        planned = [tr for tr in self._trajectories if tr is not None]
        if len(planned) < len(self._trajectories):
            raise RuntimeError("an agent has no plan after replanning (the first step plans for every agent)")
        lengths = {tr.n_points for tr in planned}
        if len(lengths) > 1:
            m = self.config.trajectory_points
            planned = [tr if tr.n_points == m else tr.resampled(m) for tr in planned]
            self._trajectories = list(planned)
        self._batch = TrajectoryBatch.stack(planned)
        self._force_replan[:] = False

    # -- one step -------------------------------------------------------------------------------------
    def step(self, ego_command: tuple[float, float] | None = None) -> None:
        """One step of dt. ``ego_command`` (steering angle [rad], acceleration [m/s^2]): the ego drives these
        instead of the simulator's own tracking of its plan (a controller outside the simulator, e.g. the
        tracking_controller node); kinematic tracking only."""
        cfg, ref, dt = self.config, self.ref, self.config.dt_s
        if ego_command is not None and cfg.tracking is not TrackingMode.KINEMATIC:
            raise ValueError("an ego command needs tracking 'kinematic' (with 'ideal' the cars are placed on their plans)")
        due = self._due()
        if due.any():
            self._replan(due)
        batch = self._batch
        if batch is None:
            raise RuntimeError("no plans to follow (the first step plans for every agent)")
        elapsed = self.time_s - self._plan_time_s
        s_prev = self.s_m
        if cfg.tracking is TrackingMode.KINEMATIC:
            steer, accel = tracking_commands(self.states, batch, elapsed, self.params, cfg.controller, dt)
            if ego_command is not None:
                steer[cfg.ego_index], accel[cfg.ego_index] = ego_command
            self.states = step_bicycle(self.states, steer, accel, self.params, dt)
            s, d = ref.to_frenet(self.states.x_m, self.states.y_m, s_hint_m=s_prev + self.states.v_mps * dt)
            self._frenet_from_plan[:] = False
        else:
            x, y, yaw, v, a = batch.sample_map(elapsed + dt)
            self.states = self.states.with_values(x_m=x, y_m=y, yaw_rad=wrap_angle(yaw), v_mps=np.maximum(v, 0.0), a_mps2=a)
            frenet = batch.sample_frenet(elapsed + dt)
            has = batch.has_frenet
            s_hint = np.where(has, np.nan_to_num(frenet[0]), s_prev + self.states.v_mps * dt)
            s_pose, d_pose = ref.to_frenet(x, y, s_hint_m=s_hint)
            s = np.where(has, np.mod(np.nan_to_num(frenet[0]), ref.length_m), s_pose)
            d = np.where(has, np.nan_to_num(frenet[3]), d_pose)
            self._plan_frenet = np.where(has[None, :], np.nan_to_num(frenet[[1, 2, 4, 5]]), self._plan_frenet)
            self._frenet_from_plan = has.copy()
        changed = self._handle_offtrack(s, d)
        changed |= self._handle_collisions()
        if cfg.tracking is TrackingMode.IDEAL:
            self._force_replan |= changed
            self._frenet_from_plan &= ~changed
        self.progress_m = self.progress_m + wrap_gap(self.s_m - s_prev, ref.length_m)
        self._frenet_history.append((self.s_m.copy(), self.d_m.copy()))
        self.step_count += 1
        self.time_s = self.step_count * dt
        if cfg.record_log:
            self._record()

    def _handle_offtrack(self, s: FloatArray, d: FloatArray) -> NDArray[np.bool_]:
        ref = self.ref
        left, right = ref.interp(ref.w_left_m, s), ref.interp(ref.w_right_m, s)
        off = (d > left) | (d < -right)
        if off.any():
            d = np.clip(d, -right, left)
            x, y = ref.to_cartesian(s, d)
            heading = ref.heading(s)
            dpsi = wrap_angle(self.states.yaw_rad - heading)
            outwards = off & (((d >= left) & (dpsi > 0.0)) | ((d <= -right) & (dpsi < 0.0)))
            self.states = self.states.with_values(
                x_m=np.where(off, x, self.states.x_m),
                y_m=np.where(off, y, self.states.y_m),
                yaw_rad=np.where(outwards, heading, self.states.yaw_rad),
                v_mps=np.where(off, self.states.v_mps * self.config.offtrack_speed_factor, self.states.v_mps),
            )
        self.offtrack_events += off & ~self._offtrack
        self._offtrack = off
        self.s_m, self.d_m = s, d
        return off

    def _pair_poses(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        i, j = self._pairs
        st = self.states
        return st.x_m[i], st.y_m[i], st.yaw_rad[i], st.x_m[j], st.y_m[j], st.yaw_rad[j]

    def _handle_collisions(self) -> NDArray[np.bool_]:
        n = self.scenario.n_agents
        changed = np.zeros(n, dtype=bool)
        if self._pairs[0].size == 0:
            return changed
        i, j = self._pairs
        overlap = screened_overlap(*self._pair_poses(), self.vehicle.length_m, self.vehicle.width_m)
        contact = overlap > 0.0
        new = contact & ~self._contact
        if new.any():  # a new contact is rare: most steps skip the bookkeeping
            np.add.at(self.collision_events, i[new], 1)
            np.add.at(self.collision_events, j[new], 1)
            ego = self.config.ego_index
            ego_new = new & ((i == ego) | (j == ego))
            self.ego_collision_events += int(np.sum(ego_new))
            if ego_new.any():
                self._record_contacts(np.where(i[ego_new] == ego, j[ego_new], i[ego_new]), overlap[ego_new])
        self._contact = contact
        self._update_gaps(overlap)
        if self.config.collision_mode is CollisionMode.DATA_GENERATION and contact.any():
            c = np.where(contact, overlap, 0.0)
            j_ahead = wrap_gap(self.s_m[j] - self.s_m[i], self.ref.length_m) > 0.0
            rear, front = np.where(j_ahead, i, j), np.where(j_ahead, j, i)
            log_factor = np.zeros(n)
            np.add.at(log_factor, rear, -self.config.rear_penalty_1pm * c)
            np.add.at(log_factor, front, -self.config.front_penalty_1pm * c)
            self.states = self.states.with_values(v_mps=self.states.v_mps * np.exp(log_factor))
            changed[i[contact]] = True
            changed[j[contact]] = True
        return changed

    def _record_contacts(self, others: NDArray[np.int64], overlap: FloatArray) -> None:
        """Append a ContactEvent (sim/contacts.py) for each new contact of the ego with agent ``others[k]``
        (the states are the step's, before any DATA_GENERATION penalty). Reads the state, changes nothing."""
        ref, dt, ego, length = self.ref, self.config.dt_s, self.config.ego_index, self.ref.length_m
        st = self.states
        s_prev, d_prev = self._frenet_history[-1]
        s_back, d_back = self._frenet_history[0]
        lookback_s = len(self._frenet_history) * dt
        yaw_rel = wrap_angle(st.yaw_rad - ref.heading(self.s_m))
        for k, depth in zip(others.tolist(), overlap.tolist()):
            gap = float(wrap_gap(np.array(self.s_m[k] - self.s_m[ego]), length))
            gap_prev = float(wrap_gap(np.array(s_prev[k] - s_prev[ego]), length))
            offset = float(self.d_m[k] - self.d_m[ego])
            offset_prev = float(d_prev[k] - d_prev[ego])
            self.contacts.append(
                ContactEvent(
                    t_s=float((self.step_count + 1) * dt),
                    other_index=int(k),
                    ego_s_m=float(self.s_m[ego]),
                    ego_d_m=float(self.d_m[ego]),
                    ego_v_mps=float(st.v_mps[ego]),
                    ego_yaw_rel_rad=float(yaw_rel[ego]),
                    ego_d_change_m=float(self.d_m[ego] - d_back[ego]),
                    other_s_m=float(self.s_m[k]),
                    other_d_m=float(self.d_m[k]),
                    other_v_mps=float(st.v_mps[k]),
                    other_yaw_rel_rad=float(yaw_rel[k]),
                    other_d_change_m=float(self.d_m[k] - d_back[k]),
                    ego_x_m=float(st.x_m[ego]),
                    ego_y_m=float(st.y_m[ego]),
                    gap_m=gap,
                    lateral_offset_m=offset,
                    closing_s_mps=-float(np.sign(gap)) * float(wrap_gap(np.array(gap - gap_prev), length)) / dt,
                    closing_d_mps=-float(np.sign(offset)) * (offset - offset_prev) / dt,
                    overlap_m=float(depth),
                    lookback_s=float(lookback_s),
                )
            )

    def _update_gaps(self, overlap: FloatArray) -> None:
        i, j = self._pairs
        ego = self.config.ego_index
        mine = (i == ego) | (j == ego)
        if not mine.any():
            return
        xa, ya, ta, xb, yb, tb = (v[mine] for v in self._pair_poses())
        centre = np.hypot(xb - xa, yb - ya)
        self.min_centre_distance_m = min(self.min_centre_distance_m, float(np.min(centre)))
        # clearance >= centre distance - diagonal: only pairs that could beat the minimum are measured exactly
        near = centre - np.hypot(self.vehicle.length_m, self.vehicle.width_m) < self.min_clearance_m
        if near.any():
            clearance = rectangle_clearance(xa[near], ya[near], ta[near], xb[near], yb[near], tb[near], self.vehicle.length_m, self.vehicle.width_m)
            self.min_clearance_m = min(self.min_clearance_m, float(np.min(clearance)))
        self.max_penetration_m = max(self.max_penetration_m, float(np.max(np.maximum(overlap[mine], 0.0))))

    def _record(self) -> None:
        st = self.states
        self._log.append(
            (self.time_s, st.x_m.copy(), st.y_m.copy(), st.yaw_rad.copy(), st.v_mps.copy(), self.s_m.copy(), self.d_m.copy(), self.progress_m.copy())
        )

    # -- episode --------------------------------------------------------------------------------------
    def total_positions_m(self) -> FloatArray:
        """P_i = wrap(s_i0 - s_ego,0) + progress_i [m] (see hybrid_planner_ros.sim.metrics)."""
        return self._start_offset_m + self.progress_m

    def metrics(self) -> EpisodeMetrics:
        ego = self.config.ego_index
        start_rank = int(ranks(self._start_offset_m)[ego])
        end_rank = int(ranks(self.total_positions_m())[ego])
        return EpisodeMetrics(
            ego_index=ego,
            ego_collision_events=int(self.ego_collision_events),
            ego_collided=self.ego_collision_events > 0,
            collision_events=tuple(int(v) for v in self.collision_events),
            delta_position=start_rank - end_rank,
            start_rank=start_rank,
            end_rank=end_rank,
            progress_m=tuple(round(float(v), 6) for v in self.progress_m),
            min_centre_distance_m=float(self.min_centre_distance_m),
            min_clearance_m=float(self.min_clearance_m),
            max_penetration_m=float(self.max_penetration_m),
            offtrack_events=tuple(int(v) for v in self.offtrack_events),
            planner_fallbacks=tuple(int(v) for v in self.fallbacks),
            duration_s=float(self.time_s),
            steps=int(self.step_count),
        )

    def run(self) -> EpisodeResult:
        """Step until the scenario's duration; return the metrics (and the log with config.record_log)."""
        n_steps = int(round(self.scenario.duration_s / self.config.dt_s))
        while self.step_count < n_steps:
            self.step()
        log = None
        if self.config.record_log:
            columns = list(zip(*self._log))
            log = EpisodeLog(np.array(columns[0]), *(np.stack(c) for c in columns[1:]))
        return EpisodeResult(self.scenario.name, self.seed, self.metrics(), log, tuple(self.contacts))
