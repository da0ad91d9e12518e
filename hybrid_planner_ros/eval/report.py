"""The evaluation's outputs: markdown tables and results.json under the results folder.

Every table file starts with the command and seed that produced it. ``results.json`` is merged section by
section (a command rewrites only its own sections), so ``hybrid-eval scenarios`` and ``hybrid-eval
ablation`` can run apart; its schema (tested) is

    {"track", "episodes", "seed", "guidance", "bootstrap": {"resamples", "level", "seed"},
     "commands": {section: command},
     "ablation": [{"w_strat", "collisions", "collisions_ci95", "avg_delta_p", "avg_delta_p_ci95", ...}],
     "schedule": {...row...}, "extra_rows": [...], "paper_table_ii": [...],
     "random": {"baseline": row, "hybrid": row},
     "scenarios": {"T1": {config: outcome}, "T5": {...}},
     "runtime": {config: {"plan_ms", "irp_call_ms", "solve_ms", "cycle_ms", "iterations"}},
     "cost_scales": {...}, "wall_time_s": {...}}
"""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from hybrid_planner_ros.jsonfiles import write_json_atomic
from hybrid_planner_ros.eval.contacts import START_PHASE_S
from hybrid_planner_ros.eval.studies import outcome_text

REQUIRED_KEYS = ("episodes", "ablation", "scenarios")


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def merge_results(path: str | Path, sections: dict) -> dict:
    """Load ``path`` (if any, same track), update it with ``sections`` and write it back; returns it."""
    path = Path(path)
    document: dict = {}
    if path.is_file():
        try:
            document = json.loads(path.read_text())
        except ValueError:
            document = {}
    if document.get("track") not in (None, sections.get("track")):
        document = {}
    commands = {**document.get("commands", {}), **sections.pop("commands", {})}
    walls = {**document.get("wall_time_s", {}), **sections.pop("wall_time_s", {})}
    document.update(sections)
    document["commands"], document["wall_time_s"] = commands, walls
    document.setdefault("episodes", None)
    document.setdefault("ablation", [])
    document.setdefault("scenarios", {})
    write_json_atomic(path, document, indent=1)
    return document


def _header(title: str, command: str, seed: int, guidance: str) -> list[str]:
    return [f"# {title}", "", f"Produced by `{command}` (seed {seed}) on {utc_now()}. Guidance: {guidance}.", ""]


def _ci(ci: Sequence[float], digits: int) -> str:
    return f"[{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def ablation_markdown(rows: Sequence[dict], paper: Sequence[dict], command: str, seed: int, guidance: str, resamples: int) -> str:
    paper_by_w = {p["w_strat"]: p for p in paper}
    lines = _header("Ablation of w_strat (Table II) and the w_strat schedule", command, seed, guidance)
    lines += [
        f"Randomized set: {rows[0]['episodes'] if rows else 0} episodes, ego vs 2 baseline opponents, ego starting 1st/2nd/3rd. "
        f"Intervals: percentile bootstrap over episodes, {resamples} resamples, 95 %, seed {seed}.",
        "",
        "| configuration | collisions | 95 % CI | avg dP | 95 % CI | dP from 1st / 2nd / 3rd | overtakes / lost | ego progress [m] "
        "| mean p_vel | paper collisions / avg dP |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        by = r["dP_by_start_position"]
        by_s = " / ".join(f"{by[k]['mean_dP']:+.2f}" if k in by else "-" for k in ("1", "2", "3"))
        p = paper_by_w.get(r.get("w_strat")) if r.get("guidance") != "none" or r.get("w_strat") == 0 else None
        if r.get("config") in ("w0_theta_speed",):
            p = None
        paper_s = f"{p['collisions']} / {p['avg_delta_p']:.2f}" if p else "-"
        lines.append(
            f"| {r['label']} | {r['collisions']} | {_ci(r['collisions_ci95'], 0)} | {r['avg_delta_p']:+.3f} | "
            f"{_ci(r['avg_delta_p_ci95'], 3)} | {by_s} | {r['overtakes']} / {r['positions_lost']} | {r['mean_ego_progress_m']:.0f} | "
            f"{r.get('mean_p_vel', '-')} | {paper_s} |"
        )
    paired = [r for r in rows if r.get("vs_baseline")]
    if paired:
        lines += [
            "",
            "Against the baseline on the same episodes (paired bootstrap: the episodes are resampled together, "
            "so an interval that excludes 0 is a difference the episode mix does not explain):",
            "",
            "| configuration | collisions - baseline | 95 % CI | avg dP - baseline | 95 % CI |",
            "|---|---|---|---|---|",
        ]
        for r in paired:
            v = r["vs_baseline"]
            lines.append(
                f"| {r['label']} | {v['collisions_diff']:+d} | {_ci(v['collisions_diff_ci95'], 0)} | {v['avg_delta_p_diff']:+.3f} | "
                f"{_ci(v['avg_delta_p_diff_ci95'], 3)} |"
            )
    sched = [r for r in rows if r.get("schedule")]
    for r in sched:
        lines += [
            "",
            f"{r['label']}: mean w_strat {r['mean_w_strat']:g}, weight > 0 in {100 * r['w_active_frac']:.1f} % of the ego's "
            f"calls; parameters {r['schedule']}.",
        ]
    return "\n".join(lines) + "\n"


def random_markdown(rows: dict, command: str, seed: int, guidance: str) -> str:
    lines = _header("Randomized set: baseline vs hybrid", command, seed, guidance)
    lines += [
        "| ego | episodes | collisions (episodes with an ego collision) | ego collision events | avg dP | dP from 1st / 2nd / 3rd |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        by = r["dP_by_start_position"]
        by_s = " / ".join(f"{by[k]['mean_dP']:+.2f} ({by[k]['episodes']})" if k in by else "-" for k in ("1", "2", "3"))
        lines.append(
            f"| {name}: {r['label']} | {r['episodes']} | {r['collisions']} {_ci(r['collisions_ci95'], 0)} | "
            f"{r['ego_collision_events']} | {r['avg_delta_p']:+.3f} {_ci(r['avg_delta_p_ci95'], 3)} | {by_s} |"
        )
    return "\n".join(lines) + "\n"


def scenarios_markdown(outcomes: dict, labels: dict, command: str, seed: int, guidance: str) -> str:
    lines = _header("T1 and T5 defences", command, seed, guidance)
    lines += [
        "| scenario | ego | outcome | collision | start lead [m] | final lead [m] | min lead [m] | lead lost at [s] | min clearance [m] "
        "| ego progress [m] | mean p_vel |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scen, configs in outcomes.items():
        for name, o in configs.items():
            lines.append(
                f"| {scen} | {labels.get(name, name)} | {outcome_text(o)} | "
                f"{'yes (' + str(o['ego_collision_events']) + ')' if o['collision'] else 'no'} | {o['start_lead_m']:.1f} | "
                f"{o['final_lead_m']:.1f} | {o.get('min_lead_m', float('nan')):.1f} | "
                f"{o.get('lead_lost_at_s') if o.get('lead_lost_at_s') is not None else '-'} | "
                f"{o['min_clearance_m']:.2f} | {o['ego_progress_m']:.0f} | {o.get('mean_p_vel', '-')} |"
            )
    lines += ["", "Figures: `scenario_T1.png`, `scenario_T5.png` (unrolled track, time marks every 1 s, IRP of three instants)."]
    return "\n".join(lines) + "\n"


def runtime_markdown(runtime: dict, labels: dict, command: str, seed: int, guidance: str) -> str:
    lines = _header("Runtime over the evaluation runs", command, seed, guidance)
    lines += [
        "Wall time per call of the ego, time.perf_counter, 2 worker processes on the 2-core machine (one episode per core, so "
        "the numbers include contention). plan: `SamplingPlanner.plan` (1200 candidates, the whole cycle); solve: "
        "`GameIRP`'s theta ascent + IRP; IRP call: the provider call around it (features of the observation included); "
        "cycle: IRP call + plan.",
        "",
        "| configuration | quantity | calls | median [ms] | p95 [ms] | p99 [ms] | max [ms] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in runtime.items():
        for q in ("plan_ms", "solve_ms", "irp_call_ms", "cycle_ms"):
            if q in r and r[q]:
                v = r[q]
                lines.append(
                    f"| {labels.get(name, name)} | {q[:-3]} | {v['n']} | {v['median_ms']:.2f} | {v['p95_ms']:.2f} | "
                    f"{v['p99_ms']:.2f} | {v['max_ms']:.1f} |"
                )
    its = {n: r["iterations"] for n, r in runtime.items() if "iterations" in r}
    if its:
        lines += ["", "| configuration | ascent iterations mean | median | p95 | max | share <= 10 |", "|---|---|---|---|---|---|"]
        for n, it in its.items():
            lines.append(
                f"| {labels.get(n, n)} | {it['mean']:.2f} | {it['median']:.0f} | {it['p95']:.0f} | {it['max']} | {100 * it['frac_le_10']:.1f} % |"
            )
    lines += ["", "Histograms: `runtime.png`."]
    return "\n".join(lines) + "\n"


def cost_scales_markdown(scales: dict, command: str, seed: int, guidance: str) -> str:
    lines = _header("Scale of the planner's cost terms", command, seed, guidance)
    lines += [
        f"Over the first observation of {scales['states']} randomized episodes (ego with its guidance's IRP and p_vel). "
        "'chosen': the term for the candidate the baseline (w_strat = 0) picks; 'spread': 90th minus 10th percentile over "
        "the feasible candidates (what decides between them). Medians over the states.",
        "",
        "| term | weight | chosen | spread |",
        "|---|---|---|---|",
    ]
    for t, v in scales["terms"].items():
        w = scales["weights"].get(t, "-" if t != "J_strat" else "w_strat")
        lines.append(f"| {t} | {w} | {v['chosen_median']} | {v['spread_p90_p10_median']} |")
    lines += [
        "",
        f"J_perf spread / J_strat spread (the w_strat at which both decide equally): median {scales['w_strat_break_even_median']}.",
        "",
        "| w_strat | J_strat of the pick [m^2] | J_perf of the pick | J_perf given up | end speed [m/s] | end offset [m] |",
        "|---|---|---|---|---|---|",
    ]
    for w, p in scales["picks"].items():
        lines.append(f"| {w} | {p['J_strat_m2']} | {p['J_perf']} | {p['J_perf_given_up']} | {p['end_speed_mps']} | {p['end_offset_m']} |")
    return "\n".join(lines) + "\n"


def _af(cell: dict) -> str:
    return f"{cell['at_fault']} / {cell['not_at_fault']}"


def contacts_markdown(
    tallies: dict, labels: dict, guided: Sequence[str], command: str, seed: int, guidance: str, thresholds: dict, source: str = ""
) -> str:
    """Contacts by kind, fault and lap zone for every configuration (``eval.contacts.tally`` per config name);
    ``guided``: the configurations whose ego has an IRP (the IRP-shifting table); ``source``: where the runs are."""
    lines = _header("Contacts: who hit whom", command, seed, guidance)
    episodes = sorted({t["episodes"] for t in tallies.values()})
    lines += [
        f"Randomized set: {' / '.join(str(e) for e in episodes)} episodes per configuration"
        + (f" (the cached runs {source})" if source else "")
        + ". Every new ego contact "
        "(the events counted in ego_collision_events) is classified by `hybrid_planner_ros/eval/contacts.py`; the rules "
        'are in docs/evaluation.md, "Contacts: who hit whom". Thresholds: ' + ", ".join(f"{k} = {v:g}" for k, v in thresholds.items()) + ".",
        "",
        "Episodes and contacts (a collision is an episode with at least one ego contact; it is at fault if one of its contacts is):",
        "",
        "| configuration | episodes | collisions | with an at-fault contact | not at fault only | contacts | at fault | not at fault |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, t in tallies.items():
        lines.append(
            f"| {labels.get(name, name)} | {t['episodes']} | {t['episodes_with_contact']} | {t['episodes_at_fault']} | "
            f"{t['episodes_not_at_fault_only']} | {t['contacts']} | {t['at_fault']} | {t['not_at_fault']} |"
        )
    lines += [
        "",
        "Contacts by kind, at fault / not at fault (a rear-end is the car behind's, a lateral move the mover's):",
        "",
        "| configuration | rear-end by the ego | rear-ended | side | lateral move by the ego | lateral move by the other car |",
        "|---|---|---|---|---|---|",
    ]
    for name, t in tallies.items():
        k, m = t["by_kind"], t["lateral_move_by"]
        lines.append(
            f"| {labels.get(name, name)} | {_af(k['rear_end_by_ego'])} | {_af(k['rear_ended'])} | {_af(k['side'])} | {m['ego']} | {m['other']} |"
        )
    lines += [
        "",
        "Where on the lap (the ego's position), at fault / not at fault:",
        "",
        "| configuration | braking | corner | straight |",
        "|---|---|---|---|",
    ]
    for name, t in tallies.items():
        z = t["by_zone"]
        lines.append(f"| {labels.get(name, name)} | {_af(z['braking'])} | {_af(z['corner'])} | {_af(z['straight'])} |")
    lines += [
        "",
        f"When in the episode, at fault / not at fault (start: within the first {START_PHASE_S:g} s; "
        "collisions decided at the start: the episode's first contact is a start contact):",
        "",
        "| configuration | start contacts | race contacts | collisions decided at the start | the other collisions |",
        "|---|---|---|---|---|",
    ]
    for name, t in tallies.items():
        ph = t["by_phase"]
        rest = t["episodes_with_contact"] - t["episodes_start"]
        lines.append(f"| {labels.get(name, name)} | {_af(ph['start'])} | {_af(ph['race'])} | {t['episodes_start']} | {rest} |")
    guided_tallies = {n: t for n, t in tallies.items() if n in set(guided)}
    if guided_tallies:
        lines += [
            "",
            "Contacts with the ego's IRP shifting (the planner weighed an IRP off the race line at the last replan), "
            "at fault / not at fault (baseline: no IRP):",
            "",
            "| configuration | with the IRP shifting | without |",
            "|---|---|---|",
        ]
        for name, t in guided_tallies.items():
            s = t["irp_shifting"]
            rest = {"at_fault": t["at_fault"] - s["at_fault"], "not_at_fault": t["not_at_fault"] - s["not_at_fault"]}
            lines.append(f"| {labels.get(name, name)} | {_af(s)} | {_af(rest)} |")
    lines += [
        "",
        "The same contacts with the lateral moves measured against the track instead of the race line (rule 2 in the "
        "track frame; where the race line sweeps across the track, the car following it is the one that moves):",
        "",
        "| configuration | collisions with an at-fault contact | at-fault contacts | lateral move by the ego | lateral move by the other car |",
        "|---|---|---|---|---|",
    ]
    for name, t in tallies.items():
        f = t["track_frame"]
        lines.append(
            f"| {labels.get(name, name)} | {f['episodes_at_fault']} | {f['at_fault']} | {f['lateral_move_by']['ego']} | "
            f"{f['lateral_move_by']['other']} |"
        )
    lines += ["", "Figure: `contacts.png` (each contact at the ego's position on the track: colour = fault, marker = kind)."]
    return "\n".join(lines) + "\n"


def study_markdown(rows: dict, decision: dict, labels: dict, command: str, seed: int, guidance: str, resamples: int) -> str:
    """The pre-registered study (docs/evaluation.md, "The 1000-episode study"): both rows and the decision."""
    lines = _header("The pre-registered study: the shipped default against the baseline", command, seed, guidance)
    lines += [
        "| ego | episodes | collisions (episodes with an ego contact) | at-fault collisions | ego contacts | avg dP | overtakes / positions lost |",
        "|---|---|---|---|---|---|---|",
    ]
    faults = {"w0": decision["at_fault_collisions"]["baseline"], "schedule": decision["at_fault_collisions"]["default"]}
    for name, r in rows.items():
        lines.append(
            f"| {labels.get(name, name)} | {r['episodes']} | {r['collisions']} {_ci(r['collisions_ci95'], 0)} | {faults[name]} | "
            f"{r['ego_collision_events']} | {r['avg_delta_p']:+.3f} {_ci(r['avg_delta_p_ci95'], 3)} | "
            f"{r['overtakes']} / {r['positions_lost']} |"
        )
    d = decision
    af = d["at_fault_collisions"]
    change = "" if d["collisions_change_pct"] is None else f" ({d['collisions_change_pct']:+.1f} %)"
    lines += [
        "",
        f"Paired differences, shipped default minus baseline, on the same episodes (95 % paired bootstrap, {resamples} resamples):",
        "",
        "| quantity | difference | 95 % CI | verdict (pre-registered rule) |",
        "|---|---|---|---|",
        f"| collisions | {d['collisions_diff']:+d}{change} | {_ci(d['collisions_diff_ci95'], 0)} | "
        f"{'fewer (CI below 0)' if d['fewer_collisions'] else 'not fewer (CI reaches 0 or above)'} |",
        f"| at-fault collisions | {af['diff']:+d} | {_ci(af['diff_ci95'], 0)} | "
        f"{'fewer (CI below 0)' if d['fewer_at_fault_collisions'] else 'not fewer (CI reaches 0 or above)'} |",
        f"| avg dP | {d['avg_delta_p_diff']:+.3f} | {_ci(d['avg_delta_p_diff_ci95'], 3)} | "
        f"{'higher (CI above 0)' if d['higher_avg_delta_p'] else 'not higher (CI reaches 0 or below)'} |",
    ]
    start, race = d["start_collisions"], d["race_collisions"]
    lines += [
        "",
        f"Descriptive (no verdict): collisions decided at the start (the first contact within the first {START_PHASE_S:g} s): "
        f"baseline {start['baseline']}, shipped default {start['default']}, in both rows {start['both']}; "
        f"the other collisions: {race['baseline']} -> {race['default']}, {race['diff']:+d} {_ci(race['diff_ci95'], 0)}.",
        "",
        "Who hit whom for both rows: `contacts.md`, `contacts.png` in this folder.",
    ]
    return "\n".join(lines) + "\n"
