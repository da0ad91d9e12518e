"""The hybrid-eval commands (scenarios, random, ablation, runtime, contacts, study, all, estimate) as functions
of a ``Session`` (the parsed options, the track, the evaluation context and the output folder). Each runs
its configurations through ``runner.run_config`` (cached, resumable, local or Ray) and writes its tables,
figures and results.json; a problem with the inputs is a ``StudyError``. tools/eval_cli.py parses the
command line and calls ``COMMANDS[name](Session(args, argv))``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Literal, overload

DEFAULT_MODEL = "models/game_model.pt"


class StudyError(ValueError):
    """A problem with a study's inputs (track, model, options, cache): hybrid-eval prints it as one line."""


def say(message: str) -> None:
    print(f"hybrid-eval: {message}", file=sys.stderr, flush=True)


class Session:
    """What one invocation shares: options, reference, context, output folder and the command line."""

    def __init__(self, args: argparse.Namespace, argv: list[str]) -> None:
        from hybrid_planner_ros.eval.runner import EvalContext
        from hybrid_planner_ros.eval.studies import StudyOptions
        from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle
        from hybrid_planner_ros.track import TrackFileError
        from hybrid_planner_ros.track.resolve import centerline_file

        try:
            centerline_file(args.track)  # a vendored name or a centre-line CSV; fail before any work
        except TrackFileError as err:
            raise StudyError(str(err)) from None
        if args.workers < 1:
            raise StudyError(f"--workers must be >= 1, got {args.workers}")
        self.model_ok = args.guidance != "game" or Path(args.model).is_file()
        if not self.model_ok and not args.only:
            raise StudyError(f"model file not found: {args.model} (train it with hybrid-train, or use --guidance fixed)")
        self.args = args
        self.command = "hybrid-eval " + " ".join(argv)
        self.opts = StudyOptions(guidance=args.guidance, w_default=args.w_default, episodes=args.episodes, duration_s=args.duration, extras=True)
        try:
            self.ref, self.vehicle = cached_reference(args.track), cached_vehicle()
        except TrackFileError as err:
            raise StudyError(str(err)) from None
        # Folder and study names use the track's name (a CSV track's file stem), never a path.
        self.track_label = self.ref.name
        self.context = EvalContext(track=args.track, model_path=args.model if args.guidance == "game" else None, fixed_theta=tuple(args.fixed_theta))
        default_out = Path(args.out) if args.track == "YasMarina" else Path(args.out) / self.track_label
        self.out = default_out
        self.out.mkdir(parents=True, exist_ok=True)
        suffix = "" if (args.episodes == 200 and args.duration == 0) else f"-n{args.episodes}-d{args.duration:g}"
        self.random_study = f"{self.track_label}-random{suffix}"
        self.scenario_study = f"{self.track_label}-scenarios" + ("" if args.duration == 0 else f"-d{args.duration:g}")
        if args.guidance == "game" and self.model_ok:
            from hybrid_planner_ros.eval.runner import file_sha256

            self.guidance = f"GameIRP, model {args.model} (sha256 {file_sha256(args.model)[:12]})"
        elif args.guidance == "game":
            self.guidance = f"GameIRP, model {args.model} (missing)"
        else:
            self.guidance = f"FixedThetaIRP theta = {tuple(args.fixed_theta)} (PRELIMINARY stand-in for the trained model)"
        self.walls: dict[str, float] = {}

    def base_sections(self) -> dict:
        a = self.args
        return {
            "track": a.track,
            "seed": a.seed,
            "guidance": self.guidance,
            "w_default": a.w_default,
            "bootstrap": {"resamples": a.bootstrap, "level": 0.95, "seed": a.seed},
        }

    # A run's document; None only with cached_only, when the cache holds no complete run (runner.run_config).
    @overload
    def run(self, study: str, spec, scenarios, cached_only: Literal[False] = False, **context_changes) -> dict: ...

    @overload
    def run(self, study: str, spec, scenarios, cached_only: bool, **context_changes) -> dict | None: ...

    def run(self, study: str, spec, scenarios, cached_only: bool = False, **context_changes) -> dict | None:
        from dataclasses import replace

        from hybrid_planner_ros.eval.runner import run_config

        context = replace(self.context, **context_changes) if context_changes else self.context
        doc = run_config(
            study,
            spec,
            scenarios,
            context,
            seed=self.args.seed,
            workers=self.args.workers,
            cache_dir=self.args.cache,
            force=self.args.force and not cached_only,
            progress=not self.args.quiet,
            log=say,
            cached_only=cached_only,
            ray_address=self.args.ray,
        )
        if doc is not None:
            self.walls[f"{study}/{spec.name}"] = doc["wall_time_s"]
        return doc


# -- studies ----------------------------------------------------------------------------------------------


def cmd_scenarios(session: Session) -> dict:
    from hybrid_planner_ros.eval import plots, report
    from hybrid_planner_ros.eval.studies import scenario_outcome, scenario_set, scenario_specs

    specs = scenario_specs(session.opts)
    outcomes: dict[str, dict[str, dict]] = {}
    labels = {s.name: s.label for s in specs}
    for name in ("T1", "T5"):
        scenario = scenario_set(session.ref, session.vehicle, name, session.opts)[0]
        runs = []
        outcomes[name] = {}
        for spec in specs:
            doc = session.run(f"{session.scenario_study}-{name}", spec, [scenario], record_log=True, irp_record_period_s=1.0)
            outcome = scenario_outcome(doc, scenario, session.ref.length_m)
            outcomes[name][spec.name] = outcome
            runs.append((spec.label, doc["episodes"][0], outcome))
        plots.plot_scenario(
            session.out / f"scenario_{name}.png",
            f"{name} on {session.track_label} ({session.command}, seed {session.args.seed})",
            session.ref,
            runs,
            runs[0][2]["start_lead_m"],
        )
    (session.out / "scenarios.md").write_text(report.scenarios_markdown(outcomes, labels, session.command, session.args.seed, session.guidance))
    sections = {
        **session.base_sections(),
        "scenarios": outcomes,
        "scenario_labels": labels,
        "commands": {"scenarios": session.command},
        "wall_time_s": dict(session.walls),
    }
    report.merge_results(session.out / "results.json", sections)
    return outcomes


def _only_names(only: str, docs: dict) -> list[str]:
    """The --only configurations that have a complete document now (others were only read from the cache)."""
    return sorted(name for name in docs if name in set(only.split(",")))


def _random_docs(session: Session, specs) -> dict:
    """The documents of ``specs`` on the randomized set: extra rows run only with --extras (else they are
    taken when their cache is complete and left out when not); --only runs just the named ones."""
    from hybrid_planner_ros.eval.studies import scenario_set

    scenarios = scenario_set(session.ref, session.vehicle, "random", session.opts)
    only = {name.strip() for name in session.args.only.split(",") if name.strip()} if session.args.only else None
    unknown = sorted(only - {spec.name for spec in specs}) if only is not None else []
    if unknown:
        raise StudyError(
            f"--only: no configuration named {', '.join(unknown)} in this command; its configurations: {', '.join(spec.name for spec in specs)}"
        )
    docs = {}
    for spec in specs:
        extra = spec.extra
        skip = (only is not None and spec.name not in only) or (only is None and extra and not session.args.extras) or session.args.cached
        doc = session.run(session.random_study, spec, scenarios, cached_only=skip)
        if doc is not None:
            docs[spec.name] = doc
    return docs


def cmd_random(session: Session) -> dict:
    from hybrid_planner_ros.eval import report
    from hybrid_planner_ros.eval.studies import random_specs, set_summary

    specs = random_specs(session.opts)
    docs = _random_docs(session, specs)
    a = session.args
    if a.only:
        return {"ran": _only_names(a.only, docs)}
    rows = {
        "baseline": set_summary(docs[specs[0].name], specs[0], a.bootstrap, a.seed),
        "hybrid": set_summary(docs[specs[1].name], specs[1], a.bootstrap, a.seed),
    }
    (session.out / "random.md").write_text(report.random_markdown(rows, session.command, a.seed, session.guidance))
    report.merge_results(
        session.out / "results.json",
        {
            **session.base_sections(),
            "episodes": a.episodes,
            "random": rows,
            "commands": {"random": session.command},
            "wall_time_s": dict(session.walls),
        },
    )
    return rows


def _runtime(session: Session, docs: dict, specs) -> dict:
    import numpy as np

    from hybrid_planner_ros.eval import plots, report
    from hybrid_planner_ros.eval.studies import runtime_summary, weight_name

    runtime = {name: runtime_summary(doc) for name, doc in docs.items()}
    labels = {s.name: s.label for s in specs}
    (session.out / "runtime.md").write_text(report.runtime_markdown(runtime, labels, session.command, session.args.seed, session.guidance))
    series = [("planner cycle, baseline ego", np.concatenate([e["plan_ms"] for e in docs["w0"]["episodes"]]))]
    hybrid = docs.get(weight_name(session.args.w_default))
    if hybrid is not None:
        series.append((f"planner cycle, hybrid ego (w_strat {session.args.w_default:g})", np.concatenate([e["plan_ms"] for e in hybrid["episodes"]])))
        if "solve_ms" in hybrid["episodes"][0]:
            series.append(("theta optimisation + IRP (GameIRP solve)", np.concatenate([e["solve_ms"] for e in hybrid["episodes"]])))
        else:
            series.append(("IRP provider call", np.concatenate([e["irp_ms"] for e in hybrid["episodes"]])))
    plots.plot_runtime(session.out / "runtime.png", series, f"{session.command}, seed {session.args.seed}")
    return runtime


def cmd_ablation(session: Session) -> dict:
    from hybrid_planner_ros.eval import plots, report
    from hybrid_planner_ros.eval.costscale import study_cost_scales
    from hybrid_planner_ros.eval.studies import (
        PAPER_WEIGHTS,
        SCALE_WEIGHTS,
        ablation_specs,
        ablation_table,
        paper_rows,
        random_specs,
        scenario_set,
        set_summary,
    )

    a = session.args
    specs = ablation_specs(session.opts)
    docs = _random_docs(session, specs)
    if a.only:
        return {"ran": _only_names(a.only, docs)}
    not_run = [s.name for s in specs if s.name not in docs and not (s.extra and not a.extras)]
    if "w0" not in docs:
        raise StudyError("the baseline configuration w0 has no complete run yet; run `hybrid-eval ablation` (or --only w0) first")
    if not_run:
        say(f"ablation: no complete run of {', '.join(not_run)}: reported as not run")
    specs = [s for s in specs if s.name in docs]
    rows = [set_summary(docs[s.name], s, a.bootstrap, a.seed, baseline=docs["w0"]) for s in specs]
    arranged = ablation_table(rows, specs)
    main, schedule, extra = arranged["main"], arranged["schedule"], arranged["extra"]
    text = report.ablation_markdown(arranged["table"], paper_rows(), session.command, a.seed, session.guidance, a.bootstrap)
    if not_run:
        text += f"\nNot run yet (no complete cached run when this table was written): {', '.join(not_run)}.\n"
    (session.out / "ablation.md").write_text(text)
    plots.plot_ablation(session.out / "ablation.png", arranged["line"], arranged["levels"], f"{session.command}, seed {a.seed}", paper_rows())
    rspecs = random_specs(session.opts)
    random_rows = {k: r for k, spec in (("baseline", rspecs[0]), ("hybrid", rspecs[1])) for r in rows if r["config"] == spec.name}
    (session.out / "random.md").write_text(report.random_markdown(random_rows, session.command, a.seed, session.guidance))
    runtime = _runtime(session, docs, specs)
    # scale of the cost terms at the first observation of the first 30 episodes
    scen = scenario_set(session.ref, session.vehicle, "random", session.opts)[:30]
    scales = study_cost_scales(session.context, specs, a.track, scen, PAPER_WEIGHTS + SCALE_WEIGHTS)
    (session.out / "cost_scales.md").write_text(report.cost_scales_markdown(scales, session.command, a.seed, session.guidance))
    sections = {
        **session.base_sections(),
        "episodes": a.episodes,
        "ablation": main,
        "schedule": schedule,
        "extra_rows": extra,
        "paper_table_ii": paper_rows(),
        "random": random_rows,
        "runtime": runtime,
        "cost_scales": scales,
        "labels": {s.name: s.label for s in specs},
        "not_run": not_run,
        "commands": {"ablation": session.command, "random": session.command, "runtime": session.command},
        "wall_time_s": dict(session.walls),
    }
    report.merge_results(session.out / "results.json", sections)
    return {"ablation": main, "schedule": schedule, "extra_rows": extra}


def cmd_runtime(session: Session) -> dict:
    from hybrid_planner_ros.eval.studies import ablation_specs

    specs = ablation_specs(session.opts)
    return _runtime(session, _random_docs(session, specs), specs)


def cmd_contacts(session: Session) -> dict:
    """Classify the ego contacts of every configuration whose randomized-set run is cached (runs nothing)."""
    from hybrid_planner_ros.eval import report
    from hybrid_planner_ros.eval.studies import ablation_specs, scenario_set

    a = session.args
    specs = ablation_specs(session.opts)
    scenarios = scenario_set(session.ref, session.vehicle, "random", session.opts)
    docs = {s.name: d for s in specs if (d := session.run(session.random_study, s, scenarios, cached_only=True)) is not None}
    if not docs:
        raise StudyError(
            f"no complete cached run of the randomized set in {a.cache}/{session.random_study}; run `hybrid-eval ablation` "
            "(or --only w0,schedule) with the same --episodes/--duration first"
        )
    study = _write_contacts(session, docs, specs, session.out)
    tallies = {name: tally for name, (_, tally) in study.items()}
    report.merge_results(session.out / "results.json", {**session.base_sections(), "contacts": tallies, "commands": {"contacts": session.command}})
    return {"contacts": tallies}


def _write_contacts(session: Session, docs: dict, specs, out: Path) -> dict:
    """contacts.md and contacts.png of ``docs`` in ``out``; returns eval.contacts.study_contacts of them."""
    from hybrid_planner_ros.eval import plots, report
    from hybrid_planner_ros.eval.contacts import THRESHOLDS, study_contacts

    try:
        study = study_contacts(docs, session.ref, session.vehicle.length_m, session.vehicle.width_m)
    except ValueError as err:
        raise StudyError(str(err)) from None
    labels = {s.name: s.label for s in specs}
    guided = [s.name for s in specs if s.guidance != "none"]
    tallies = {name: tally for name, (_, tally) in study.items()}
    source = f"{Path(session.args.cache) / session.random_study}/<configuration>.json"
    (out / "contacts.md").write_text(
        report.contacts_markdown(tallies, labels, guided, session.command, session.args.seed, session.guidance, THRESHOLDS, source)
    )
    plots.plot_contacts(
        out / "contacts.png",
        f"Ego contacts on {session.track_label} ({session.command}, seed {session.args.seed})",
        session.ref,
        [(labels[name], rows) for name, (rows, _) in study.items() if name in labels],
    )
    return study


def cmd_study(session: Session) -> dict:
    """The pre-registered comparison (docs/evaluation.md): the baseline and the shipped default on --episodes
    episodes of the randomized set, the paired decision, and who hit whom; written to <out>/study."""
    from hybrid_planner_ros.eval import report
    from hybrid_planner_ros.eval.archive import write_row_archive
    from hybrid_planner_ros.eval.studies import scenario_set, set_summary, study_decision, study_specs

    a = session.args
    specs = study_specs(session.opts)
    scenarios = scenario_set(session.ref, session.vehicle, "random", session.opts)
    found = {spec.name: session.run(session.random_study, spec, scenarios, cached_only=a.cached) for spec in specs}
    missing = [name for name, doc in found.items() if doc is None]
    if missing:
        raise StudyError(f"no complete cached run of {', '.join(missing)} (--cached): run `hybrid-eval study` without --cached")
    docs = {name: doc for name, doc in found.items() if doc is not None}  # all of them, after the check
    out = session.out / "study"
    out.mkdir(parents=True, exist_ok=True)
    contacts = _write_contacts(session, docs, specs, out)
    for name, doc in docs.items():  # the episodes, for paired comparisons once the cache is gone (eval.archive)
        write_row_archive(doc, out / "rows" / f"{name}.json.gz")
    base, default = (spec.name for spec in specs)
    rows = {spec.name: set_summary(docs[spec.name], spec, a.bootstrap, a.seed) for spec in specs}
    decision = study_decision(docs[base], docs[default], contacts[base][0], contacts[default][0], a.bootstrap, a.seed)
    labels = {s.name: s.label for s in specs}
    (out / "study.md").write_text(report.study_markdown(rows, decision, labels, session.command, a.seed, session.guidance, a.bootstrap))
    report.merge_results(
        out / "results.json",
        {
            **session.base_sections(),
            "episodes": a.episodes,
            "study": {"rows": rows, "decision": decision},
            "contacts": {name: tally for name, (_, tally) in contacts.items()},
            "commands": {"study": session.command},
            "wall_time_s": dict(session.walls),
        },
    )
    return {"rows": rows, "decision": decision}


def cmd_all(session: Session) -> dict:
    start = time.perf_counter()
    cmd_scenarios(session)
    cmd_ablation(session)
    cmd_contacts(session)
    from hybrid_planner_ros.eval import report

    elapsed = round(time.perf_counter() - start, 1)
    fresh = round(sum(session.walls.values()), 1)
    report.merge_results(
        session.out / "results.json",
        {
            **session.base_sections(),
            "commands": {"all": session.command},
            "wall_time_s": {"all_this_call": elapsed, "all_fresh_sum_of_configs": fresh},
        },
    )
    say(f"all: {elapsed:.0f} s this call; {fresh:.0f} s summed over the configurations' own runs")
    return {"wall_time_s": elapsed, "fresh_wall_time_s": fresh}


def cmd_estimate(session: Session) -> dict:
    """Time --estimate-episodes episodes of the baseline and the hybrid; project `all` (every configuration fresh)."""
    from hybrid_planner_ros.eval.studies import ablation_specs, random_specs, scenario_set, scenario_specs

    a = session.args
    k = a.estimate_episodes
    scenarios = scenario_set(session.ref, session.vehicle, "random", session.opts)[:k]
    base, hyb = random_specs(session.opts)
    per = {}
    for spec in (base, hyb):
        t0 = time.perf_counter()
        from hybrid_planner_ros.eval.runner import run_config

        run_config(
            f"{session.track_label}-estimate",
            spec,
            scenarios,
            session.context,
            seed=a.seed,
            workers=a.workers,
            cache_dir=a.cache,
            force=True,
            progress=False,
        )
        per[spec.guidance] = (time.perf_counter() - t0) / k
    specs = ablation_specs(session.opts)
    duration = scenarios[0].duration_s
    scen = scenario_set(session.ref, session.vehicle, "T1", session.opts)[0].duration_s / duration
    # scenario configurations have one episode each and run in this process: one core, no parallelism
    scenario_s = 2 * scen * sum(per["none"] if s.guidance == "none" else per[hyb.guidance] for s in scenario_specs(session.opts)) * a.workers

    def projected(chosen) -> float:
        return a.episodes * sum(per["none"] if s.guidance == "none" else per[hyb.guidance] for s in chosen) + scenario_s

    required = [s for s in specs if not s.extra]
    return {
        "episodes_timed": k,
        "wall_s_per_episode": {g: round(v, 3) for g, v in per.items()},
        "configs_all": len(required),
        "projected_all_min": round(projected(required) / 60.0, 1),
        "configs_with_extras": len(specs),
        "projected_all_with_extras_min": round(projected(specs) / 60.0, 1),
    }


COMMANDS = {
    "scenarios": cmd_scenarios,
    "random": cmd_random,
    "ablation": cmd_ablation,
    "runtime": cmd_runtime,
    "contacts": cmd_contacts,
    "study": cmd_study,
    "all": cmd_all,
    "estimate": cmd_estimate,
}
