"""The screening table of docs/evaluation.md from runs/trials/*.json (scripts/safety_trials.py's output):
one line per run and row, with the paired difference to a baseline run on the same episodes.

    .venv/bin/python scripts/screening_table.py TRACK SET BASELINE_RUN [RUN ...] [vs=REFERENCE_RUN]

BASELINE_RUN names the run whose w0 row the schedule rows are compared with (e.g. default; a run without a w0
row leaves that column empty); a run with its own w0 row (settings for every car) is also compared with that row. The 95 % interval is a paired
bootstrap over the episodes (2000 resamples, seed 0), as in the studies. avg dP is split into the episodes
without an ego collision ("clean") and those with one: in the evaluation a contact costs no speed, so a
place gained through one counts as much as a clean pass.

vs=REFERENCE_RUN adds the paired differences (collisions, avg dP) of each run's rows to the same row of
REFERENCE_RUN, e.g. a setting or a model against the shipped default on the same episodes;
vs=REFERENCE_RUN:ROW compares every row with that one row of it instead (e.g. a row that takes the default
apart against the default's `schedule` row).
"""

import json
import sys
from pathlib import Path

import numpy as np


def load(track: str, name: str, set_seed: int) -> dict:
    suffix = "" if set_seed == 0 else f"-set{set_seed}"  # set 0: the study's set
    return json.loads((Path("runs/trials") / f"{track}-{name}{suffix}.json").read_text())["results"]


def paired(a: list[bool], b: list[bool]) -> str:
    diff = np.asarray(a, dtype=int) - np.asarray(b, dtype=int)
    draws = np.random.default_rng(0).integers(0, diff.size, (2000, diff.size))
    low, high = np.percentile(diff[draws].sum(axis=1), [2.5, 97.5])
    return f"{int(diff.sum()):+d} [{low:.0f}, {high:.0f}]"


def paired_mean(a: list[float], b: list[float]) -> str:
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    draws = np.random.default_rng(0).integers(0, diff.size, (2000, diff.size))
    low, high = np.percentile(diff[draws].mean(axis=1), [2.5, 97.5])
    return f"{diff.mean():+.3f} [{low:+.3f}, {high:+.3f}]"


def main() -> None:
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    arguments = [a for a in sys.argv[1:] if not a.startswith("vs=")]
    references = [a.removeprefix("vs=") for a in sys.argv[1:] if a.startswith("vs=")]
    track, set_seed, base_name, names = arguments[0], int(arguments[1]), arguments[2], arguments[2:]
    base = load(track, base_name, set_seed).get("w0")  # None: a run of the default's row only, no baseline column
    reference_name, _, reference_row = references[-1].partition(":") if references else ("", "", "")
    reference = load(track, reference_name, set_seed) if references else None
    if reference is not None and reference_row and reference_row not in reference:
        sys.exit(f"{reference_name} has no row {reference_row!r} (rows: {', '.join(reference)})")
    versus = f" collisions vs {references[-1]} | avg dP vs {references[-1]} |" if references else ""
    print(
        "| run | row | collisions | vs the published baseline | vs the run's own baseline | at fault (race-line / track frame) "
        f"| avg dP | dP clean / with a collision |{versus}"
    )
    print("|---|---|---|---|---|---|---|---|" + ("---|---|" if references else ""))
    for name in names:
        results = load(track, name, set_seed)
        own = results.get("w0")
        for row, r in results.items():
            versus_own = paired(r["collided"], own["collided"]) if own is not None and row != "w0" else ""
            versus_base = "" if base is None else paired(r["collided"], base["collided"])
            track_fault = r.get("at_fault_episodes_track_frame")
            fault = f"{r['at_fault_episodes']} / {'-' if track_fault is None else track_fault}"
            collided, dp = np.asarray(r["collided"], dtype=bool), np.asarray(r["dp"], dtype=float)
            split = f"{dp[~collided].mean():+.3f} / {dp[collided].mean() if collided.any() else 0.0:+.3f}"
            against = ""
            compared = reference_row or row
            if reference is not None and compared in reference:
                against = f" {paired(r['collided'], reference[compared]['collided'])} | {paired_mean(r['dp'], reference[compared]['dp'])} |"
            elif reference is not None:
                against = "  |  |"
            print(f"| {name} | {row} | {sum(r['collided'])} | {versus_base} | {versus_own} | {fault} | {np.mean(r['dp']):+.3f} | {split} |{against}")


if __name__ == "__main__":
    main()
