"""Paired comparison of screening runs (scripts/safety_trials.py's runs/trials/*.json, or their .json.gz copies
kept in docs/results/) on the same episodes, per track and pooled over the tracks given: the eighth study's
table (docs/evaluation.md).

    .venv/bin/python scripts/trials_comparison.py OUT_JSON TRACK:LABEL=PATH#ROW[,LABEL=PATH#ROW...] [TRACK:...]

PATH#ROW names one row (w0, schedule, ...) of a trials file; a study's row file (a runs/eval cache document or
its archived copy, docs/results/study_*/TRACK/study/rows/ROW.json.gz) is given as PATH alone, or with any #ROW.
Every group has the same labels; the first label is the reference the others are compared with. Intervals: 95 %
paired bootstrap (eval.stats.bootstrap_ci, 2000 resamples, seed 0), episodes resampled together, pooled over every
track's episodes in one sample, as in the studies. Prints a markdown table and writes OUT_JSON.
"""

import sys

import numpy as np

from hybrid_planner_ros.eval.stats import bootstrap_ci
from row_comparison import complete, main, read  # scripts/, the directory this script runs from

RESAMPLES, SEED = 2000, 0


def load(spec: str) -> dict:
    path, _, row = spec.partition("#")
    document = read(path)  # a trials file or a study's row file, .json or .json.gz
    if "episodes" in document:  # a study's row (runs/eval cache or its archived copy): the row is the file
        episodes = sorted(complete(document, path)["episodes"], key=lambda e: e["index"])
        return {
            "collided": np.asarray([e["metrics"]["ego_collided"] for e in episodes], dtype=float),
            "dp": np.asarray([e["metrics"]["delta_position"] for e in episodes], dtype=float),
        }
    results = document["results"]
    if row not in results:
        sys.exit(f"{path} has no row {row!r} (rows: {', '.join(results)})")
    return {"collided": np.asarray(results[row]["collided"], dtype=float), "dp": np.asarray(results[row]["dp"], dtype=float)}


def difference(mine: dict, reference: dict) -> dict:
    if mine["collided"].size != reference["collided"].size:
        sys.exit("rows of different lengths are not on the same episodes")
    collided, dp = mine["collided"] - reference["collided"], mine["dp"] - reference["dp"]
    return {
        "collisions_diff": int(collided.sum()),
        "collisions_diff_ci95": [round(v) for v in bootstrap_ci(collided, "sum", RESAMPLES, 0.95, SEED)],
        "avg_delta_p_diff": round(float(dp.mean()), 4),
        "avg_delta_p_diff_ci95": [round(v, 4) for v in bootstrap_ci(dp, "mean", RESAMPLES, 0.95, SEED)],
    }


def compare(rows: dict[str, dict]) -> dict:
    labels = list(rows)
    out: dict = {
        label: {"episodes": int(r["collided"].size), "collisions": int(r["collided"].sum()), "avg_delta_p": round(float(r["dp"].mean()), 4)}
        for label, r in rows.items()
    }
    for label in labels[1:]:
        out[f"{label}_vs_{labels[0]}"] = difference(rows[label], rows[labels[0]])
    return out


def pooled(rows: list[dict]) -> dict:
    """Rows of several tracks as one sample, each episode keeping its own pair."""
    return {k: np.concatenate([r[k] for r in rows]) for k in ("collided", "dp")}


if __name__ == "__main__":
    main(load, compare, pooled, __doc__)
