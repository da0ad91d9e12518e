"""hybrid-bench planner: one full planning cycle (generation, checks, cost, selection) on a track.

Scenario (fixed by --seed): the ego at a random arc length on the race line offset by up to 1 m, at 90 % of
the race line's speed; two opponents 30 m and 60 m ahead at d = +2 m and -2 m, predicted at constant
speed (80 % of the ego's) over 3 s at 0.1 s; an IRP over the next 400 m, a Gaussian shift of 3 m; w_strat
= 100. The planner's tables are built once, outside the timing, as the node builds them once.
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np

from hybrid_planner_ros.tools.timing import time_it


def planner_scenario(track: str, seed: int) -> SimpleNamespace:
    """Build the scenario above: planner, ref, state, predictions, irp, s0 and ``cycle`` (one ``plan`` call).

    Also used by scripts/compare_published_planner.py, which times the same cycle beside the published planner.
    """
    from hybrid_planner_ros.planning import IRP, FrenetState, Predictions, SamplingPlanner, load_planner_config
    from hybrid_planner_ros.track import load_track
    from hybrid_planner_ros.vehicle import load_vehicle

    vehicle = load_vehicle()
    ref = load_track(track, vehicle=vehicle)
    config = load_planner_config()
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(seed)
    s0 = float(rng.uniform(0.0, ref.length_m))
    v0 = 0.9 * float(ref.interp(ref.v_ref_mps, np.array(s0)))
    state = FrenetState(s0, v0, 0.0, float(rng.uniform(-1.0, 1.0)), 0.0, 0.0)
    t_pred = np.arange(0.0, 3.05, 0.1)
    s_opp = np.array([[s0 + 30.0], [s0 + 60.0]]) + 0.8 * v0 * t_pred[None, :]
    predictions = Predictions(t_pred, np.mod(s_opp, ref.length_m), np.array([[2.0], [-2.0]]) * np.ones_like(t_pred))
    s_irp = s0 + np.arange(0.0, 400.0, 2.0)
    irp = IRP(s_irp, 3.0 * np.exp(-0.5 * ((s_irp - s0 - 150.0) / 60.0) ** 2))

    def cycle():
        return planner.plan(state, predictions, irp, p_vel=1.0, w_strat=100.0)

    return SimpleNamespace(planner=planner, ref=ref, state=state, predictions=predictions, irp=irp, s0=s0, cycle=cycle)


def bench_planner(args: argparse.Namespace) -> dict:
    """Time ``SamplingPlanner.plan`` on the scenario above; args: repeat, warmup, seed, track."""
    scenario = planner_scenario(args.track, args.seed)
    cycle, predictions = scenario.cycle, scenario.predictions
    result = cycle()
    out = {
        "name": "planner",
        "track": args.track,
        "candidates": result.counts.total,
        "feasible": result.counts.feasible,
        "removed": {
            "curvature": result.counts.removed_curvature,
            "bounds": result.counts.removed_bounds,
            "acceleration": result.counts.removed_acceleration,
        },
        "fallback": result.fallback,
        "s0_m": round(scenario.s0, 1),
        "opponents": predictions.n_opponents,
    }
    out.update(time_it(cycle, args.repeat, args.warmup))
    return out
