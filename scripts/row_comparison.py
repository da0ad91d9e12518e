"""Paired comparison of cached study rows on the same episodes (e.g. the default with another game model
against the shipped default and the baseline), per track and pooled over the tracks given.

    .venv/bin/python scripts/row_comparison.py OUT_JSON TRACK:LABEL=ROW.json[,LABEL=ROW.json...] [TRACK:...]

Each TRACK: group names its rows as LABEL=path of a cached row file (`hybrid-eval`'s cache,
<cache>/<track>-random-n<N>-d0/<row>.json) or of its archive (<row>.json.gz: `hybrid-eval study` writes them to
<out>/study/rows/, scripts/archive_rows.py any other row; eval/archive.py); every group has the same labels, and the first label is the
reference that the others are compared with. Prints a markdown table and writes OUT_JSON. Intervals: 95 %
paired bootstrap, 2000 resamples, seed 0, episodes resampled together (pooled: the episodes of every track
in one sample), as in the studies.
"""

import json
import sys
from pathlib import Path

from hybrid_planner_ros.eval.archive import RowFileError, read_row
from hybrid_planner_ros.eval.studies import paired_difference, row_figures as figures

RESAMPLES, SEED = 2000, 0


def read(path: str) -> dict:
    """The parsed row file (.json or .json.gz), or exit with why it is not one."""
    try:
        return read_row(path)
    except RowFileError as error:
        sys.exit(str(error))


def complete(document: dict, path: str) -> dict:
    """``document``, or exit if its row is not complete."""
    if not document.get("complete"):
        sys.exit(f"{path}: the row is not complete")
    return document


def load(path: str) -> dict:
    return complete(read(path), path)


def pooled(documents: list[dict]) -> dict:
    """Rows of several tracks as one, their episodes keyed by (track, index) so that pairing stays per track."""
    episodes = []
    for k, document in enumerate(documents):
        episodes += [{**e, "index": (k, e["index"])} for e in document["episodes"]]
    return {"episodes": episodes}


def compare(rows: dict[str, dict]) -> dict:
    labels = list(rows)
    reference = labels[0]
    out = {label: figures(document) for label, document in rows.items()}
    for label in labels[1:]:
        difference = paired_difference(rows[label], rows[reference], RESAMPLES, SEED)
        if difference is None:
            sys.exit(f"rows {label} and {reference} are not on the same episodes")
        out[f"{label}_vs_{reference}"] = difference
    return out


def main(load_row=load, compare_rows=compare, pool_rows=pooled, usage: str | None = __doc__) -> None:
    """The command (module doc); scripts/trials_comparison.py runs it on screening runs with its own three."""
    if len(sys.argv) < 3:
        sys.exit(usage)
    groups, labels = parse_groups(sys.argv[2:], load_row)
    result = {track: compare_rows(rows) for track, rows in groups.items()}
    if len(groups) > 1:
        result["pooled"] = compare_rows({label: pool_rows([rows[label] for rows in groups.values()]) for label in labels})
    Path(sys.argv[1]).write_text(json.dumps(result, indent=2) + "\n")
    print_table(result, labels)


def parse_groups(arguments: list[str], load_row) -> tuple[dict[str, dict], list[str]]:
    """({track: {label: load_row(path)}}, the labels) from TRACK:LABEL=PATH[,LABEL=PATH...] arguments; every
    track must have the same labels."""
    groups: dict[str, dict] = {}
    for argument in arguments:
        track, _, spec = argument.partition(":")
        groups[track] = {label: load_row(path) for label, _, path in (item.partition("=") for item in spec.split(","))}
    labels = [list(rows) for rows in groups.values()]
    if any(row != labels[0] for row in labels):
        sys.exit(f"every track needs the same labels, got {labels}")
    return groups, labels[0]


def print_table(result: dict, labels: list[str]) -> None:
    """The markdown table of ``result`` (per track, then pooled): each label's figures, then each against the first."""
    reference = labels[0]
    print(
        "| track | "
        + " | ".join(f"{label}: collisions / avg dP" for label in labels)
        + " | "
        + " | ".join(f"{label} - {reference}" for label in labels[1:])
        + " |"
    )
    print("|---" * (2 * len(labels)) + "|")
    for track, figures_ in result.items():
        cells = [f"{figures_[label]['collisions']} / {figures_[label]['avg_delta_p']:+.3f}" for label in labels]
        for label in labels[1:]:
            d = figures_[f"{label}_vs_{reference}"]
            low, high = d["collisions_diff_ci95"]
            p_low, p_high = d["avg_delta_p_diff_ci95"]
            cells.append(f"{d['collisions_diff']:+d} [{low:.0f}, {high:.0f}], dP {d['avg_delta_p_diff']:+.3f} [{p_low:+.3f}, {p_high:+.3f}]")
        print(f"| {track} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
