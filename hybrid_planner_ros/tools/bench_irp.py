"""hybrid-bench irp: theta optimisation (fixed budget, no early stop) plus the IRP, with two opponents.

Scenario (fixed by --seed): the ego at a random arc length of the track at 90 % of the race line's speed on
the race line; opponent 1 20 m behind at d = +2 m and 5 m/s faster (blocking active), opponent 2 30 m ahead
at d = -1.5 m and 5 m/s slower (overtaking active). The model is randomly initialised (torch.manual_seed)
with the right shapes and a normaliser fitted on 256 toy rows (game.synthetic): the timing does not depend on
the weights' values. The ascent runs ``irp_iterations`` steps (default 20, tol = 0, so no early stop); the
solver's weights are extracted once, outside the timing, as the node does once per model.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np


def bench_irp(args: argparse.Namespace) -> dict:
    """Time game.solve on the scenario above.

    args: repeat, warmup, seed, track (as hybrid-bench), optional irp_iterations (int, default 20),
    irp_backend ("compiled" | "numpy" | "torch"; default config/irp_inference.yaml's), irp_joint (bool, default False: the ego's theta only).
    Returns the JSON dict: name, backend, track, opponents, iterations, irp_points, phi_m, n, median_ms,
    p95_ms, p99_ms, min_ms.
    """
    import torch

    from hybrid_planner_ros.game import compiled
    from hybrid_planner_ros.game import (
        AgentState,
        FeatureLayout,
        GameModel,
        Normaliser,
        Theta,
        load_ascent_config,
        numpy_potential,
        solve,
        synthetic_dataset,
    )
    from hybrid_planner_ros.tools.timing import time_it
    from hybrid_planner_ros.track import load_track

    torch.set_num_threads(1)
    iterations = int(getattr(args, "irp_iterations", 20) or 20)
    backend = getattr(args, "irp_backend", None) or load_ascent_config().backend
    joint = bool(getattr(args, "irp_joint", False))
    ref = load_track(args.track)
    data = synthetic_dataset(ref, 256, seed=args.seed)
    normaliser = Normaliser.fit(data.features(), data.targets_m)
    model = GameModel.create(FeatureLayout(lookahead_m=data.lookahead_m), normaliser, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    s0 = float(rng.uniform(0.0, ref.length_m))
    v0 = 0.9 * float(ref.interp(ref.v_ref_mps, np.array(s0)))
    ego = AgentState(s0, 0.0, v0)
    opponents = [AgentState(s0 - 20.0, 2.0, v0 + 5.0), AgentState(s0 + 30.0, -1.5, max(v0 - 5.0, 0.0))]
    config = replace(load_ascent_config(), max_iterations=iterations, tol=0.0, backend=backend, joint=joint)
    numpy_potential(model)  # weight extraction, once per model
    compiled.warm_up()
    theta_prev = Theta.middle()

    def cycle():
        return solve(model, ref, ego, opponents, theta_prev, config)

    result = cycle()
    out = {
        "name": "irp",
        "backend": backend,
        "joint": joint,
        "track": args.track,
        "opponents": len(opponents),
        "iterations": result.iterations,
        "max_iterations": iterations,
        "irp_points": int(result.irp.irp.s_m.size),
        "phi_m": round(result.phi, 3),
        "s0_m": round(s0, 1),
    }
    out.update(time_it(cycle, args.repeat, args.warmup))
    return out
