"""The collisions decided at the start of the randomized set: for two cached rows of a study (the baseline and
the shipped default), how many collided episodes have their first ego contact within the first seconds
(eval.contacts.START_PHASE_S), how many of those are the same episodes in both rows, and what their starts
were like against the episodes with no contact in either row (docs/evaluation.md, "Start collisions").

For each episode the pair of cars with the ego in it (the car behind and the car ahead within 200 m) with the
shortest time to contact at the start speeds is taken: its time to contact (gap less a car length over the
closing speed), the braking that the car behind would need to come down to the speed of the car ahead
within that gap while the car ahead holds its speed, (v_behind - v_ahead)^2 / (2 (gap - car length)), the
braking that the car's gg limits leave the car behind at its start speed on the race line's curvature there,
and the lateral offset between the two. (Until 2026-12-24 the braking needed was (v_behind^2 - v_ahead^2) /
(2 (gap - car length)), which leaves out the car ahead's own travel while the car behind brakes, and so
came out several times too high: docs/evaluation.md, "Start collisions, measured again".)
Reads the cache files (ROW.json or an archived ROW.json.gz); runs no episode.

    .venv/bin/python scripts/start_collisions.py TRACK CACHE_DIR [STUDY] [BASELINE_ROW] [DEFAULT_ROW]

STUDY defaults to TRACK-random-n1000-d0, the rows to w0 and schedule; STUDY '.' reads the rows from CACHE_DIR
itself (an archived study's rows/ folder).
"""

import sys
from pathlib import Path

import numpy as np

from hybrid_planner_ros.eval.archive import read_row
from hybrid_planner_ros.eval.contacts import START_PHASE_S, classified_contacts, start_collisions
from hybrid_planner_ros.eval.studies import StudyOptions, scenario_set
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle, episode_seeds

LOOK_AHEAD_M = 200.0


def braking_left_mps2(v_mps: float, kappa_1pm: float, vehicle) -> float:
    """The braking the gg ellipse leaves at speed v on curvature kappa (the planner's check without its margin)."""
    lateral = min(abs(v_mps * v_mps * kappa_1pm) / vehicle.ay_max_mps2, 1.0)
    return -vehicle.ax_min_mps2 * float(np.sqrt(1.0 - lateral * lateral))


def tightest_pair(states, ref, vehicle) -> tuple[float, float, float, float] | None:
    """(time to contact [s], braking needed [m/s^2], braking the gg leaves [m/s^2], lateral offset [m]) of the
    ego's tightest pair at the start."""
    length_m, car_length_m = ref.length_m, vehicle.length_m
    best = None
    for behind in range(len(states)):
        for ahead in range(len(states)):
            if behind == ahead or 0 not in (behind, ahead):
                continue
            gap = wrap_gap(states[ahead].s_m - states[behind].s_m, length_m)
            if not 0.0 < gap < LOOK_AHEAD_M:
                continue
            closing = states[behind].s_dot_mps - states[ahead].s_dot_mps
            room = max(gap - car_length_m, 0.1)
            ttc = room / closing if closing > 0.0 else np.inf
            need = max(closing, 0.0) ** 2 / (2.0 * room)  # the car ahead travels on while the car behind brakes
            kappa = float(np.interp(np.mod(states[behind].s_m, ref.length_m), ref.s_m, ref.kappa_1pm))
            left = braking_left_mps2(states[behind].s_dot_mps, kappa, vehicle)
            lateral = abs(states[behind].d_m - states[ahead].d_m)
            if best is None or ttc < best[0]:
                best = (ttc, need, left, lateral)
    return best


def describe(label: str, values: list[tuple[float, float, float, float]]) -> str:
    a = np.array(values)
    finite = a[np.isfinite(a[:, 0]), 0]
    ttc = np.percentile(finite, [10, 50, 90]) if finite.size else [np.nan] * 3
    need, left = np.percentile(a[:, 1], [10, 50, 90]), np.percentile(a[:, 2], [10, 50, 90])
    beyond = int((a[:, 1] > a[:, 2]).sum())
    return (
        f"{label}: {len(a)} episodes; time to contact p10/p50/p90 {ttc[0]:.2f} / {ttc[1]:.2f} / {ttc[2]:.2f} s (finite in {finite.size}); "
        f"braking needed {need[0]:.1f} / {need[1]:.1f} / {need[2]:.1f} m/s^2; the gg leaves {left[0]:.1f} / {left[1]:.1f} / {left[2]:.1f}; "
        f"needed more than left in {beyond}; lateral offset median {np.median(a[:, 3]):.2f} m"
    )


def row_in(folder: Path, row: str) -> dict:
    """The cached ROW.json in ``folder``, else its archive ROW.json.gz."""
    plain = folder / f"{row}.json"
    return read_row(plain if plain.is_file() else folder / f"{row}.json.gz")


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    track, cache = sys.argv[1], Path(sys.argv[2])
    study = sys.argv[3] if len(sys.argv) > 3 else f"{track}-random-n1000-d0"
    rows = (sys.argv[4] if len(sys.argv) > 4 else "w0", sys.argv[5] if len(sys.argv) > 5 else "schedule")
    docs = {row: row_in(cache / study, row) for row in rows}
    n = len(docs[rows[0]]["episodes"])
    ref, vehicle = cached_reference(track), cached_vehicle()
    scenarios = scenario_set(ref, vehicle, "random", StudyOptions(guidance="game", w_default=10.0, episodes=n))
    seeds = [e["seed"] for e in docs[rows[0]]["episodes"]]
    if seeds != [int(s) for s in episode_seeds(n, 0)] or [e["scenario"] for e in docs[rows[0]]["episodes"]] != [s.name for s in scenarios]:
        sys.exit(f"{cache / study}: its episodes are not the randomized set of config/scenarios.yaml ({n} episodes)")
    contacts = {row: classified_contacts(doc, ref, vehicle.length_m, vehicle.width_m) for row, doc in docs.items()}
    collided = {row: {r["episode"] for r in rows_} for row, rows_ in contacts.items()}
    start = {row: start_collisions(rows_) for row, rows_ in contacts.items()}
    race = {row: collided[row] - start[row] for row in rows}
    both = start[rows[0]] & start[rows[1]]
    print(f"{track}, {n} episodes, rows {rows[0]} and {rows[1]} ({cache / study}); start: the first {START_PHASE_S:g} s")
    for row in rows:
        print(f"  {row}: {len(collided[row])} collisions, {len(start[row])} decided at the start, {len(race[row])} others")
    print(f"  decided at the start in both rows: {len(both)}; in one row only: {len(start[rows[0]] ^ start[rows[1]])}")
    quiet = set(range(n)) - collided[rows[0]] - collided[rows[1]]
    pairs = [tightest_pair(s.initial_states, ref, vehicle) for s in scenarios]
    for label, chosen in (("  decided at the start in both rows", both), ("  no contact in either row", quiet)):
        values = [p for k, p in enumerate(pairs) if k in chosen and p is not None]
        print(describe(label, values))


if __name__ == "__main__":
    main()
