"""Screening runs for the safety changes (docs/evaluation.md, "Making it safer"): the first N episodes of the
1000-episode randomized set, seed 0, for the study's rows (w0 = baseline, schedule = the hybrid default),
with settings laid over the shipped ones. Not a study: no decision is taken on these; they pick what the
pre-registered 1000-episode study then tests.

    .venv/bin/python scripts/safety_trials.py TRACK N NAME [GROUP.KEY=VALUE ...] [rows=w0,schedule]

GROUP is pred (config/opponent_prediction.yaml's prediction), plan (sampling_planner's planner) or sched
(its schedule). Prints one line per row (collisions, at-fault collisions, avg dP, contacts by kind) and
writes runs/trials/TRACK-NAME.json (per-episode collided and dP, for paired comparisons).
"""
import json
import sys
import time
from collections import Counter
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import yaml

from hybrid_planner_ros.eval.contacts import ContactEvent, classify_contact
from hybrid_planner_ros.eval.runner import EvalContext, run_episode_job, warm_caches
from hybrid_planner_ros.eval.studies import StudyOptions, scenario_set, study_specs
from hybrid_planner_ros.sim.config import load_sim_config
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle, episode_seeds

STUDY_EPISODES = 1000  # the pre-registered study's set; the first N of it are run


def parse(arguments: list[str]) -> tuple[dict, list[str] | None]:
    overrides: dict = {"pred": {}, "plan": {}, "sched": {}}
    rows = None
    for argument in arguments:
        key, _, value = argument.partition("=")
        if key == "rows":
            rows = value.split(",")
            continue
        group, _, name = key.partition(".")
        if group not in overrides or not name or not value:
            sys.exit(f"bad override {argument!r}: expected pred.KEY=VALUE, plan.KEY=VALUE, sched.KEY=VALUE or rows=...")
        overrides[group][name] = {"true": True, "false": False}.get(value, None)
        if overrides[group][name] is None:
            overrides[group][name] = float(value)
    return overrides, rows


def main() -> None:
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    track, n, name = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    over, rows = parse(sys.argv[4:])
    ref, vehicle = cached_reference(track), cached_vehicle()
    options = StudyOptions(guidance="game", w_default=10.0, episodes=STUDY_EPISODES)
    specs = [replace(s, schedule=replace(s.schedule, **over["sched"])) if s.schedule is not None and over["sched"] else s
             for s in study_specs(options) if rows is None or s.name in rows]
    scenarios = scenario_set(ref, vehicle, "random", options)[:n]
    seeds = episode_seeds(STUDY_EPISODES, 0)[:n]  # the study's seeds of these episodes
    sim = load_sim_config()
    sim = replace(sim, prediction=replace(sim.prediction, **over["pred"]))
    planner_file = None
    if over["plan"]:
        planner_file = Path("runs/trials") / f"{track}-{name}-planner.yaml"
        planner_file.parent.mkdir(parents=True, exist_ok=True)
        planner_file.write_text(yaml.safe_dump({"sampling_planner": {"ros__parameters": {"planner": over["plan"]}}}))
    context = EvalContext(track=track, model_path="models/game_model.pt", sim_config=sim,
                          planner_config_path=None if planner_file is None else str(planner_file))
    warm_caches(context, specs)
    out = {}
    for spec in specs:
        start = time.time()
        with get_context("fork").Pool(2) as pool:
            entries = pool.map(run_episode_job, [(i, scenarios[i], seeds[i], spec, context) for i in range(n)], chunksize=4)
        collided = [bool(e["metrics"]["ego_collided"]) for e in entries]
        dp = [e["metrics"]["delta_position"] for e in entries]
        kinds: Counter = Counter()
        at_fault = 0
        for entry in entries:
            classes = [classify_contact(ContactEvent.from_dict(c), ref, vehicle.length_m, vehicle.width_m) for c in entry["contacts"]]
            kinds.update(c.kind if c.mover is None else f"{c.kind}_by_{c.mover}" for c in classes)
            at_fault += any(c.at_fault for c in classes)
        out[spec.name] = {"collided": collided, "dp": dp, "at_fault_episodes": at_fault, "kinds": dict(kinds)}
        print(f"{track} {name} {spec.name}: collisions {sum(collided)}/{n}, at-fault {at_fault}, avg dP {np.mean(dp):+.3f}, "
              f"contacts {dict(kinds)}, {time.time() - start:.0f} s", flush=True)
    path = Path("runs/trials") / f"{track}-{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"overrides": over, "results": out}))


if __name__ == "__main__":
    main()
