"""The studies of the evaluation: which configurations run on which episodes, and their summaries.

* scenarios: T1 and T5 (config/scenarios.yaml), the baseline ego (the opponents' planner) vs the hybrid ego (guidance, w_strat =
  ``w_default``, p_vel = theta*.p_vel), the hybrid with the scenario's p_vel (IRP only) and the hybrid with
  the schedule (the shipped default), with the state log and the IRP every second.
* random / ablation: the first ``episodes`` of the randomized set (200, seed in config/scenarios.yaml),
  ego vs 2 baseline opponents; w_strat in ``PAPER_WEIGHTS`` (0 = the baseline: no guidance, the
  opponents' planner settings, i.e. the published planner) and in
  ``SCALE_WEIGHTS`` (where J_strat and the velocity term are of one size on our cost scale), the w_strat
  schedule at w_max = ``w_default``, and extra rows that explain the result (the strategy's speed without
  its path, the schedule at the paper's w_max, w_strat = 0 with the ego's own planner settings). ``random`` is the w_strat = 0 and w_default rows.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, Sequence

import numpy as np

from hybrid_planner_ros.eval.contacts import start_collisions
from hybrid_planner_ros.eval.runner import EvalSpec, metrics_from_entry
from hybrid_planner_ros.planning.schedule import load_schedule
from hybrid_planner_ros.eval.stats import bootstrap_ci, percentiles_ms
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.sim.metrics import summarize
from hybrid_planner_ros.sim.scenarios import Scenario, load_scenario_settings, randomized_scenarios, t1_defence, t5_defence

PAPER_WEIGHTS = (0.0, 1e2, 1e4, 1e6, 1e8)
SCALE_WEIGHTS = (1.0, 10.0)  # the weights where J_strat and the velocity term are of one size (docs/planner.md, Scale)
PAPER_SCALE_W_MAX = 1e4  # the paper's hybrid weight, as the extra schedule row's w_max
PAPER_TABLE_II = {0.0: (14, 0.54), 1e2: (11, 0.56), 1e4: (6, 0.61), 1e6: (9, 0.48), 1e8: (21, 0.32)}


def weight_name(w: float) -> str:
    """'w0', 'w1e2', 'w1e4', 'w10', ... (a cache file stem)."""
    if w == 0:
        return "w0"
    exponent = int(round(np.log10(w)))
    if np.isclose(w, 10.0**exponent) and exponent >= 2:
        return f"w1e{exponent}"
    return f"w{w:g}"


@dataclass(frozen=True)
class StudyOptions:
    """Settings shared by the study builders: guidance kind ('game' | 'fixed'), the hybrid's w_strat (and the
    schedule's peak), the episodes of the randomized set (first n of the set) and an optional duration
    override [s] (0: none). The command line fills w_default from config/sampling_planner.yaml."""

    guidance: str
    w_default: float
    episodes: int = 200
    duration_s: float = 0.0
    extras: bool = True


def scenario_specs(opts: StudyOptions) -> list[EvalSpec]:
    w = opts.w_default
    return [
        EvalSpec("baseline", 0.0, "none", label="baseline (w_strat = 0)", baseline_planner=True),
        EvalSpec("hybrid", w, opts.guidance, label=f"hybrid (w_strat = {w:g}, p_vel = theta*)"),
        EvalSpec("hybrid_irp_only", w, opts.guidance, strategy_speed=False, label=f"hybrid, IRP only (w_strat = {w:g}, scenario p_vel)"),
        EvalSpec(
            "hybrid_schedule", w, opts.guidance, schedule=load_schedule(), label=f"hybrid with the schedule (w_max = {w:g}; the shipped default)"
        ),
    ]


def ablation_specs(opts: StudyOptions) -> list[EvalSpec]:
    """The baseline and w_default first, then the other paper weights, the scale weights and the schedule (the
    rows ``all`` runs), then the extra rows (run with --extras)."""
    g = opts.guidance
    weights = list(dict.fromkeys((0.0, opts.w_default, *PAPER_WEIGHTS, *SCALE_WEIGHTS)))
    specs = [EvalSpec(weight_name(w), w, "none" if w == 0 else g, label=_weight_label(w), baseline_planner=w == 0) for w in weights]
    default = EvalSpec("schedule", opts.w_default, g, schedule=load_schedule(), label=f"schedule (w_max = {opts.w_default:g})")
    specs.append(default)
    if opts.extras:
        specs.append(EvalSpec("w0_theta_speed", 0.0, g, label="w_strat = 0 with p_vel = theta* (extra)", extra=True))
        specs.append(EvalSpec("w0_own_planner", 0.0, "none", label="w_strat = 0 with the ego's own planner settings (extra)", extra=True))
        # The default's path without its speed part: the fifth study's candidate (docs/evaluation.md).
        path_only_label = f"{default.label} with the baseline's p_vel (extra)"
        specs.append(replace(default, name="schedule_path_only", strategy_speed=False, label=path_only_label, extra=True))
        if opts.w_default != PAPER_SCALE_W_MAX:
            specs.append(
                EvalSpec(
                    f"schedule_{weight_name(PAPER_SCALE_W_MAX)}",
                    PAPER_SCALE_W_MAX,
                    g,
                    schedule=load_schedule(),
                    label=f"schedule (w_max = {PAPER_SCALE_W_MAX:g}, extra)",
                    extra=True,
                )
            )
    return specs


def _weight_label(w: float) -> str:
    if w == 0:
        return "baseline"
    return f"w_strat = {w:g}" + ("" if w in PAPER_WEIGHTS else " (our scale)")


def random_specs(opts: StudyOptions) -> list[EvalSpec]:
    specs = {s.name: s for s in ablation_specs(opts)}
    return [specs["w0"], specs[weight_name(opts.w_default)]]


STUDY_CONFIGS = ("w0", "schedule")  # the pre-registered comparison (docs/evaluation.md, "The 1000-episode study")


def study_specs(opts: StudyOptions) -> list[EvalSpec]:
    """The baseline and the shipped default (the schedule at w_max = w_default), the study's two rows."""
    specs = {s.name: s for s in ablation_specs(opts)}
    return [specs[name] for name in STUDY_CONFIGS]


def study_decision(
    baseline: dict, default: dict, baseline_contacts: Sequence[dict], default_contacts: Sequence[dict], resamples: int, seed: int
) -> dict:
    """The pre-registered decision on two configuration documents over the same episodes and their classified
    contacts (eval.contacts.classified_contacts): the paired differences default - baseline of collisions
    (episodes with an ego contact), at-fault collisions (episodes with an at-fault ego contact) and average dP,
    each with its paired 95 % bootstrap interval, and the verdicts: fewer (at-fault) collisions iff the
    interval lies below 0, higher dP iff it lies above 0."""
    paired = paired_difference(default, baseline, resamples, seed)
    if paired is None:
        raise ValueError("the two configurations were not run on the same episodes")
    n = len(baseline["episodes"])

    def at_fault(rows: Sequence[dict]) -> np.ndarray:
        flags = np.zeros(n)
        for r in rows:
            if r["at_fault"]:
                flags[r["episode"]] = 1.0
        return flags

    def decided_at_start(rows: Sequence[dict]) -> np.ndarray:
        flags = np.zeros(n)
        flags[sorted(start_collisions(rows))] = 1.0
        return flags

    f1, f0 = at_fault(default_contacts), at_fault(baseline_contacts)
    s1, s0 = decided_at_start(default_contacts), decided_at_start(baseline_contacts)
    c1 = np.array([float(e["metrics"]["ego_collided"]) for e in default["episodes"]])
    c0 = np.array([float(e["metrics"]["ego_collided"]) for e in baseline["episodes"]])
    r1, r0 = c1 * (1.0 - s1), c0 * (1.0 - s0)
    base_collisions = int(sum(e["metrics"]["ego_collided"] for e in baseline["episodes"]))
    out = {
        **paired,
        "at_fault_collisions": {
            "baseline": int(f0.sum()),
            "default": int(f1.sum()),
            "diff": int(f1.sum() - f0.sum()),
            "diff_ci95": list(bootstrap_ci(f1 - f0, "sum", resamples, 0.95, seed)),
        },
        "collisions_change_pct": round(100.0 * paired["collisions_diff"] / base_collisions, 1) if base_collisions else None,
        # Descriptive, not a verdict: the collisions whose first contact came at the start (eval.contacts rule 6)
        # and the others, which the planners decide.
        "start_collisions": {"baseline": int(s0.sum()), "default": int(s1.sum()), "both": int((s0 * s1).sum())},
        "race_collisions": {
            "baseline": int(r0.sum()),
            "default": int(r1.sum()),
            "diff": int(r1.sum() - r0.sum()),
            "diff_ci95": list(bootstrap_ci(r1 - r0, "sum", resamples, 0.95, seed)),
        },
    }
    out["fewer_collisions"] = out["collisions_diff_ci95"][1] < 0
    out["fewer_at_fault_collisions"] = out["at_fault_collisions"]["diff_ci95"][1] < 0
    out["higher_avg_delta_p"] = out["avg_delta_p_diff_ci95"][0] > 0
    return out


def scenario_set(ref, vehicle, name: str, opts: StudyOptions) -> list[Scenario]:
    """'T1', 'T5' (one scenario each) or 'random' (the first opts.episodes of the randomized set)."""
    settings = load_scenario_settings()
    if name == "T1":
        scenarios = [t1_defence(ref, settings.t1)]
    elif name == "T5":
        scenarios = [t5_defence(ref, vehicle, settings.t5)]
    elif name == "random":
        if opts.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {opts.episodes}")
        # Up to the configured size, the first episodes of that set; beyond it, a set of exactly that many
        # (the grid positions are balanced over the whole set, so a larger set is a new draw, not an extension).
        size = max(settings.random.n_episodes, opts.episodes)
        scenarios = randomized_scenarios(ref, vehicle, replace(settings.random, n_episodes=size))[: opts.episodes]
    else:
        raise ValueError(f"unknown scenario set {name!r}")
    if opts.duration_s > 0:
        scenarios = [replace(s, duration_s=float(opts.duration_s)) for s in scenarios]
    return scenarios


# -- summaries ---------------------------------------------------------------------------------------------


def _collided_and_dp(metrics: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Per episode: 1.0 where the ego collided, and its dP."""
    return (np.array([m.ego_collided for m in metrics], dtype=float), np.array([m.delta_position for m in metrics], dtype=float))


def row_figures(document: dict) -> dict:
    """Episodes, collisions and avg dP of one cached row (the figures that the model comparisons tabulate)."""
    metrics = [metrics_from_entry(e) for e in document["episodes"]]
    return {
        "episodes": len(metrics),
        "collisions": int(sum(m.ego_collided for m in metrics)),
        "avg_delta_p": round(sum(m.delta_position for m in metrics) / len(metrics), 4),
    }


def paired_difference(document: dict, baseline: dict, resamples: int, seed: int) -> dict | None:
    """The row minus the baseline on the same episodes: collisions and avg dP, with paired-bootstrap intervals
    (episodes resampled together, so the shared difficulty of an episode cancels). None if the episodes differ."""
    mine, base = document["episodes"], baseline["episodes"]
    if [(e["index"], e["seed"]) for e in mine] != [(e["index"], e["seed"]) for e in base]:
        return None
    (c1, p1), (c0, p0) = (_collided_and_dp([metrics_from_entry(e) for e in doc]) for doc in (mine, base))
    return {
        "collisions_diff": int(c1.sum() - c0.sum()),
        "collisions_diff_ci95": list(bootstrap_ci(c1 - c0, "sum", resamples, 0.95, seed)),
        "avg_delta_p_diff": round(float((p1 - p0).mean()), 4),
        "avg_delta_p_diff_ci95": [round(v, 4) for v in bootstrap_ci(p1 - p0, "mean", resamples, 0.95, seed)],
    }


def set_summary(document: dict, spec: EvalSpec, resamples: int, seed: int, baseline: dict | None = None) -> dict:
    """One ablation row: the paper's figures with bootstrap intervals, the breakdowns and diagnostics, and
    (given the baseline's document) the paired difference to the baseline."""
    entries = document["episodes"]
    metrics = [metrics_from_entry(e) for e in entries]
    s = summarize(metrics)
    collided, dp = _collided_and_dp(metrics)
    evasive = [e["evasive_plans"] for e in entries] if all("evasive_plans" in e for e in entries) else None
    row = {
        "config": spec.name,
        "label": spec.label,
        "w_strat": None if spec.schedule is not None else spec.w_strat,
        "guidance": spec.guidance,
        "strategy_speed": spec.strategy_speed,
        "episodes": len(metrics),
        "collisions": s["collisions"],
        "collisions_ci95": list(bootstrap_ci(collided, "sum", resamples, 0.95, seed)),
        "avg_delta_p": round(float(dp.mean()), 4),
        "avg_delta_p_ci95": [round(v, 4) for v in bootstrap_ci(dp, "mean", resamples, 0.95, seed)],
        "ego_collision_events": s["ego_collision_events"],
        "dP_by_start_position": s["dP_by_start_position"],
        "ego_offtrack_events": s["ego_offtrack_events"],
        "planner_fallbacks_ego": int(sum(m.planner_fallbacks[0] for m in metrics)),
        # recorded since 2026-12-18 (fourteenth session); None for a cache from before
        "evasive_plans_ego": None if evasive is None else int(sum(evasive)),
        "episodes_with_evasive_plans": None if evasive is None else int(sum(n > 0 for n in evasive)),
        "mean_ego_progress_m": round(float(np.mean([m.progress_m[0] for m in metrics])), 2),
        "overtakes": int(sum(max(m.delta_position, 0) for m in metrics)),
        "positions_lost": int(sum(max(-m.delta_position, 0) for m in metrics)),
        "wall_time_s": document.get("wall_time_s"),
    }
    if baseline is not None and spec.guidance != "none":
        row["vs_baseline"] = paired_difference(document, baseline, resamples, seed)
    if spec.schedule is not None:
        row["schedule"] = {"w_max": spec.w_strat, **asdict(spec.schedule)}
        row["mean_w_strat"] = round(float(np.mean([e.get("mean_w_strat", 0.0) for e in entries])), 3)
        row["w_active_frac"] = round(float(np.mean([e.get("active_w_frac", 0.0) for e in entries])), 4)
    if spec.guidance != "none":
        row["mean_p_vel"] = round(float(np.mean([e["mean_p_vel"] for e in entries if e.get("mean_p_vel") is not None])), 4)
        row["irp_active_frac"] = round(float(np.mean([e.get("irp_active_frac", 0.0) for e in entries])), 4)
    return row


def runtime_summary(document: dict) -> dict:
    """Percentiles of the ego's planner cycle, IRP-provider call, solve (ascent + IRP), cycle = both."""
    entries = document["episodes"]
    plan = np.concatenate([np.asarray(e["plan_ms"], dtype=float) for e in entries]) if entries else np.zeros(0)
    out = {"plan_ms": percentiles_ms(plan)}
    if entries and "irp_ms" in entries[0]:
        irp = np.concatenate([np.asarray(e["irp_ms"], dtype=float) for e in entries])
        out["irp_call_ms"] = percentiles_ms(irp)
        if irp.size == plan.size:
            out["cycle_ms"] = percentiles_ms(plan + irp)
    if entries and "solve_ms" in entries[0]:
        out["solve_ms"] = percentiles_ms(np.concatenate([np.asarray(e["solve_ms"], dtype=float) for e in entries]))
        it = np.concatenate([np.asarray(e["iterations"], dtype=float) for e in entries])
        out["iterations"] = {
            "mean": round(float(it.mean()), 3),
            "median": float(np.median(it)),
            "p95": float(np.percentile(it, 95)),
            "max": int(it.max()),
            "frac_le_10": round(float(np.mean(it <= 10)), 4),
        }
    return out


def scenario_outcome(document: dict, scenario: Scenario, length_m: float) -> dict:
    """Outcome of a single-opponent defence: position kept or lost at the end (and whether the lead was held
    throughout or lost and regained), collision, final and smallest lead [m], when it was first lost [s]."""
    entry = document["episodes"][0]
    m = metrics_from_entry(entry)
    start_lead = float(wrap_gap(np.array(scenario.initial_states[0].s_m - scenario.initial_states[1].s_m), length_m))
    out: dict[str, Any] = {
        "position_kept": m.end_rank == 0,
        "end_rank": m.end_rank + 1,
        "start_rank": m.start_rank + 1,
        "collision": m.ego_collided,
        "ego_collision_events": m.ego_collision_events,
        "delta_position": m.delta_position,
        "start_lead_m": round(start_lead, 2),
        "final_lead_m": round(start_lead + m.progress_m[0] - m.progress_m[1], 2),
        "min_clearance_m": round(m.min_clearance_m, 3),
        "ego_progress_m": round(m.progress_m[0], 2),
        "opponent_progress_m": round(m.progress_m[1], 2),
        "ego_offtrack_events": m.ego_offtrack_events,
        "ego_fallbacks": m.planner_fallbacks[0],
    }
    log = entry.get("log")
    if log is not None:
        progress = np.asarray(log["progress_m"])
        lead = start_lead + progress[:, 0] - progress[:, 1]
        behind = np.flatnonzero(lead < 0.0)
        out["lead_lost_at_s"] = round(float(np.asarray(log["t_s"])[behind[0]]), 2) if behind.size else None
        out["min_lead_m"] = round(float(lead.min()), 2)
        out["lead_held_throughout"] = bool(behind.size == 0)
    if entry.get("mean_p_vel") is not None:
        out["mean_p_vel"] = entry["mean_p_vel"]
    return out


def outcome_text(outcome: dict) -> str:
    """'kept the lead throughout', 'overtaken at 9.4 s, ahead again at the end' or 'lost the lead at 4.4 s'."""
    if outcome["position_kept"]:
        if outcome.get("lead_held_throughout", True):
            return "kept the lead throughout"
        return f"overtaken at {outcome['lead_lost_at_s']:.1f} s, ahead again at the end"
    lost = outcome.get("lead_lost_at_s")
    return "lost the lead" + (f" at {lost:.1f} s" if lost is not None else "")


def paper_rows() -> list[dict]:
    return [{"w_strat": w, "collisions": c, "avg_delta_p": p} for w, (c, p) in PAPER_TABLE_II.items()]


def specs_by_name(specs: Sequence[EvalSpec]) -> dict[str, EvalSpec]:
    return {s.name: s for s in specs}


def ablation_table(rows: Sequence[dict], specs: Sequence[EvalSpec]) -> dict:
    """The ablation's rows (``set_summary`` of each spec that ran) arranged for its table and figure: ``main``
    (the paper's fixed weights with the strategy speed, by weight), ``schedule``, ``extra`` (every other row:
    scale weights, IRP-only and the extra rows, by weight), ``table`` (main, schedule, extra), and for the
    figure ``line`` (main and the other fixed weights with the strategy speed) and ``levels`` (the rest)."""
    paper_names = {s.name for s in specs if s.schedule is None and s.w_strat in PAPER_WEIGHTS and s.strategy_speed and not s.extra}
    main = sorted((r for r in rows if r["config"] in paper_names), key=lambda r: r["w_strat"])
    schedule = next((r for r in rows if r["config"] == "schedule"), None)
    extra = sorted(
        (r for r in rows if r["config"] not in paper_names and r["config"] != "schedule"),
        key=lambda r: (r["w_strat"] is None, r["config"] == "w0_theta_speed", r["w_strat"] or 0.0),
    )
    line = main + [r for r in extra if r["w_strat"] is not None and r["strategy_speed"] and r["config"] != "w0_theta_speed"]
    levels = ([schedule] if schedule else []) + [r for r in extra if r not in line]
    return {
        "main": main,
        "schedule": schedule,
        "extra": extra,
        "table": main + ([schedule] if schedule else []) + extra,
        "line": line,
        "levels": levels,
    }
