"""The sampling planner's cycle: generate candidates, check them, cost them, pick the cheapest feasible one.

    tau* = argmin_{tau feasible} J_perf(tau) + w_strat J_strat(tau)
With ``collision_horizon_s`` > 0 the choice is among the feasible candidates that keep clear of every
predicted opponent over that first part of the horizon (``predicted_contact``), when there are any. With the
extra hypotheses (a car holding its place on the track, a car turning back to the line) and
``collision_prediction_fallback``, a pool with none clear of all of them keeps those clear of the prediction.
With ``evasive_lateral_s`` > 0, a pool with none clear is followed by the evasive pool (the same end speeds
and offsets, its lateral moves ending at that time instead of the horizon): the cheapest of it that keeps
clear is taken, else the main pool's choice as before. A move that takes the whole horizon is too slow to
get round a car met within a second or two; a car that keeps clear never plans from that pool. With
``evasive_brake_decel_mps2`` > 0, a braking pool follows the evasive one when that has none clear either:
profiles that brake at once, at a ladder of decelerations, to each lower end speed (``braking_candidates``);
a quartic that ends its braking at the horizon sheds its speed too late for a car met within a second. With
``collision_latest_contact``, when neither pool has a candidate clear, the choice is among the feasible ones whose
first predicted contact comes latest (``first_contact_steps``), not among all of them.
If no candidate is feasible, tau* is flagged ``fallback``: among the candidates that pass the curvature and
acceleration checks, the cheapest whose bounds violation is within ``fallback_bounds_relief_m`` of the
least of them; if none passes those two checks (or the relief is 0), the candidate with the least total
violation (ties: the cheaper). The relief is there because the bounds violation is a maximum over the
horizon at each candidate's own s(t): a car outside the corridor before a narrowing finds its least
violation in the candidates too slow to reach the narrowing, and the published rule (least violation
only) braked it to a near stop in front of the cars behind. With ``fallback_keep_clear`` (and the contact check),
a fallback choice that meets a predicted opponent gives way to the fallback rule over the candidates that keep
clear (none: whose first contact comes latest), of the main pool and of the braking pool: a car too fast for
the bend ahead otherwise brakes as late as the least violating quartic does, into the car braking ahead of it.

Map poses (x, y, yaw) are computed for the chosen trajectory only: no check or cost needs them.
``SamplingPlanner`` holds the state-independent tables; ``plan`` / ``braking_trajectory`` are
the same calls with a small cache of planners keyed by (reference, vehicle, config).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from hybrid_planner_ros.planning import candidates as candidate_kernels
from hybrid_planner_ros.planning.candidates import (
    Candidates,
    PlannerTables,
    braking_candidate,
    braking_candidates,
    evasive_candidates,
    generate_candidates,
)
from hybrid_planner_ros.planning.config import PlannerConfig, load_planner_config
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.rates import gradient_along_last_axis
from hybrid_planner_ros.planning.cost import candidate_costs, opponents_at
from hybrid_planner_ros.planning.feasibility import check_feasibility, from_violations
from hybrid_planner_ros.planning import fused as fused_kernel
from hybrid_planner_ros.planning.fused import fused_evaluation
from hybrid_planner_ros.planning.types import IRP, FrenetState, PlanResult, Predictions
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import VehicleParams


def _check_inputs(state: FrenetState, predictions: Predictions | None, irp: IRP | None, p_vel: float, w_strat: float) -> None:
    if not isinstance(state, FrenetState):
        raise ValueError(f"state must be a FrenetState, got {type(state).__name__}")
    if predictions is not None and not isinstance(predictions, Predictions):
        raise ValueError(f"predictions must be Predictions or None, got {type(predictions).__name__}")
    if irp is not None and not isinstance(irp, IRP):
        raise ValueError(f"irp must be an IRP or None, got {type(irp).__name__}")
    # math's isfinite: numpy's costs a microsecond per call on a Python float (both are floats here, plan() made them)
    if not (math.isfinite(p_vel) and p_vel > 0.0):
        raise ValueError(f"p_vel must be a finite number > 0, got {p_vel}")
    if not (math.isfinite(w_strat) and w_strat >= 0.0):
        raise ValueError(f"w_strat must be a finite number >= 0, got {w_strat}")


@dataclass(frozen=True)
class SamplingPlanner:
    """A planner for one reference, vehicle and config; build with ``SamplingPlanner.create``."""

    reference: Reference
    vehicle: VehicleParams
    config: PlannerConfig
    tables: PlannerTables

    @classmethod
    def create(cls, reference: Reference, vehicle: VehicleParams, config: PlannerConfig | None = None) -> "SamplingPlanner":
        config = config if config is not None else load_planner_config()
        # Compile or load the kernels now, not in the first cycle.
        candidate_kernels.warm_up()
        if config.evaluation == "fused":
            fused_kernel.warm_up()
        reference.poses(np.zeros(2), np.zeros(2), np.zeros(2))  # the chosen trajectory's pose (compiled)
        return cls(reference, vehicle, config, PlannerTables.build(reference, vehicle, config))

    def candidates(self, state: FrenetState, p_vel: float = 1.0) -> Candidates:
        """The whole candidate pool from ``state`` (for inspection and tests)."""
        _check_inputs(state, None, None, p_vel, 0.0)
        return generate_candidates(self.tables, self.vehicle, self.config, state, p_vel)

    def plan(
        self,
        state: FrenetState,
        predictions: Predictions | None = None,
        irp: IRP | None = None,
        p_vel: float = 1.0,
        w_strat: float | None = None,
    ) -> PlanResult:
        """One planning cycle from the ego ``state``.

        predictions: opponents' predicted (s, d) over time (relative to the state), or None;
        irp: the interaction-aware reference d_IRP(s), or None (J_strat = 0);
        p_vel: scales the race line's target speed; w_strat: weight of J_strat (None: config.w_strat;
        0: the baseline planner). Raises ValueError on bad input (NaN state, wrong shapes, p_vel <= 0).
        """
        w_strat = self.config.w_strat if w_strat is None else float(w_strat)
        _check_inputs(state, predictions, irp, float(p_vel), w_strat)
        cands = generate_candidates(self.tables, self.vehicle, self.config, state, p_vel, kinematics=self.config.evaluation != "fused")
        feas, costs = self._evaluate(cands, predictions, irp, p_vel, w_strat, all_costs=False)
        if feas.counts.feasible:
            allowed = feas.feasible
            if self.config.collision_horizon_s > 0.0 and predictions is not None and predictions.n_opponents:
                clear, first_contact = self._contact_check(cands, predictions, allowed)
                if clear.any():
                    allowed = clear
                elif (evasive := self._evasive_choice(state, cands, predictions, irp, p_vel, w_strat)) is not None:
                    return evasive
                elif self.config.collision_latest_contact:
                    allowed = latest_contact(first_contact, allowed)
            index = int(np.argmin(np.where(allowed, costs.total, np.inf)))
            fallback = False
        else:
            if not np.isfinite(costs.total).all():  # the fallback weighs every candidate's cost
                feas, costs = self._evaluate(cands, predictions, irp, p_vel, w_strat)
            index = self._fallback_index(feas, costs.total)
            if self.config.fallback_keep_clear and self.config.collision_horizon_s > 0.0 and predictions is not None and predictions.n_opponents:
                kept = self._fallback_keeping_clear(state, cands, feas, costs, index, predictions, irp, p_vel, w_strat)
                if kept is not None:
                    return kept
            fallback = True
        return self._result(cands, index, float(costs.total[index]), float(costs.strategy[index]), feas.counts, fallback, False)

    def _evaluate(self, cands: Candidates, predictions: Predictions | None, irp: IRP | None, p_vel: float, w_strat: float, all_costs: bool = True):
        """Checks and costs of a pool; with ``all_costs`` False the fused path leaves the costs of candidates that
        fail a check at inf (the choice among feasible ones needs no more)."""
        if self.config.evaluation == "fused":
            return fused_evaluation(cands, self.vehicle, self.config, self.tables.length_m, predictions, irp, p_vel, w_strat, all_costs)
        return check_feasibility(cands, self.vehicle, self.config), candidate_costs(
            cands, self.config, self.tables.length_m, predictions, irp, p_vel, w_strat
        )

    def _evasive_choice(
        self, state: FrenetState, main: Candidates, predictions: Predictions, irp: IRP | None, p_vel: float, w_strat: float
    ) -> PlanResult | None:
        """The cheapest feasible candidate that the contact check allows, when no candidate of the main pool keeps
        clear: of the evasive pool (``evasive_candidates``), else of the braking pool (``braking_candidates``);
        None when neither has one, or neither is on. Its index is counted on from the main pool's candidates, then
        the evasive pool's."""
        config = self.config
        pools: list[Callable[[], Candidates | None]] = []
        if config.evasive_lateral_s > 0.0:
            pools.append(lambda: evasive_candidates(self.tables, config, state, main))
        if config.evasive_brake_decel_mps2 > 0.0:
            pools.append(lambda: braking_candidates(self.tables, config, state, main))
        offset = main.n_candidates
        for make in pools:
            cands = make()
            if cands is None:
                continue
            feas, costs = self._evaluate(cands, predictions, irp, p_vel, w_strat, all_costs=False)
            clear = self._clear_of_contact(cands, predictions, feas.feasible)
            if clear.any():
                index = int(np.argmin(np.where(clear, costs.total, np.inf)))
                result = self._result(cands, index, float(costs.total[index]), float(costs.strategy[index]), feas.counts, False, False)
                return replace(result, index=offset + index, evasive=True)
            offset += cands.n_candidates
        return None

    def _clear_of_contact(self, cands: Candidates, predictions: Predictions, feasible: np.ndarray) -> np.ndarray:
        """The feasible candidates that the contact check allows (``_contact_check``'s first part)."""
        return self._contact_check(cands, predictions, feasible)[0]

    def _contact_check(self, cands: Candidates, predictions: Predictions, feasible: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(clear, first_contact): the feasible candidates that the contact check allows (module doc), those clear
        of every hypothesis (with ``collision_prediction_fallback``, if there are none, those clear of the
        prediction alone), and each candidate's first contact step with every hypothesis (``first_contact_steps``).
        None clear (all False) means the check found none clear: the caller then takes every feasible candidate,
        or with ``collision_latest_contact`` those whose first contact is latest."""
        config, length = self.config, self.tables.length_m
        first_contact, n_check = first_contact_steps(cands, predictions, length, self.vehicle, config, self.reference)
        clear = feasible & (first_contact >= n_check)
        has_alternatives = config.collision_hold_offset_m > 0.0 or config.collision_rejoin_time_s > 0.0 or config.collision_brake_decel_mps2 > 0.0
        if not clear.any() and config.collision_prediction_fallback and has_alternatives:
            clear = feasible & ~predicted_contact(cands, predictions, length, self.vehicle, config, self.reference, alternatives=False)
        return clear, first_contact

    def _fallback_index(self, feas, total_cost, allowed: np.ndarray | None = None) -> int:
        """The fallback choice of the module doc, among the ``allowed`` candidates (None: all)."""
        relief = self.config.fallback_bounds_relief_m
        drivable = (feas.curvature_violation <= 0.0) & (feas.acceleration_violation <= 0.0)
        if allowed is not None:
            drivable = drivable & allowed
        if relief > 0.0 and drivable.any():
            bounds = np.where(drivable, feas.bounds_violation_m, np.inf)
            return int(np.argmin(np.where(bounds <= bounds.min() + relief, total_cost, np.inf)))
        violation = feas.total_violation if allowed is None else np.where(allowed, feas.total_violation, np.inf)
        least = violation <= violation.min() * (1.0 + 1e-9) + 1e-12
        return int(np.argmin(np.where(least, total_cost, np.inf)))

    def _fallback_keeping_clear(
        self, state: FrenetState, main: Candidates, feas, costs, index: int, predictions: Predictions, irp: IRP | None, p_vel: float, w_strat: float
    ) -> PlanResult | None:
        """``fallback_keep_clear``: None when the fallback's choice ``index`` keeps clear of every predicted opponent;
        else the fallback rule over the candidates of the main pool and of the braking pool that keep clear (none:
        those whose first contact comes latest). A car too fast for the bend ahead has no feasible candidate, and
        the least violating one brakes late, as the quartics do; the braking pool's, a little over the limits,
        brakes at once. The braking pool's index counts on as in ``_evasive_choice``."""
        every = np.ones(main.n_candidates, dtype=bool)
        clear, first_contact = self._contact_check(main, predictions, every)
        if clear[index]:
            return None
        checks, totals, strategies, clears, firsts = [feas], [costs.total], [costs.strategy], [clear], [first_contact]
        braking = braking_candidates(self.tables, self.config, state, main) if self.config.evasive_brake_decel_mps2 > 0.0 else None
        if braking is not None:
            b_feas, b_costs = self._evaluate(braking, predictions, irp, p_vel, w_strat)
            b_clear, b_first = self._contact_check(braking, predictions, np.ones(braking.n_candidates, dtype=bool))
            checks.append(b_feas)
            totals.append(b_costs.total)
            strategies.append(b_costs.strategy)
            clears.append(b_clear)
            firsts.append(b_first)
        union = from_violations(*(np.concatenate([getattr(f, name) for f in checks]) for name in _VIOLATIONS))
        clear_all, first_all = np.concatenate(clears), np.concatenate(firsts)
        allowed = clear_all if clear_all.any() else latest_contact(first_all, np.ones(clear_all.size, dtype=bool))
        pick = self._fallback_index(union, np.concatenate(totals), allowed)
        if pick < main.n_candidates:
            return self._result(main, pick, float(costs.total[pick]), float(costs.strategy[pick]), feas.counts, True, False)
        local = pick - main.n_candidates
        assert braking is not None
        cost, strategy = float(totals[1][local]), float(strategies[1][local])
        result = self._result(braking, local, cost, strategy, feas.counts, True, False)
        _, n_lat, n_lon = main.grid_shape
        offset = main.n_candidates + (n_lat * n_lon if self.config.evasive_lateral_s > 0.0 else 0)  # the evasive pool is one set
        return replace(result, index=offset + local, evasive=True)

    def braking_trajectory(self, state: FrenetState) -> PlanResult:
        """Brake at config.braking_decel_mps2 to a stop, holding the current offset (clipped into the bounds).

        For the node's bad-input path: no opponents, no cost terms beyond J_perf; fallback and braking True.
        """
        _check_inputs(state, None, None, 1.0, 0.0)
        cands = braking_candidate(self.tables, self.config, state)
        feas = check_feasibility(cands, self.vehicle, self.config)
        costs = candidate_costs(cands, self.config, self.tables.length_m)
        result = self._result(cands, 0, float(costs.total[0]), 0.0, feas.counts, True, True)
        return result

    def _result(self, cands: Candidates, index: int, cost: float, strategy: float, counts, fallback: bool, braking: bool) -> PlanResult:
        grid = cands.grid_shape
        k_set, k_lat, k_lon = np.unravel_index(index, grid)
        pick = (k_set, k_lat, k_lon)
        s = cands.s_m[k_lon].copy()
        lateral = cands.lateral_of(pick)
        kin = cands.kinematics_of(pick, lateral)
        d, d_dot, d_ddot = (values.copy() for values in lateral)
        x, y, yaw = self.reference.poses(s, d, kin.heading_error_tan)  # compiled: a dozen numpy calls on 30 values
        return PlanResult(
            t_s=cands.t_s.copy(),
            s_m=np.mod(s, self.tables.length_m),
            s_dot_mps=cands.s_dot_mps[k_lon].copy(),
            s_ddot_mps2=cands.s_ddot_mps2[k_lon].copy(),
            d_m=d,
            d_dot_mps=d_dot,
            d_ddot_mps2=d_ddot,
            x_m=x,
            y_m=y,
            yaw_rad=yaw,
            kappa_1pm=kin.kappa_1pm.copy(),
            v_mps=kin.v_mps.copy(),
            ax_mps2=kin.ax_mps2.copy(),
            ay_mps2=kin.ay_mps2.copy(),
            cost=cost,
            strategy_cost=strategy,
            counts=counts,
            fallback=fallback,
            braking=braking,
            index=-1 if braking else int(index),
        )


# The signed check values from_violations takes, in its order; a Feasibility keeps them clipped at 0, which
# from_violations leaves as they are except the bounds, where 0 is within its tolerance.
_VIOLATIONS = ("curvature_violation", "bounds_violation_m", "acceleration_violation")

_CACHE: dict[tuple[int, int, PlannerConfig], SamplingPlanner] = {}
_CACHE_SIZE = 4


def _planner(ref: Reference, vehicle: VehicleParams, config: PlannerConfig) -> SamplingPlanner:
    key = (id(ref), id(vehicle), config)
    planner = _CACHE.get(key)
    if planner is None or planner.reference is not ref or planner.vehicle is not vehicle:
        planner = SamplingPlanner.create(ref, vehicle, config)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = planner  # holds ref and vehicle, so their ids stay unique while cached
    return planner


def plan(
    ref: Reference,
    vehicle: VehicleParams,
    config: PlannerConfig,
    state: FrenetState,
    predictions: Predictions | None = None,
    irp: IRP | None = None,
    p_vel: float = 1.0,
    w_strat: float | None = None,
) -> PlanResult:
    """``SamplingPlanner.plan`` with the planner's tables cached per (ref, vehicle, config)."""
    return _planner(ref, vehicle, config).plan(state, predictions, irp, p_vel, w_strat)


def braking_trajectory(ref: Reference, vehicle: VehicleParams, config: PlannerConfig, state: FrenetState) -> PlanResult:
    """``SamplingPlanner.braking_trajectory`` with the planner's tables cached per (ref, vehicle, config)."""
    return _planner(ref, vehicle, config).braking_trajectory(state)


def latest_contact(first_contact: np.ndarray, feasible: np.ndarray) -> np.ndarray:
    """The feasible candidates whose first predicted contact step (``first_contact_steps``) comes latest, for a pool
    with none clear (``collision_latest_contact``): the least bad of them rather than any feasible one."""
    latest = np.where(feasible, first_contact, -1)
    return latest == latest.max()


def predicted_contact(
    cands: Candidates,
    predictions: Predictions,
    lap_length_m: float,
    vehicle: VehicleParams,
    config: PlannerConfig,
    reference: Reference | None = None,
    alternatives: bool = True,
) -> np.ndarray:
    """(n_candidates,) True where ``first_contact_steps`` finds a contact (the contact check; its doc)."""
    steps, n_check = first_contact_steps(cands, predictions, lap_length_m, vehicle, config, reference, alternatives)
    return steps < n_check


def first_contact_steps(
    cands: Candidates,
    predictions: Predictions,
    lap_length_m: float,
    vehicle: VehicleParams,
    config: PlannerConfig,
    reference: Reference | None = None,
    alternatives: bool = True,
) -> tuple[np.ndarray, int]:
    """(steps, n_check): steps (n_candidates,) the first of the n_check steps within ``collision_horizon_s`` at
    which a candidate meets a hypothesis, n_check where it keeps clear of every one. A contact is where a
    candidate comes within a car length along s and a car width across (each plus ``collision_margin_m``) of
    a predicted opponent at a step within ``collision_horizon_s``: the
    rectangles of two cars aligned with the race line overlap (with ``collision_heading_footprint`` the
    opponent's turned by its heading, ``footprint_reach``). The proximity cost alone trades such a
    trajectory against speed and, in the hybrid, J_strat. With ``collision_hold_offset_m`` > 0 (and the
    ``reference``) each opponent is also checked as if it held its place on the track (``track_hold_alternative``):
    where the race line sweeps across the track the two differ, and the ego cannot tell which one the car does.
    With ``collision_rejoin_time_s`` > 0 each is also checked as if it turned back to the race line
    (``rejoin_alternative``; with ``collision_rejoin_speed_ratio`` > 0 only the slow ones, ``slow_opponents``).
    With ``collision_brake_decel_mps2`` > 0 each is also checked as if it braked that much harder than predicted
    (``braking_alternative``): before the ego's rear-end contacts the car met was slower than its prediction.
    With ``collision_closing_time_s`` > 0 a hypothesis moving across towards a candidate reaches that many seconds
    of its lateral speed further across: the cars that turned back from wide into the ego on Catalunya's turn 10
    were checked just clear (2.3 m against 2.2 m) while they moved over faster than predicted.
    ``alternatives`` False checks the prediction alone. A pool whose lateral
    profiles were not computed (the fused path) is checked by the compiled ``fused.contact_pool`` from its
    LateralSource, with the same answer; this numpy code is the reference."""
    steps = cands.t_s <= config.collision_horizon_s + 1e-9
    t = cands.t_s[steps]
    if not t.size:  # a horizon shorter than the first step checks nothing
        return np.zeros(cands.n_candidates, dtype=np.int64), 0
    source = cands.lateral
    compiled = cands.profiles is None and source is not None
    if compiled:  # the same bits as opponents_at; writable C copies, the types the warm-up compiled for
        pred_t, pred_s, pred_d = (np.array(a, order="C") for a in (predictions.t_s, predictions.s_m, predictions.d_m))
        s_pred, d_pred = fused_kernel.opponents_at(np.array(t, order="C"), pred_t, pred_s, pred_d, float(lap_length_m))
    else:
        s_pred, d_pred = opponents_at(predictions, t, lap_length_m)  # (n_opp, n_t)
    s_alternatives, d_alternatives = [s_pred], [d_pred]  # each opponent once per hypothesis
    if alternatives and config.collision_hold_offset_m > 0.0 and reference is not None and t.size:
        s_alternatives.append(s_pred)
        if compiled:  # the same bits, one call instead of about ten numpy calls on (n_opp, n_t) arrays
            w_left, w_right = reference.kernel_tables(("w_left_m", "w_right_m"))
            d_alternatives.append(
                fused_kernel.track_hold_offsets(s_pred, d_pred, config.collision_hold_offset_m, w_left, w_right, reference.length_m)
            )
        else:
            d_alternatives.append(track_hold_alternative(reference, s_pred, d_pred, config.collision_hold_offset_m))
    if alternatives and config.collision_rejoin_time_s > 0.0 and t.size:
        s_alternatives.append(s_pred)
        rejoining = rejoin_alternative(t, d_pred, config.collision_rejoin_time_s)
        slow = slow_opponents(reference, s_pred, t, config.collision_rejoin_speed_ratio, lap_length_m)
        d_alternatives.append(np.where(slow[:, None], rejoining, d_pred))
    if alternatives and config.collision_brake_decel_mps2 > 0.0 and t.size:
        s_alternatives.append(braking_alternative(t, s_pred, config.collision_brake_decel_mps2))
        d_alternatives.append(d_pred)
    s_opp, d_opp = np.concatenate(s_alternatives), np.concatenate(d_alternatives)
    along_m, across_m = footprint_reach(s_opp, d_opp, t, vehicle, config, compiled)
    # The ego's own reach across beyond half its width, per candidate (collision_ego_heading_footprint); 0 = aligned.
    ego_length = vehicle.length_m if config.collision_ego_heading_footprint else 0.0
    # A hypothesis moving across reaches further on the side it moves to (collision_closing_time_s).
    closing_s = config.collision_closing_time_s if t.size >= 2 else 0.0
    d_rate = gradient_along_last_axis(d_opp, t) if closing_s > 0.0 else np.zeros_like(d_opp)
    if compiled and source is not None:
        steps_first = fused_kernel.contact_pool(
            source.coefficients,
            source.basis5,
            source.blend,
            source.shift,
            source.n_sets,
            t.size,
            np.ascontiguousarray(cands.s_m),
            s_opp,
            d_opp,
            float(lap_length_m),
            along_m,
            across_m,
            np.ascontiguousarray(cands.s_dot_mps),
            source.shift_dot,
            ego_length,
            vehicle.width_m,
            closing_s,
            d_rate,
        )
        return steps_first, t.size
    along = np.abs(wrap_gap(cands.s_m[None, :, steps] - s_opp[:, None, :], lap_length_m)) < along_m[:, None, :]
    n_sets, n_lat, n_lon = cands.grid_shape
    d = cands.d_m.reshape(n_sets * n_lat, n_lon, -1)[:, :, steps]
    reach = across_m[:, None, None, :]
    if ego_length > 0.0:
        d_dot = cands.d_dot_mps.reshape(n_sets * n_lat, n_lon, -1)[:, :, steps]
        reach = reach + ego_heading_reach(d_dot, cands.s_dot_mps[None, :, steps], ego_length, vehicle.width_m)[None]
    gap = d[None] - d_opp[:, None, None, :]
    if closing_s > 0.0:
        rate = d_rate[:, None, None, :]
        reach = reach + np.where(gap * rate > 0.0, closing_s * np.abs(rate), 0.0)
    across = np.abs(gap) < reach
    hits = (across & along[:, None]).any(axis=0).reshape(-1, t.size)  # (n_candidates, n_check)
    return np.where(hits.any(axis=1), hits.argmax(axis=1), t.size), t.size


def ego_heading_reach(d_dot: np.ndarray, s_dot: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """How much further than half its width the ego's rectangle reaches across the race line when turned by
    psi = atan2(d_dot, s_dot): L/2 |sin psi| + W/2 (cos psi - 1), written with the rates (no trigonometry) as
    ``fused.contact_pool`` computes it, the same bits. Along s the ego stays aligned (L/2 cos psi + W/2 |sin psi|
    is within 0.1 m of L/2 below 25 degrees)."""
    norm = np.sqrt(d_dot * d_dot + s_dot * s_dot)
    safe = np.where(norm > 0.0, norm, 1.0)
    return np.where(norm > 0.0, (0.5 * length_m * np.abs(d_dot) + 0.5 * width_m * (s_dot - norm)) / safe, 0.0)


def footprint_reach(
    s_opp: np.ndarray, d_opp: np.ndarray, t_s: np.ndarray, vehicle: VehicleParams, config: PlannerConfig, compiled: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """(along_m, across_m), each (n_h, n_t): how far apart along s and across the centres of the ego and
    opponent hypothesis h must be at step t to keep clear. Aligned with the race line: a car length and a car
    width, plus ``collision_margin_m``. With ``collision_heading_footprint`` the opponent's half of each is that of
    its rectangle turned by its heading relative to the race line, psi = atan2(dd/dt, ds/dt) of the hypothesis
    (L/2 |sin psi| + W/2 cos psi across): the cars that ran into the ego alongside in Monza's chicanes were
    turned 12-28 degrees to the line, their centres 2.3-3.1 m from the ego's centre line (docs/evaluation.md).
    ``compiled``: by ``fused.footprint_reach`` (the same expressions in one pass); this numpy code is the reference."""
    length, width, margin = vehicle.length_m, vehicle.width_m, config.collision_margin_m
    shape = s_opp.shape
    if not config.collision_heading_footprint or shape[1] < 2:
        return np.full(shape, length + margin), np.full(shape, width + margin)
    if compiled:
        return fused_kernel.footprint_reach(
            np.ascontiguousarray(s_opp), np.ascontiguousarray(d_opp), np.ascontiguousarray(t_s), length, width, margin
        )
    d_rate, s_rate = gradient_along_last_axis(np.stack((d_opp, s_opp)), t_s)
    heading = np.arctan2(d_rate, s_rate)
    cos, sin = np.abs(np.cos(heading)), np.abs(np.sin(heading))
    along = 0.5 * length + (0.5 * length * cos + 0.5 * width * sin) + margin
    across = 0.5 * width + (0.5 * length * sin + 0.5 * width * cos) + margin
    return along, across


def rejoin_alternative(t_s: np.ndarray, d_m: np.ndarray, time_constant_s: float) -> np.ndarray:
    """d (n_opp, n_t) of opponents that turn back to the race line from their first predicted offset:
    d(t_1) exp(-(t - t_1) / tau). A car gone wide and slow in a chicane rejoins across the line while the ego
    passes it (docs/evaluation.md, "The chicane contacts"); a prediction that carries its lateral speed on
    sees that move only once it has begun."""
    return d_m[:, :1] * np.exp(-(t_s[None, :] - t_s[0]) / time_constant_s)


def braking_alternative(t_s: np.ndarray, s_m: np.ndarray, decel_mps2: float) -> np.ndarray:
    """s (n_opp, n_t, unwrapped) of opponents that brake ``decel_mps2`` harder than predicted from their first
    predicted step: s(t) - decel (t - t_1)^2 / 2, held where that would go back (a braked car stops, it does not
    reverse). Before the ego's contacts on Monza the car it met was slower than predicted, by 2.8 m at 2 s
    (docs/evaluation.md, "How good the prediction is"); the prediction follows the race line's speed."""
    braked = s_m - 0.5 * decel_mps2 * (t_s[None, :] - t_s[0]) ** 2
    return np.maximum.accumulate(braked, axis=1)


def slow_opponents(reference: Reference | None, s_m: np.ndarray, t_s: np.ndarray, speed_ratio: float, lap_length_m: float) -> np.ndarray:
    """(n_opp,) True for the opponents at s (n_opp, n_t) slower over their first predicted step than
    ``speed_ratio`` v_ref(s): a car far below the race line's speed has left it (braked wide, recovering) and is
    the one that turns back across it. Every opponent with a ratio of 0, no reference or one step."""
    every = np.ones(s_m.shape[0], dtype=bool)
    if speed_ratio <= 0.0 or reference is None or t_s.size < 2:
        return every
    speed = wrap_gap(s_m[:, 1] - s_m[:, 0], lap_length_m) / (t_s[1] - t_s[0])
    return speed < speed_ratio * reference.interp(reference.v_ref_mps, s_m[:, 0])


def track_hold_alternative(reference: Reference, s_m: np.ndarray, d_m: np.ndarray, offset_m: float) -> np.ndarray:
    """d (n_opp, n_t) of opponents at s (unwrapped) that hold their place on the track from the first step on
    instead of their offset from the race line: the centre line's shift c(s(t)) - c(s(t_1)) added, in the share
    min(|d(t_1)| / offset_m, 1) (a car on the race line follows it)."""
    share = np.minimum(np.abs(d_m[:, :1]) / offset_m, 1.0)
    centre = reference.centre_offset(np.mod(s_m, reference.length_m))
    return d_m + share * (centre - centre[:, :1])
