"""A variant of the strategic cost that does not pay the planner to slow down (beyond the paper).

The paper's term J_strat = int |d(s) - d_IRP(s)| ds integrates over the arc length a candidate covers in the
3 s horizon, so for any candidate that does not follow the IRP exactly a slower candidate is cheaper: with
d - d_IRP ~ 0.3 m and 150 m covered, J_strat ~ 45 m^2, and every m/s less saves about T |d - d_IRP| ~ 1 m^2,
which at w_strat >= 10 outweighs the whole velocity term (docs/evaluation.md, cost scales). Dividing by the
candidate's own length L = s(T) - s(0) gives the mean lateral distance to the IRP [m],

    J_strat,per_metre = J_strat / max(L, 1 m),

which is independent of the speed for a given lateral motion. ``PerMetreStrategyPolicy`` is the sampling
planner with J_total = J_perf + w J_strat,per_metre, built from the planner's own building blocks
(generation, checks, costs, the same selection and the planner's own result builder), so with w = 0 it
picks exactly what ``SamplingPlanner.plan`` picks (tested).
"""

from __future__ import annotations

import time

import numpy as np

from hybrid_planner_ros.planning.candidates import generate_candidates
from hybrid_planner_ros.planning.cost import candidate_costs
from hybrid_planner_ros.planning.feasibility import check_feasibility
from hybrid_planner_ros.planning.types import PlanResult
from hybrid_planner_ros.sim.policies import IRPProvider, Observation


def per_metre_plan(planner, state, predictions, irp, p_vel: float, w_strat: float) -> PlanResult:
    """One planning cycle with the per-metre strategic term (module doc). planner: a SamplingPlanner."""
    cands = generate_candidates(planner.tables, planner.vehicle, planner.config, state, p_vel)
    feas = check_feasibility(cands, planner.vehicle, planner.config)
    costs = candidate_costs(cands, planner.config, planner.tables.length_m, predictions, irp, p_vel, 0.0)
    n_sets, n_lat, n_lon = cands.grid_shape
    length = np.maximum(cands.s_m[:, -1] - float(state.s_m), 1.0)  # (n_lon,): s is unwrapped along a candidate
    strategy = costs.strategy / np.broadcast_to(length, (n_sets, n_lat, n_lon)).ravel()
    total = costs.performance + w_strat * strategy if w_strat else costs.performance
    if feas.counts.feasible:
        index = int(np.argmin(np.where(feas.feasible, total, np.inf)))
        fallback = False
    else:
        violation = feas.total_violation
        least = violation <= violation.min() * (1.0 + 1e-9) + 1e-12
        index = int(np.argmin(np.where(least, total, np.inf)))
        fallback = True
    return planner._result(cands, index, float(total[index]), float(strategy[index]), feas.counts, fallback, False)


class PerMetreStrategyPolicy:
    """The sampling-planner policy with the per-metre strategic term (module doc).

    planner: a SamplingPlanner, or a ``TimedPlanner`` (its ``plan_times_s`` then gets this cycle's time);
    w_strat: weight [1/m]; p_vel: speed scale without a provider; irp_provider: the IRP / p_vel hook;
    schedule: a WStratSchedule (then w_strat per call from it, as schedule.py; ``weights`` lists them).
    """

    def __init__(self, planner, w_strat: float, p_vel: float = 1.0, irp_provider: IRPProvider | None = None, schedule=None) -> None:
        if not (np.isfinite(w_strat) and w_strat >= 0.0):
            raise ValueError(f"w_strat must be a finite number >= 0, got {w_strat}")
        self.planner, self.w_strat, self.p_vel, self.irp_provider = planner, float(w_strat), float(p_vel), irp_provider
        self.schedule = schedule
        self._raw = getattr(planner, "_planner", planner)
        self.weights: list[float] = []

    def __call__(self, agent_index: int, observation: Observation) -> PlanResult:
        state = observation.frenet_state(agent_index)
        predictions = observation.predictions_of_others(agent_index)
        irp, p_vel = (None, self.p_vel) if self.irp_provider is None else self.irp_provider(agent_index, observation.time_s, observation)
        w = self.w_strat if self.schedule is None else self.schedule.weight(agent_index, observation, self._raw.reference.length_m)
        self.weights.append(w)
        start = time.perf_counter()
        result = per_metre_plan(self._raw, state, predictions, irp, float(p_vel), w)
        times = getattr(self.planner, "plan_times_s", None)
        if times is not None:
            times.append(time.perf_counter() - start)
        return result
