"""How big each cost term of the planner is at typical states, so that a w_strat value can be read in our units.

For each sample state (the ego at the start of a randomized episode, its predictions of the others and the
IRP and p_vel of the ego's guidance there) the whole candidate pool is generated and checked, and every
term is evaluated for every candidate:

    c_dv, c_dk, c_drl, sum_i c_pr,i  (each times its weight: the terms of J_perf),   J_strat [m^2] (unweighted)

Reported per term, as the median over the states: its value for the candidate the baseline picks
(w_strat = 0), and its spread over the feasible candidates (90th minus 10th percentile), which is what
decides between candidates. For every w_strat of the ablation: the J_strat and J_perf of the candidate then
picked, its end speed and end offset, and the J_perf given up relative to the baseline's pick.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from hybrid_planner_ros.planning.cost import candidate_costs
from hybrid_planner_ros.planning.feasibility import check_feasibility
from hybrid_planner_ros.sim.policies import ConstantSpeedPolicy
from hybrid_planner_ros.sim.scenarios import Scenario
from hybrid_planner_ros.sim.simulator import Simulator

TERMS = ("velocity", "curvature", "raceline", "proximity")
_WEIGHT = {"velocity": "w_velocity", "curvature": "w_curvature", "raceline": "w_raceline", "proximity": "w_proximity"}


def _term_config(config, term: str):
    zero = {name: 0.0 for name in _WEIGHT.values()}
    zero[_WEIGHT[term]] = getattr(config, _WEIGHT[term])
    return replace(config, **zero)


def cost_scales(planner, scenarios: Sequence[Scenario], provider, weights: Sequence[float]) -> dict:
    """The table of the module doc over the first observation of every scenario.

    planner: a SamplingPlanner; scenarios: 3-car scenarios; provider: an IRP provider for agent 0 (GameIRP,
    FixedThetaIRP) or None (then J_strat is 0); weights: the w_strat values to compare.
    """
    ref, vehicle, config = planner.reference, planner.vehicle, planner.config
    per_term: dict[str, dict[str, list[float]]] = {t: {"chosen": [], "spread": []} for t in (*TERMS, "J_perf", "J_strat")}
    picks: dict[float, dict[str, list[float]]] = {
        float(w): {"J_strat_m2": [], "J_perf": [], "J_perf_given_up": [], "end_speed_mps": [], "end_offset_m": []} for w in weights
    }
    ratio = []
    for scenario in scenarios:
        sim = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * scenario.n_agents)
        obs = sim.observation()
        state, predictions = obs.frenet_state(0), obs.predictions_of_others(0)
        if hasattr(provider, "reset"):
            provider.reset()
        irp, p_vel = (None, scenario.p_vel[0]) if provider is None else provider(0, 0.0, obs)
        cands = planner.candidates(state, float(p_vel))
        feasible = check_feasibility(cands, vehicle, config).feasible
        if not feasible.any():
            continue
        length = planner.tables.length_m
        terms = {t: candidate_costs(cands, _term_config(config, t), length, predictions, None, float(p_vel)).performance for t in TERMS}
        full = candidate_costs(cands, config, length, predictions, irp, float(p_vel), 0.0)
        terms["J_perf"], terms["J_strat"] = full.performance, full.strategy
        base = int(np.argmin(np.where(feasible, full.performance, np.inf)))
        for t, values in terms.items():
            f = values[feasible]
            per_term[t]["chosen"].append(float(values[base]))
            per_term[t]["spread"].append(float(np.percentile(f, 90) - np.percentile(f, 10)))
        if per_term["J_strat"]["spread"][-1] > 0:
            ratio.append(per_term["J_perf"]["spread"][-1] / per_term["J_strat"]["spread"][-1])
        grid = cands.grid_shape
        for w in picks:
            k = int(np.argmin(np.where(feasible, full.performance + w * full.strategy, np.inf)))
            k_set, k_lat, k_lon = np.unravel_index(k, grid)
            picks[w]["J_strat_m2"].append(float(full.strategy[k]))
            picks[w]["J_perf"].append(float(full.performance[k]))
            picks[w]["J_perf_given_up"].append(float(full.performance[k] - full.performance[base]))
            picks[w]["end_speed_mps"].append(float(cands.s_dot_mps[k_lon, -1]))
            picks[w]["end_offset_m"].append(float(cands.d_m[k_set, k_lat, k_lon, -1]))
    med = lambda v: round(float(np.median(v)), 4) if v else None  # noqa: E731
    return {
        "states": len(per_term["J_perf"]["chosen"]),
        "weights": {t: float(getattr(config, _WEIGHT[t])) for t in TERMS},
        "terms": {t: {"chosen_median": med(v["chosen"]), "spread_p90_p10_median": med(v["spread"])} for t, v in per_term.items()},
        "w_strat_break_even_median": med(ratio),
        "picks": {f"{w:g}": {k: med(v) for k, v in d.items()} for w, d in picks.items()},
    }


def study_cost_scales(context, specs: Sequence, track: str, scenarios: Sequence[Scenario], weights: Sequence[float]) -> dict:
    """``cost_scales`` for an ablation: the shipped planner on ``track`` and the IRP provider of the first
    guided spec (None: J_strat 0), with its assets built in this process first."""
    from hybrid_planner_ros.eval.runner import _planner_config, _provider, warm_caches
    from hybrid_planner_ros.sim.runner import cached_planner

    guided = next((s for s in specs if s.guidance != "none"), None)
    warm_caches(context, [guided] if guided is not None else list(specs[:1]))
    planner = cached_planner(track, _planner_config(None))
    provider = _provider(guided, context, scenarios[0]) if guided is not None else None
    return cost_scales(planner, scenarios, None if provider is None else provider.provider, weights)
