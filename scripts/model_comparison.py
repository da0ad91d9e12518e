"""The comparison of docs/training.md's ship rule: the shipped default with the multi-track model against the
same default with the Yas Marina model, on the same episodes, per track and pooled over the held-out tracks.

    .venv/bin/python scripts/model_comparison.py [CACHE] [OUT]

reads the rows that scripts/multi_track_study.sh cached (CACHE, default runs/eval-multi: yas/ and multi/, each
<track>-random[-n<N>-d0]/{w0,schedule}.json) and writes OUT/comparison.md and OUT/comparison.json (default
docs/results/multi_track). Intervals: 95 % paired bootstrap, 2000 resamples, seed 0, episodes resampled
together (pooled: the episodes of both held-out tracks in one sample).
"""

import json
import sys
from pathlib import Path

from hybrid_planner_ros.eval.studies import paired_difference, row_figures as figures

HELD_OUT = ("Catalunya", "Spielberg")
TRAINING = ("YasMarina", "Monza")
EPISODES = {"Catalunya": 300, "Spielberg": 300, "YasMarina": 200, "Monza": 200}
RESAMPLES, SEED = 2000, 0


def study_name(track: str) -> str:
    n = EPISODES[track]
    return f"{track}-random" if n == 200 else f"{track}-random-n{n}-d0"


def load(cache: Path, model: str, track: str, row: str) -> dict:
    path = cache / model / study_name(track) / f"{row}.json"
    document = json.loads(path.read_text())
    if not document.get("complete"):
        raise SystemExit(f"{path} is not complete: run scripts/multi_track_study.sh")
    return document


def pooled(documents: list[dict]) -> dict:
    return {"episodes": [e for d in documents for e in d["episodes"]]}


def compare(base: dict, yas: dict, multi: dict) -> dict:
    return {
        "baseline": figures(base),
        "yas_model": figures(yas),
        "multi_model": figures(multi),
        "yas_model_vs_baseline": paired_difference(yas, base, RESAMPLES, SEED),
        "multi_model_vs_baseline": paired_difference(multi, base, RESAMPLES, SEED),
        "multi_vs_yas_model": paired_difference(multi, yas, RESAMPLES, SEED),
    }


def interval(diff: dict, key: str, fmt: str) -> str:
    low, high = diff[f"{key}_ci95"]
    return f"{diff[key]:{fmt}} [{low:{fmt}}, {high:{fmt}}]"


def main(argv: list[str]) -> int:
    cache = Path(argv[0]) if argv else Path("runs/eval-multi")
    out = Path(argv[1]) if len(argv) > 1 else Path("docs/results/multi_track")
    rows = {}
    docs = {}
    for track in HELD_OUT + TRAINING:
        docs[track] = tuple(load(cache, model, track, row) for model, row in (("yas", "w0"), ("yas", "schedule"), ("multi", "schedule")))
        rows[track] = compare(*docs[track])
    rows["held-out, pooled"] = compare(*(pooled([docs[t][i] for t in HELD_OUT]) for i in range(3)))
    held = rows["held-out, pooled"]["multi_vs_yas_model"]
    ships = held["avg_delta_p_diff_ci95"][0] > 0 and not held["collisions_diff_ci95"][0] > 0
    command = "python scripts/model_comparison.py " + " ".join(argv)
    lines = [
        f"<!-- {command} (rows from scripts/multi_track_study.sh) -->",
        "# The multi-track model against the Yas Marina model (docs/training.md, the ship rule)",
        "",
        "Both columns of a model are the shipped default (the schedule at w_max = 10) with that game model; the",
        "baseline is w_strat = 0. Same episodes (the randomized set, seed 0) in every row of a track; paired",
        f"differences with 95 % bootstrap intervals ({RESAMPLES} resamples, seed {SEED}).",
        "",
        "| track | episodes | collisions: baseline / Yas / multi model | multi - Yas model | avg dP: baseline / Yas / multi | multi - Yas |",
        "|---|---|---|---|---|---|",
    ]
    for track, r in rows.items():
        d = r["multi_vs_yas_model"]
        c = "{} / {} / {}".format(*(r[k]["collisions"] for k in ("baseline", "yas_model", "multi_model")))
        p = "{:+.3f} / {:+.3f} / {:+.3f}".format(*(r[k]["avg_delta_p"] for k in ("baseline", "yas_model", "multi_model")))
        name = f"{track} (held out)" if track in HELD_OUT else track
        dc, dp = interval(d, "collisions_diff", "+.0f"), interval(d, "avg_delta_p_diff", "+.3f")
        lines.append(f"| {name} | {r['baseline']['episodes']} | {c} | {dc} | {p} | {dp} |")
    lines += [
        "",
        "| track | Yas model - baseline: collisions | avg dP | multi model - baseline: collisions | avg dP |",
        "|---|---|---|---|---|",
    ]
    for track, r in rows.items():
        y, m = r["yas_model_vs_baseline"], r["multi_model_vs_baseline"]
        lines.append(
            f"| {track} | {interval(y, 'collisions_diff', '+.0f')} | {interval(y, 'avg_delta_p_diff', '+.3f')} | "
            f"{interval(m, 'collisions_diff', '+.0f')} | {interval(m, 'avg_delta_p_diff', '+.3f')} |"
        )
    verdict = "ships: it replaces the Yas Marina model" if ships else "does not ship: the Yas Marina model stays"
    lines += ["", f"**Ship rule (pooled over the held-out tracks): the multi-track model {verdict}.**", ""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.md").write_text("\n".join(lines))
    (out / "comparison.json").write_text(json.dumps({"command": command, "rows": rows, "multi_model_ships": ships}, indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
