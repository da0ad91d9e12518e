"""Where the ego's first contact happens on Monza, in the episodes where only one of baseline and w_strat = 1
collided (docs/evaluation.md, Monza). Reruns those episodes with the state log; run from the repository root
after `hybrid-eval all --track Monza` (it reads the cached per-episode results).

    .venv/bin/python scripts/locate_contacts.py
"""

import json
from multiprocessing import Pool

import numpy as np

from hybrid_planner_ros.eval.runner import EvalContext, run_episode_job, warm_caches
from hybrid_planner_ros.eval.studies import StudyOptions, ablation_specs, scenario_set, specs_by_name
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle, episode_seeds
from hybrid_planner_ros.sim.geometry import penetration_depth
from hybrid_planner_ros.laps import wrap_gap

track = "Monza"
ref, veh = cached_reference(track), cached_vehicle()
options = StudyOptions(guidance="game", w_default=load_planner_config().w_strat)
specs = specs_by_name(ablation_specs(options))
scen = scenario_set(ref, veh, "random", options)
seeds = episode_seeds(200, 0)
base = json.load(open(f"runs/eval/{track}-random/w0.json"))["episodes"]
w1 = json.load(open(f"runs/eval/{track}-random/w1.json"))["episodes"]
only_w1 = [k for k in range(200) if w1[k]["metrics"]["ego_collided"] and not base[k]["metrics"]["ego_collided"]]
only_b = [k for k in range(200) if base[k]["metrics"]["ego_collided"] and not w1[k]["metrics"]["ego_collided"]]
ctx = EvalContext(track=track, model_path="models/game_model.pt", record_log=True)
warm_caches(ctx, [specs["w1"]])
jobs = [(k, scen[k], seeds[k], specs["w1"], ctx) for k in only_w1] + [(k, scen[k], seeds[k], specs["w0"], ctx) for k in only_b]


def contact(job):
    """(config, episode, s [m], ego speed [m/s], who hit whom, max |kappa| in the next 200 m) of the first ego contact."""
    entry = run_episode_job(job)
    log = entry["log"]
    x, y, yaw, v, s = (np.asarray(log[n]) for n in ("x_m", "y_m", "yaw_rad", "v_mps", "s_m"))
    for t in range(x.shape[0]):
        for j in range(1, x.shape[1]):
            if penetration_depth(x[t, 0], y[t, 0], yaw[t, 0], x[t, j], y[t, j], yaw[t, j], veh.length_m, veh.width_m) > 0:
                ahead = float(wrap_gap(np.array(s[t, j] - s[t, 0]), ref.length_m))
                kappa = float(np.max(np.abs(ref.interp(ref.kappa_1pm, (s[t, 0] + np.arange(0, 200, 5)) % ref.length_m))))
                return (
                    job[3].name,
                    job[0],
                    round(float(s[t, 0]), 0),
                    round(float(v[t, 0]), 1),
                    "hit from behind" if ahead < 0 else "ran into the car ahead",
                    round(kappa, 3),
                )
    return job[3].name, job[0], None


with Pool(2) as pool:
    for r in pool.imap(contact, jobs):
        print(r, flush=True)
