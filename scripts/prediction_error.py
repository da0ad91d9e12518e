"""How well the prediction foresees what the cars do: episodes run with a log, then every car's state every
0.5 s predicted with each prediction setting and compared with where the car really was 1, 2 and 3 s later.

    .venv/bin/python scripts/prediction_error.py TRACK N [set=SEED] [row=schedule] [NAME:KEY=VALUE,KEY=VALUE ...]

Runs the first N episodes of the 1000-episode set drawn with SEED (default 2, so that neither the studies'
set 0 nor the screening's set 1 is looked at) for one row of the study (default schedule: the hybrid ego),
with the shipped settings. Each NAME:KEY=VALUE,... is a prediction setting laid over the shipped one
(config/opponent_prediction.yaml), e.g. hold2:track_hold_offset_m=2; "shipped" is always there. The states
the predictions start from are the logged ones; s_dot and d_dot are central differences of the log (the
simulator's own are from the pose, so they differ a little). Prints, per setting and horizon, the median
and 90th percentile of the lateral error |d_pred - d| [m] (race-line frame, the frame of the planner's
proximity cost) and of the longitudinal error |s_pred - s| [m] with its signed median (> 0: the car was
predicted further on than it got): for the ego's predictions of the others (all, and the ones it plans
against most closely: within 40 m ahead of it or 10 m behind), split by whether the car is off the race line
(|d| >= 2 m) and in the 2 s before an ego contact; and for the others' prediction of the ego (what a car
behind expects it to do), while the ego's IRP shifts it (|shift| > 0.5 m) and before its contacts. A diagnostic: nothing is decided on it.
"""

import sys
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from safety_trials import screening_setup  # noqa: E402

from hybrid_planner_ros.eval.runner import run_episode_job, warm_caches  # noqa: E402
from hybrid_planner_ros.laps import wrap_gap  # noqa: E402
from hybrid_planner_ros.prediction import predict_opponents  # noqa: E402
from hybrid_planner_ros.sim.config import load_sim_config  # noqa: E402
from hybrid_planner_ros.sim.runner import cached_reference  # noqa: E402

EVERY_S = 0.5
HORIZONS_S = (1.0, 2.0, 3.0)
NEAR_AHEAD_M, NEAR_BEHIND_M = 40.0, 10.0
OFF_LINE_M = 2.0
SHIFTING_M = 0.5  # the ego's IRP counts as shifting when its shift is above this
BEFORE_CONTACT_S = 2.0


def parse(arguments: list[str]) -> tuple[int, str, dict[str, dict]]:
    set_seed, row, settings = 2, "schedule", {"shipped": {}}
    for argument in arguments:
        if argument.startswith("set="):
            set_seed = int(argument[4:])
        elif argument.startswith("row="):
            row = argument[4:]
        else:
            name, _, pairs = argument.partition(":")
            values = {}
            for pair in pairs.split(","):
                key, _, value = pair.partition("=")
                values[key] = {"true": True, "false": False}.get(value, value)
                if isinstance(values[key], str):
                    try:
                        values[key] = float(value)
                    except ValueError:
                        pass
            settings[name] = values
    return set_seed, row, settings


def samples(entry: dict, ref, configs: dict, dt: float) -> list[dict]:
    """One record per (time, car, setting): the errors at each horizon and the situation."""
    log = entry["log"]
    t = np.asarray(log["t_s"])
    s, d, progress = (np.asarray(log[k]) for k in ("s_m", "d_m", "progress_m"))
    contacts = [c["t_s"] for c in entry["contacts"]]
    guidance = log.get("ego_guidance")
    shift_t = np.asarray(guidance["t_s"]) if guidance else np.zeros(0)
    shift = np.abs(np.asarray(guidance["irp_shift_m"])) if guidance else np.zeros(0)
    step = int(round(EVERY_S / dt))
    out = []
    for k in range(step, t.size, step):
        if k + 1 >= t.size:
            break
        s_dot = np.maximum((progress[k + 1] - progress[k - 1]) / (2 * dt), 0.0)
        d_dot = (d[k + 1] - d[k - 1]) / (2 * dt)
        gap_to_ego = progress[k] - progress[k, 0]
        before_contact = any(0.0 <= c - t[k] <= BEFORE_CONTACT_S for c in contacts)
        last = np.flatnonzero(shift_t <= t[k] + 1e-9)
        shifting = bool(last.size and shift[last[-1]] > SHIFTING_M)
        for name, config in configs.items():
            prediction = predict_opponents(ref, s[k], d[k], s_dot, config, d_dot)
            for horizon in HORIZONS_S:
                j = k + int(round(horizon / dt))
                if j >= t.size:
                    continue
                column = int(np.argmin(np.abs(prediction.t_s - horizon)))
                lateral = np.abs(prediction.d_m[:, column] - d[j])
                along = wrap_gap(prediction.s_m[:, column] - s[j], ref.length_m)  # > 0: predicted ahead of where it was
                for car in range(s.shape[1]):  # car 0: the ego, as the others predict it
                    near = -NEAR_BEHIND_M <= gap_to_ego[car] <= NEAR_AHEAD_M
                    if car == 0:  # a car behind plans against the ego within 40 m, one ahead within 10 m
                        near = bool(np.any((-gap_to_ego[1:] >= -NEAR_BEHIND_M) & (-gap_to_ego[1:] <= NEAR_AHEAD_M)))
                    out.append(
                        {
                            "setting": name,
                            "horizon": horizon,
                            "ego": car == 0,
                            "lateral": float(lateral[car]),
                            "along": float(along[car]),
                            "near": bool(near),
                            "off_line": bool(abs(d[k, car]) >= OFF_LINE_M),
                            "before_contact": before_contact,
                            "shifting": shifting,
                        }
                    )
    return out


def table(records: list[dict], settings: list[str]) -> None:
    subsets = {
        "others: all": lambda r: not r["ego"],
        "others: near": lambda r: not r["ego"] and r["near"],
        "others: near, off the line": lambda r: not r["ego"] and r["near"] and r["off_line"],
        "others: near, on the line": lambda r: not r["ego"] and r["near"] and not r["off_line"],
        "others: near, 2 s before an ego contact": lambda r: not r["ego"] and r["near"] and r["before_contact"],
        "the ego: near another car": lambda r: r["ego"] and r["near"],
        "the ego: near, its IRP shifted": lambda r: r["ego"] and r["near"] and r["shifting"],
        "the ego: near, 2 s before its contact": lambda r: r["ego"] and r["near"] and r["before_contact"],
    }
    header = " | ".join(f"{name}: lateral median / p90, along median / p90 / signed median [m]" for name in settings)
    print(f"| subset | horizon [s] | n | {header} |")
    print("|---|---|---|" + "---|" * len(settings))
    for label, keep in subsets.items():
        for horizon in HORIZONS_S:
            cells, n = [], 0
            for name in settings:
                chosen = [r for r in records if r["setting"] == name and r["horizon"] == horizon and keep(r)]
                n = len(chosen)
                if not chosen:
                    cells.append("-")
                    continue
                lateral = np.array([r["lateral"] for r in chosen])
                along = np.array([r["along"] for r in chosen])
                cells.append(
                    f"{np.median(lateral):.2f} / {np.percentile(lateral, 90):.2f}, "
                    f"{np.median(np.abs(along)):.2f} / {np.percentile(np.abs(along), 90):.2f} / {np.median(along):+.2f}"
                )
            print(f"| {label} | {horizon:.0f} | {n} | " + " | ".join(cells) + " |")


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    track, n = sys.argv[1], int(sys.argv[2])
    set_seed, row, settings = parse(sys.argv[3:])
    specs, scenarios, seeds, context = screening_setup(track, n, f"prediction-{row}", {"set": set_seed}, [row], record_log=True)
    warm_caches(context, specs)
    with get_context("fork").Pool(2) as pool:
        entries = pool.map(run_episode_job, [(i, scenarios[i], seeds[i], specs[0], context) for i in range(n)])
    ref = cached_reference(track)
    shipped = load_sim_config().prediction
    configs = {name: replace(shipped, **values) for name, values in settings.items()}
    records = [r for entry in entries for r in samples(entry, ref, configs, context.sim_config.dt_s)]
    collided = sum(bool(e["metrics"]["ego_collided"]) for e in entries)
    print(f"{track}, set {set_seed}, row {row}, {n} episodes ({collided} with an ego contact), predictions every {EVERY_S} s")
    table(records, list(configs))


if __name__ == "__main__":
    main()
