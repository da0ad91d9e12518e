"""Screening runs for the safety changes (docs/evaluation.md, "Making it safer"): the first N episodes of the
1000-episode randomized set, seed 0, for the study's rows (w0 = baseline, schedule = the hybrid default),
with settings laid over the shipped ones. Not a study: no decision is taken on these; they pick what the
pre-registered 1000-episode study then tests.

    .venv/bin/python scripts/safety_trials.py TRACK N NAME [GROUP.KEY=VALUE ...] [rows=w0,schedule] [set=SEED] [model=PATH]

rows: the study's w0 and schedule (the default), or rows that take the default apart: schedule_path_only (the
schedule's IRP with the baseline's p_vel) and w0_theta_speed (no IRP, p_vel = theta*).

model=PATH runs the hybrid rows with another game model file (default models/game_model.pt).

set=SEED draws the 1000-episode set (scenarios and episode seeds) from another seed than the study's 0, so
that screening does not look at the episodes a later study decides on.

GROUP is pred (config/opponent_prediction.yaml's prediction, for every car, over each car's shipped one), opp
(the prediction the simulated opponents plan against, SimConfig.opponents_prediction: their shipped prediction
with these keys laid over it, while pred then applies to the ego alone), plan (sampling_planner's planner: the ego's, and the
opponents' and the baseline row's under config/sim.yaml's opponent_planner_* keys), ego (the ego's planner
alone, over plan; not the baseline row's), sched (its schedule)
irp (irp_inference's IRP construction) or sim (the core simulator's SimConfig, e.g. sim.collision_mode=data_generation:
contacts slow the cars involved, as in the game data, instead of only being counted).
Prints one line per row (collisions, at-fault collisions, avg dP, contacts by kind) and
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
from hybrid_planner_ros.eval.studies import StudyOptions, ablation_specs, scenario_set, specs_by_name, study_specs
from hybrid_planner_ros.sim.config import load_sim_config
from hybrid_planner_ros.sim.scenarios import load_scenario_settings, randomized_scenarios
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle, episode_seeds

STUDY_EPISODES = 1000  # the pre-registered study's set; the first N of it are run


def parse(arguments: list[str]) -> tuple[dict, list[str] | None]:
    overrides: dict = {"pred": {}, "opp": {}, "plan": {}, "ego": {}, "sched": {}, "irp": {}, "sim": {}}
    rows = None
    for argument in arguments:
        key, _, value = argument.partition("=")
        if key == "rows":
            rows = value.split(",")
            continue
        if key == "set":
            overrides["set"] = int(value)
            continue
        if key == "model":
            if not Path(value).is_file():
                sys.exit(f"model={value}: no such game model file")
            overrides["model"] = value
            continue
        group, _, name = key.partition(".")
        if group not in overrides or not name or not value:
            sys.exit(f"bad override {argument!r}: expected GROUP.KEY=VALUE (pred, opp, plan, ego, sched, irp, sim) or rows=...")
        overrides[group][name] = {"true": True, "false": False}.get(value, None)
        if overrides[group][name] is None:
            try:
                overrides[group][name] = float(value)
            except ValueError:
                overrides[group][name] = value  # a choice, e.g. pred.lateral_bounds=track
    return overrides, rows


def screening_specs(options: StudyOptions) -> list:
    """The study's rows, then the two that take its default apart: its path alone and its speed alone."""
    specs = specs_by_name(ablation_specs(options))
    return [*study_specs(options), specs["schedule_path_only"], specs["w0_theta_speed"]]


def screening_setup(track: str, n: int, name: str, over: dict, rows: list[str] | None, record_log: bool = False):
    """(specs, scenarios, seeds, context) of a screening run: the first n episodes of the set ``over['set']``
    with the overrides laid over the shipped settings (also used by scripts/trace_divergence.py)."""
    over = {**over, **{g: dict(over.get(g, {})) for g in ("pred", "opp", "plan", "ego", "sched", "irp", "sim")}}
    ref, vehicle = cached_reference(track), cached_vehicle()
    options = StudyOptions(guidance="game", w_default=10.0, episodes=STUDY_EPISODES)
    specs = [
        replace(s, schedule=replace(s.schedule, **over["sched"])) if s.schedule is not None and over["sched"] else s
        for s in screening_specs(options)
        if rows is None or s.name in rows
    ]
    unknown = set(rows or ()) - {s.name for s in specs}
    if unknown:
        sys.exit(f"unknown rows {sorted(unknown)}: expected some of {[s.name for s in screening_specs(options)]}")
    set_seed = over.get("set", 0)
    if set_seed == 0:  # the study's own set
        scenarios = scenario_set(ref, vehicle, "random", options)[:n]
    else:
        random_settings = replace(load_scenario_settings().random, n_episodes=STUDY_EPISODES, seed=set_seed)
        scenarios = randomized_scenarios(ref, vehicle, random_settings)[:n]
    seeds = episode_seeds(STUDY_EPISODES, set_seed)[:n]  # the set's seeds of these episodes
    sim = load_sim_config()
    theirs = sim.opponents_prediction or sim.prediction
    if over["opp"]:  # the opponents' shipped prediction with these keys; pred is the ego's alone
        opponents = replace(theirs, **over["opp"])
    else:  # pred for every car, over each one's shipped prediction
        opponents = replace(theirs, **over["pred"]) if sim.opponents_prediction is not None else None
    sim = replace(sim, prediction=replace(sim.prediction, **over["pred"]), opponents_prediction=opponents, **over["sim"])
    planner_file = None
    if over["plan"]:
        planner_file = Path("runs/trials") / f"{track}-{name}-planner.yaml"
        planner_file.parent.mkdir(parents=True, exist_ok=True)
        planner_file.write_text(yaml.safe_dump({"sampling_planner": {"ros__parameters": {"planner": over["plan"]}}}))
    ego_planner_file = None
    if over["ego"]:  # the ego's planner: every car's overrides (plan.) with these laid over them
        ego_planner_file = Path("runs/trials") / f"{track}-{name}-ego-planner.yaml"
        ego_planner_file.parent.mkdir(parents=True, exist_ok=True)
        section = {"planner": {**over["plan"], **over["ego"]}}
        ego_planner_file.write_text(yaml.safe_dump({"sampling_planner": {"ros__parameters": section}}))
    irp_file = None
    if over["irp"]:
        irp_file = Path("runs/trials") / f"{track}-{name}-irp.yaml"
        irp_file.parent.mkdir(parents=True, exist_ok=True)
        irp_file.write_text(yaml.safe_dump({"irp_inference": {"ros__parameters": {"irp": over["irp"]}}}))
    context = EvalContext(
        track=track,
        model_path=over.get("model", "models/game_model.pt"),
        sim_config=sim,
        record_log=record_log,
        planner_config_path=None if planner_file is None else str(planner_file),
        irp_config_path=None if irp_file is None else str(irp_file),
        ego_planner_config_path=None if ego_planner_file is None else str(ego_planner_file),
    )
    return specs, scenarios, seeds, context


def main() -> None:
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    track, n, name = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    over, rows = parse(sys.argv[4:])
    ref, vehicle = cached_reference(track), cached_vehicle()
    specs, scenarios, seeds, context = screening_setup(track, n, name, over, rows)
    set_seed = over.pop("set", 0)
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
        contacts = []  # per episode: (s of the ego [m], kind, kind in the track frame) of each contact
        track_kinds: Counter = Counter()
        track_at_fault = 0
        for entry in entries:
            events = [ContactEvent.from_dict(c) for c in entry["contacts"]]
            classes = [classify_contact(e, ref, vehicle.length_m, vehicle.width_m) for e in events]
            in_track = [classify_contact(e, ref, vehicle.length_m, vehicle.width_m, frame="track") for e in events]
            labels = [c.kind if c.mover is None else f"{c.kind}_by_{c.mover}" for c in classes]
            track_labels = [c.kind if c.mover is None else f"{c.kind}_by_{c.mover}" for c in in_track]
            kinds.update(labels)
            track_kinds.update(track_labels)
            at_fault += any(c.at_fault for c in classes)
            track_at_fault += any(c.at_fault for c in in_track)
            contacts.append([(round(e.ego_s_m, 1), a, b) for e, a, b in zip(events, labels, track_labels)])
        out[spec.name] = {
            "collided": collided,
            "dp": dp,
            "at_fault_episodes": at_fault,
            "kinds": dict(kinds),
            "contacts": contacts,
            "at_fault_episodes_track_frame": track_at_fault,
            "kinds_track_frame": dict(track_kinds),
        }
        print(
            f"{track} {name} {spec.name}: collisions {sum(collided)}/{n}, at-fault {at_fault}, avg dP {np.mean(dp):+.3f}, "
            f"contacts {dict(kinds)}; track frame: at-fault {track_at_fault}, {dict(track_kinds)}; {time.time() - start:.0f} s",
            flush=True,
        )
    path = Path("runs/trials") / f"{track}-{name}{'' if set_seed == 0 else f'-set{set_seed}'}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"overrides": over, "set": set_seed, "results": out}))


if __name__ == "__main__":
    main()
