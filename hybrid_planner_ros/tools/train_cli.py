"""hybrid-train: simulate the training data, train the value networks V_i and the potential Phi.

    hybrid-train data       simulated 3-car episodes -> data/<name>/shard_XXXX.npz + manifest.json
    hybrid-train value      V_i by MSE to the penalised progress (SGD, 50k iterations) -> value model, loss PNG
    hybrid-train potential  Phi from the V_i (gradient objective, or finite differences) -> game model, alpha
    hybrid-train all        data -> value -> potential
    hybrid-train release    copy a trained game model into models/ with a model card built from the run's summaries

Every stage is seeded (--seed) and writes into --out. See docs/training.md for the dataset design, the
commands behind the shipped model and the measured figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hybrid_planner_ros.game.stages import TrainingError
from hybrid_planner_ros.threads import pin_threads


class CliError(Exception):
    """A user error: printed as 'hybrid-train: error: ...' with exit status 2."""


def _say(message: str) -> None:
    print(f"hybrid-train: {message}", file=sys.stderr, flush=True)


# -- data -------------------------------------------------------------------------------------------------


def _settings(args: argparse.Namespace):
    from hybrid_planner_ros.studies.datagen import DatagenSettings

    try:
        return DatagenSettings(
            episodes=args.episodes,
            seed=args.seed,
            scenario_seed=args.scenario_seed,
            duration_s=args.duration,
            warmup_s=args.warmup,
            sample_period_s=args.sample_period,
            horizon_s=args.horizon,
            w_strat=args.w_strat,
            shard_size=args.shard_size,
            lookahead_m=args.lookahead,
            track=args.track,
            planner_config=args.planner_config,
            sim_config=args.sim_config,
        )
    except ValueError as err:
        raise CliError(str(err)) from None


def cmd_data(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.studies.datagen import generate
    from hybrid_planner_ros.track import TrackFileError
    from hybrid_planner_ros.track.resolve import centerline_file

    try:
        centerline_file(args.track)  # a vendored name or a centre-line CSV; fail before any work
    except TrackFileError as err:
        raise CliError(str(err)) from None
    settings = _settings(args)
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out)
    _say(f"data: {settings.episodes} episodes x {settings.duration_s:g} s on {settings.track} -> {out}")
    try:
        manifest = generate(settings, out, workers=args.workers, ray_address=args.ray, progress=not args.quiet, log=_say)
    except (ValueError, RuntimeError) as err:
        raise CliError(str(err)) from None
    run = manifest["runs"][-1]
    _say(f"data: {manifest['rows']} rows in {manifest['n_shards']} shards; this run {run['episodes_run']} episodes in {run['wall_time_s']:.1f} s")
    return manifest


# -- training (the stages are hybrid_planner_ros.game.stages) ----------------------------------------------


def _options(args: argparse.Namespace):
    from hybrid_planner_ros.game.stages import StageOptions

    return StageOptions(
        iterations=args.iterations,
        lr=args.lr,
        batch=args.batch,
        seed=args.seed,
        holdout=args.holdout,
        optimizer=args.optimizer,
        momentum=args.momentum,
        augment=args.augment,
        method=getattr(args, "method", "gradient"),
    )


def cmd_value(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.game.stages import PAPER_VALUE_REDUCTION_PCT, VALUE_MODEL, value_stage

    summary = value_stage(args.data, args.out, _options(args), say=_say)
    print(
        f"value: loss reduction {summary['loss_reduction_pct']:.2f} % (paper {PAPER_VALUE_REDUCTION_PCT} %), held-out RMSE "
        f"{summary['held_out_rmse_m']:.2f} m (target std {summary['held_out_target_std_m']:.2f} m), {summary['wall_time_s']:.0f} s "
        f"-> {Path(args.out) / VALUE_MODEL}"
    )
    return summary


def cmd_potential(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.game.stages import GAME_MODEL, PAPER_POTENTIAL_REDUCTION_PCT, potential_stage

    summary = potential_stage(args.data, args.out, _options(args), args.model, say=_say)
    alpha, warm = summary["alpha_m"], summary["alpha_warm_start_m"]
    print(
        f"potential: loss reduction {summary['loss_reduction_pct']:.2f} % (paper {PAPER_POTENTIAL_REDUCTION_PCT} %), alpha on held-out "
        f"rows: max {alpha['max']:.2f} m, mean {alpha['mean']:.3f} m, p95 {alpha['p95']:.3f} m (warm start: max {warm['max']:.2f} m, "
        f"mean {warm['mean']:.3f} m), {summary['wall_time_s']:.0f} s -> {Path(args.out) / GAME_MODEL}"
    )
    return summary


def cmd_all(args: argparse.Namespace) -> dict:
    data_out = Path(args.data) if args.data else Path(args.out) / "data"
    data_args = argparse.Namespace(**{**vars(args), "out": str(data_out)})
    cmd_data(data_args)
    train_args = argparse.Namespace(**{**vars(args), "data": str(data_out), "model": None})
    value = cmd_value(argparse.Namespace(**{**vars(train_args), "iterations": args.value_iterations, "lr": args.value_lr}))
    potential = cmd_potential(argparse.Namespace(**{**vars(train_args), "iterations": args.potential_iterations, "lr": args.potential_lr}))
    return {"value": value, "potential": potential}


def cmd_release(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.game.stages import release

    done = release(args.run, args.data, args.out, args.commands)
    print(f"release: {done['path']} ({done['size_bytes'] / 1e6:.2f} MB, sha256 {done['sha256'][:12]}), {Path(args.out) / 'MODEL_CARD.md'}")
    return done


# -- argument parsing -------------------------------------------------------------------------------------


def _data_options(p: argparse.ArgumentParser) -> None:
    from hybrid_planner_ros.studies.datagen import DatagenSettings

    d = DatagenSettings()
    p.add_argument("--episodes", type=int, default=d.episodes, help="number of episodes (paper: 2247)")
    p.add_argument("--duration", type=float, default=d.duration_s, help="simulated seconds per episode")
    p.add_argument("--warmup", type=float, default=d.warmup_s, help="first sample time [s]")
    p.add_argument("--sample-period", type=float, default=d.sample_period_s, help="seconds between rows of an episode")
    p.add_argument("--horizon", type=float, default=d.horizon_s, help="progress horizon of the targets [s]")
    p.add_argument("--w-strat", type=float, default=d.w_strat, help="J_strat weight of every simulated agent")
    p.add_argument("--shard-size", type=int, default=d.shard_size, help="episodes per shard file")
    p.add_argument("--lookahead", type=float, default=d.lookahead_m, help="curvature lookahead of the features [m]")
    p.add_argument("--scenario-seed", type=int, default=None, help="seed of the random start states (default: --seed)")
    p.add_argument("--track", default=d.track, help="vendored track name or centre-line CSV path")
    p.add_argument("--planner-config", default=None, help="sampling_planner parameter YAML (default config/sampling_planner.yaml)")
    p.add_argument("--sim-config", default=None, help="core simulator YAML (default config/sim.yaml)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes")
    p.add_argument("--ray", default=None, metavar="ADDRESS", help="run the episodes on this Ray cluster (e.g. auto)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _train_options(p: argparse.ArgumentParser, stage: str) -> None:
    p.add_argument("--holdout", type=float, default=0.1, help="fraction of episodes held out (alpha, RMSE)")
    p.add_argument("--batch", type=int, default=256, help="mini-batch rows")
    p.add_argument("--optimizer", choices=("sgd", "adam"), default="sgd", help="sgd (the paper) or adam (alpha-RACER)")
    p.add_argument("--momentum", type=float, default=0.9, help="SGD momentum")
    p.add_argument("--no-augment", dest="augment", action="store_false", help="do not add the 6 agent orders of every training row")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    if stage in ("potential", "all"):
        p.add_argument(
            "--method", choices=("gradient", "finite_difference"), default="gradient", help="gradient (the paper) or finite_difference (alpha-RACER)"
        )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hybrid-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("data", help="simulate the training episodes")
    p.add_argument("--out", default="data/game", help="dataset folder")
    p.add_argument("--seed", type=int, default=0, help="master seed (theta chain, episode seeds, start states)")
    _data_options(p)
    for stage, iterations, lr in (("value", 50_000, 1e-2), ("potential", 50_000, 1e-3)):
        p = sub.add_parser(stage, help=f"train the {'value networks' if stage == 'value' else 'potential'}")
        p.add_argument("--data", default="data/game", help="dataset folder (from `hybrid-train data`)")
        p.add_argument("--out", default="runs/game", help="output folder (models, loss curves, summaries)")
        p.add_argument("--seed", type=int, default=0, help="seed of the split, the initialisation and the batches")
        p.add_argument("--iterations", type=int, default=iterations, help="optimiser steps")
        p.add_argument("--lr", type=float, default=lr, help="learning rate")
        if stage == "potential":
            p.add_argument("--model", default=None, help="value model (default <out>/value_model.pt)")
        _train_options(p, stage)
    p = sub.add_parser("all", help="data -> value -> potential")
    p.add_argument("--out", default="runs/game", help="output folder (the data goes to <out>/data unless --data)")
    p.add_argument("--data", default=None, help="dataset folder (default <out>/data)")
    p.add_argument("--seed", type=int, default=0, help="seed of every stage")
    p.add_argument("--value-iterations", type=int, default=50_000)
    p.add_argument("--value-lr", type=float, default=1e-2)
    p.add_argument("--potential-iterations", type=int, default=50_000)
    p.add_argument("--potential-lr", type=float, default=1e-3)
    _data_options(p)
    _train_options(p, "all")
    p = sub.add_parser("release", help="copy the trained model into models/ and write its model card")
    p.add_argument("--run", default="runs/game", help="training output folder (game_model.pt and the summaries)")
    p.add_argument("--data", default="data/game", help="dataset folder (its manifest.json)")
    p.add_argument("--out", default="models", help="release folder")
    p.add_argument("--command", dest="commands", action="append", help="a command that produced the model (repeat; listed in the card)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    pin_threads(getattr(args, "threads", 1) or 1)
    for name in ("iterations", "value_iterations", "potential_iterations", "batch"):
        if getattr(args, name, 1) is not None and getattr(args, name, 1) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    try:
        {"data": cmd_data, "value": cmd_value, "potential": cmd_potential, "all": cmd_all, "release": cmd_release}[args.command](args)
    except (CliError, TrainingError) as err:
        print(f"hybrid-train: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
