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
import json
import sys
import time
from itertools import permutations
from pathlib import Path

from hybrid_planner_ros.threads import pin_threads

PAPER_VALUE_REDUCTION_PCT = 99.92
PAPER_POTENTIAL_REDUCTION_PCT = 99.82
VALUE_MODEL = "value_model.pt"
GAME_MODEL = "game_model.pt"


class CliError(Exception):
    """A user error: printed as 'hybrid-train: error: ...' with exit status 2."""


def _say(message: str) -> None:
    print(f"hybrid-train: {message}", file=sys.stderr, flush=True)


# -- data -------------------------------------------------------------------------------------------------


def _settings(args: argparse.Namespace):
    from hybrid_planner_ros.studies.datagen import DatagenSettings

    try:
        return DatagenSettings(episodes=args.episodes, seed=args.seed, scenario_seed=args.scenario_seed, duration_s=args.duration,
                               warmup_s=args.warmup, sample_period_s=args.sample_period, horizon_s=args.horizon,
                               w_strat=args.w_strat, shard_size=args.shard_size, lookahead_m=args.lookahead, track=args.track,
                               planner_config=args.planner_config, sim_config=args.sim_config)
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
    _say(f"data: {manifest['rows']} rows in {manifest['n_shards']} shards; this run {run['episodes_run']} episodes in "
         f"{run['wall_time_s']:.1f} s")
    return manifest


# -- training ---------------------------------------------------------------------------------------------


def permute_agents(dataset):
    """The dataset with every row repeated for all 6 orders of the three agents (the simulated agents are
    symmetric, so every order is an equally valid sample of 'me' and two others)."""
    from hybrid_planner_ros.game.dataset import GameDataset
    from hybrid_planner_ros.game.features import ROW_KEYS

    parts = []
    for perm in permutations(range(3)):
        idx = list(perm)
        rows = {k: (dataset.rows[k] if k == "episode" else dataset.rows[k][:, idx]) for k in ROW_KEYS}
        parts.append(GameDataset(dataset.track, dataset.length_m, dataset.lookahead_m, rows))
    return GameDataset.concatenate(parts)


def _load_split(data_dir: str, holdout: float, seed: int, augment: bool):
    from hybrid_planner_ros.studies.datagen import load_dataset

    if not 0.0 < holdout < 1.0:
        raise CliError(f"--holdout must be in (0, 1), got {holdout}")
    try:
        data = load_dataset(data_dir)
    except (FileNotFoundError, ValueError) as err:
        raise CliError(str(err)) from None
    if len(data) < 4:
        raise CliError(f"dataset {data_dir} has only {len(data)} rows; need at least 4")
    try:
        train, held = data.split(holdout, seed=seed)
    except ValueError as err:
        raise CliError(f"dataset {data_dir}: {err}") from None
    n_episodes = int(len(set(data.rows["episode"].tolist())))
    return (permute_agents(train) if augment else train), held, n_episodes, len(data)


def _write_summary(out: Path, name: str, summary: dict) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    file = out / name
    file.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return file


def _log_every(iterations: int) -> int:
    return max(1, min(1000, iterations // 10))


def cmd_value(args: argparse.Namespace) -> dict:
    import numpy as np

    from hybrid_planner_ros.game.train import loss_reduction_pct, plot_loss, train_value

    out = Path(args.out)
    train, held, n_episodes, n_rows = _load_split(args.data, args.holdout, args.seed, args.augment)
    _say(f"value: {n_rows} rows from {n_episodes} episodes; {len(train)} training rows"
         f"{' (6 agent orders)' if args.augment else ''}, {len(held)} held out; {args.iterations} iterations")
    start = time.perf_counter()
    try:
        model, history = train_value(train, iterations=args.iterations, lr=args.lr, batch=args.batch, seed=args.seed,
                                     log_every=_log_every(args.iterations), optimizer=args.optimizer, momentum=args.momentum,
                                     log=lambda k, loss: _say(f"value: iteration {k}, loss {loss:.5f}"))
    except ValueError as err:
        raise CliError(str(err)) from None
    wall = time.perf_counter() - start
    pred, truth = model.value_m(held.features()), held.targets_m
    rmse = float(np.sqrt(np.mean((pred - truth) ** 2)))
    reduction = loss_reduction_pct(history)
    summary = {"stage": "value", "data": str(args.data), "rows": n_rows, "episodes": n_episodes, "train_rows": len(train),
               "held_out_rows": len(held), "augment_permutations": bool(args.augment), "iterations": args.iterations,
               "lr": args.lr, "batch": args.batch, "optimizer": args.optimizer, "momentum": args.momentum, "seed": args.seed,
               "holdout": args.holdout, "wall_time_s": round(wall, 1), "loss_first": float(history[: max(1, len(history) // 20)].mean()),
               "loss_last": float(history[-max(1, len(history) // 20):].mean()), "loss_reduction_pct": reduction,
               "paper_loss_reduction_pct": PAPER_VALUE_REDUCTION_PCT, "held_out_rmse_m": rmse,
               "held_out_target_std_m": float(truth.std())}
    model = model.with_potential(model.potential, {"value": {**model.info.get("value", {}), **summary}})
    model.save(out / VALUE_MODEL)
    plot_loss(history, out / "value_loss.png", "value networks V_i")
    np.save(out / "value_loss.npy", history.astype(np.float32))
    _write_summary(out, "value_summary.json", summary)
    print(f"value: loss reduction {reduction:.2f} % (paper {PAPER_VALUE_REDUCTION_PCT} %), held-out RMSE {rmse:.2f} m "
          f"(target std {truth.std():.2f} m), {wall:.0f} s -> {out / VALUE_MODEL}")
    return summary


def cmd_potential(args: argparse.Namespace) -> dict:
    import numpy as np

    from hybrid_planner_ros.game.model import GameModel
    from hybrid_planner_ros.game.train import estimate_alpha, loss_reduction_pct, plot_loss, train_potential

    out = Path(args.out)
    model_path = Path(args.model) if args.model else out / VALUE_MODEL
    if not model_path.is_file():
        raise CliError(f"value model not found: {model_path} (run `hybrid-train value` first or pass --model)")
    try:
        model = GameModel.load(model_path)
    except ValueError as err:
        raise CliError(str(err)) from None
    train, held, n_episodes, n_rows = _load_split(args.data, args.holdout, args.seed, args.augment)
    alpha_warm = estimate_alpha(model, held, deviations_per_row=8, seed=args.seed)
    _say(f"potential: {args.method} objective, {len(train)} training rows, {args.iterations} iterations; "
         f"warm start alpha max {alpha_warm.max_m:.2f} m, mean {alpha_warm.mean_m:.3f} m")
    start = time.perf_counter()
    try:
        model, history = train_potential(model, train, iterations=args.iterations, lr=args.lr, batch=args.batch, seed=args.seed,
                                         method=args.method, log_every=_log_every(args.iterations), optimizer=args.optimizer,
                                         momentum=args.momentum, log=lambda k, loss: _say(f"potential: iteration {k}, loss {loss:.6f}"))
    except ValueError as err:
        raise CliError(str(err)) from None
    wall = time.perf_counter() - start
    alpha = estimate_alpha(model, held, deviations_per_row=8, seed=args.seed)
    reduction = loss_reduction_pct(history)
    summary = {"stage": "potential", "data": str(args.data), "value_model": str(model_path), "method": args.method,
               "rows": n_rows, "episodes": n_episodes, "train_rows": len(train), "held_out_rows": len(held),
               "augment_permutations": bool(args.augment), "iterations": args.iterations, "lr": args.lr, "batch": args.batch,
               "optimizer": args.optimizer, "momentum": args.momentum, "seed": args.seed, "holdout": args.holdout,
               "wall_time_s": round(wall, 1), "loss_first": float(history[: max(1, len(history) // 20)].mean()),
               "loss_last": float(history[-max(1, len(history) // 20):].mean()), "loss_reduction_pct": reduction,
               "paper_loss_reduction_pct": PAPER_POTENTIAL_REDUCTION_PCT,
               "alpha_warm_start_m": {"max": alpha_warm.max_m, "mean": alpha_warm.mean_m, "p95": alpha_warm.p95_m, "pairs": alpha_warm.pairs},
               "alpha_m": {"max": alpha.max_m, "mean": alpha.mean_m, "p95": alpha.p95_m, "pairs": alpha.pairs}}
    model = model.with_potential(model.potential, {"potential": {**model.info.get("potential", {}), **summary}})
    model.save(out / GAME_MODEL)
    plot_loss(history, out / "potential_loss.png", f"potential Phi ({args.method})")
    np.save(out / "potential_loss.npy", history.astype(np.float32))
    _write_summary(out, "potential_summary.json", summary)
    print(f"potential: loss reduction {reduction:.2f} % (paper {PAPER_POTENTIAL_REDUCTION_PCT} %), alpha on held-out rows: "
          f"max {alpha.max_m:.2f} m, mean {alpha.mean_m:.3f} m, p95 {alpha.p95_m:.3f} m (warm start: max {alpha_warm.max_m:.2f} m, "
          f"mean {alpha_warm.mean_m:.3f} m), {wall:.0f} s -> {out / GAME_MODEL}")
    return summary


def cmd_all(args: argparse.Namespace) -> dict:
    data_out = Path(args.data) if args.data else Path(args.out) / "data"
    data_args = argparse.Namespace(**{**vars(args), "out": str(data_out)})
    cmd_data(data_args)
    train_args = argparse.Namespace(**{**vars(args), "data": str(data_out), "model": None})
    value = cmd_value(argparse.Namespace(**{**vars(train_args), "iterations": args.value_iterations, "lr": args.value_lr}))
    potential = cmd_potential(argparse.Namespace(**{**vars(train_args), "iterations": args.potential_iterations, "lr": args.potential_lr}))
    return {"value": value, "potential": potential}


def _fmt_pct(value: float) -> str:
    return f"{value:.2f} %"


def model_card(manifest: dict, value: dict, potential: dict, sha256: str, size_bytes: int, commands: list[str]) -> str:
    """The model card's markdown; every figure comes from the dataset manifest and the two stage summaries."""
    settings = manifest["settings"]
    runs = manifest.get("runs", [])
    collisions = sum(r.get("collision_events", 0) for r in runs)
    offtrack = sum(r.get("offtrack_events", 0) for r in runs)
    rate = [r["episodes_per_min"] for r in runs if r.get("episodes_per_min")]
    alpha, warm = potential["alpha_m"], potential["alpha_warm_start_m"]
    lines = [
        "# Game model card (`models/game_model.pt`)",
        "",
        "Written by `hybrid-train release` from the dataset manifest and the value / potential summaries of the run;",
        "no figure here is typed by hand.",
        "",
        "## What it is",
        "",
        "Three value networks V_i (one per seat) and the alpha-potential Phi of the paper's section III-B, on the",
        "joint 3-car state features of `hybrid_planner_ros.game.features` and every agent's theta = (p_vel, p_amp,",
        "p_decay, p_block). Online, `irp_inference` and `GameIRP` ascend Phi over the ego's theta (20 steps at most).",
        f"File: {size_bytes / 1e6:.2f} MB, sha256 `{sha256}`. Loading checks the format version and every shape.",
        "",
        "## Data",
        "",
        "| item | value |",
        "|---|---|",
        f"| track | {settings['track']} |",
        f"| episodes | {manifest['episodes']} x {settings['duration_s']:g} s, 3 cars, "
        f"every car the hybrid planner (w_strat {settings['w_strat']:g}) with its own theta |",
        f"| theta resampling | one agent per episode (unilateral deviations), seed {settings['seed']} |",
        f"| start states | randomized set, seed {manifest['scenario_seed']} |",
        f"| rows | {manifest['rows']} (every {settings['sample_period_s']:g} s from t = {settings['warmup_s']:g} s; "
        f"target: progress over {settings['horizon_s']:g} s with collision penalties) |",
        f"| collision events / off-track events | {collisions} / {offtrack} |",
        f"| generation wall time | {manifest['wall_time_s_total'] / 60.0:.1f} min ({', '.join(f'{r:.1f}' for r in rate)} episodes/min; "
        f"{runs[-1]['backend'] if runs else '?'}) |",
        "",
        "## Training",
        "",
        "| stage | setting | loss reduction (paper) | held out |",
        "|---|---|---|---|",
        f"| V_i | {value['iterations']} it, {value['optimizer']} lr {value['lr']:g} momentum {value['momentum']:g}, batch {value['batch']}, "
        f"{value['train_rows']} rows{' (6 agent orders)' if value['augment_permutations'] else ''}, {value['wall_time_s'] / 60.0:.1f} min | "
        f"{_fmt_pct(value['loss_reduction_pct'])} ({value['paper_loss_reduction_pct']} %) | RMSE {value['held_out_rmse_m']:.1f} m "
        f"(target std {value['held_out_target_std_m']:.1f} m), {value['held_out_rows']} rows |",
        f"| Phi ({potential['method']}) | {potential['iterations']} it, {potential['optimizer']} lr {potential['lr']:g}, batch {potential['batch']}, "
        f"{potential['wall_time_s'] / 60.0:.1f} min | {_fmt_pct(potential['loss_reduction_pct'])} ({potential['paper_loss_reduction_pct']} %) | "
        f"alpha max {alpha['max']:.2f} m, mean {alpha['mean']:.3f} m, p95 {alpha['p95']:.3f} m over {alpha['pairs']} deviations |",
        f"| warm start Phi = sum V_i | - | - | alpha max {warm['max']:.2f} m, mean {warm['mean']:.3f} m, p95 {warm['p95']:.3f} m |",
        "",
        "alpha: the largest |(Phi(x,theta) - Phi(x,theta')) - (V_i(x,theta) - V_i(x,theta'))| over random unilateral",
        f"deviations on held-out episodes (holdout {value['holdout']:g}, split seed {value['seed']}), in metres of progress.",
        "",
        "## Commands that produced it",
        "",
        *[f"    {c}" for c in commands],
        "",
        "## Limits",
        "",
        f"- Trained on {settings['track']} only; the features are track-relative (curvature, offsets, progress gaps), so",
        "  other tracks run, but their results are out of distribution (docs/results/ has a Monza study).",
        "- The value targets come from our kinematic simulator, not from the paper's; the absolute scale of Phi is ours.",
        "",
    ]
    return "\n".join(lines)


def cmd_release(args: argparse.Namespace) -> dict:
    import hashlib
    import shutil

    from hybrid_planner_ros.game.model import GameModel

    run = Path(args.run)
    model_file = run / GAME_MODEL
    files = {"manifest": Path(args.data) / "manifest.json", "value": run / "value_summary.json", "potential": run / "potential_summary.json"}
    for name, file in [("model", model_file), *files.items()]:
        if not file.is_file():
            raise CliError(f"{name} file not found: {file} (run the earlier hybrid-train stages first)")
    try:
        GameModel.load(model_file)
    except ValueError as err:
        raise CliError(str(err)) from None
    docs = {k: json.loads(v.read_text()) for k, v in files.items()}
    if docs["manifest"].get("status") != "complete":
        raise CliError(f"dataset {args.data} is not complete (status {docs['manifest'].get('status')!r}); finish `hybrid-train data` first")
    for stage in ("value", "potential"):
        if Path(docs[stage]["data"]).resolve() != Path(args.data).resolve():
            raise CliError(f"the {stage} stage in {run} was trained on {docs[stage]['data']}, not on --data {args.data}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model_file, out / GAME_MODEL)
    for png in ("value_loss.png", "potential_loss.png"):
        if (run / png).is_file():
            shutil.copyfile(run / png, out / png)
    data = bytes((out / GAME_MODEL).read_bytes())
    sha = hashlib.sha256(data).hexdigest()
    card = model_card(docs["manifest"], docs["value"], docs["potential"], sha, len(data), args.commands or [])
    (out / "MODEL_CARD.md").write_text(card)
    _write_summary(out, "training_summary.json", {"model_sha256": sha, **docs})
    print(f"release: {out / GAME_MODEL} ({len(data) / 1e6:.2f} MB, sha256 {sha[:12]}), {out / 'MODEL_CARD.md'}")
    return {"sha256": sha}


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
    p.add_argument("--no-augment", dest="augment", action="store_false",
                   help="do not add the 6 agent orders of every training row")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    if stage in ("potential", "all"):
        p.add_argument("--method", choices=("gradient", "finite_difference"), default="gradient",
                       help="gradient (the paper) or finite_difference (alpha-RACER)")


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
            p.add_argument("--model", default=None, help=f"value model (default <out>/{VALUE_MODEL})")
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
        {"data": cmd_data, "value": cmd_value, "potential": cmd_potential, "all": cmd_all,
         "release": cmd_release}[args.command](args)
    except CliError as err:
        print(f"hybrid-train: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
