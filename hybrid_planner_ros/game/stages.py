"""The training stages of the game model as functions, each from its inputs on disk to its outputs there:
``value_stage`` (V_i), ``potential_stage`` (Phi from the V_i) and ``release`` (the model with its model
card). hybrid-train parses options and calls them; a problem with the inputs is a ``TrainingError`` whose
message says what to do. The dataset comes from studies.datagen (hybrid-train data) as shard files.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from dataclasses import dataclass
from itertools import permutations
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from hybrid_planner_ros.game.dataset import GameDataset, load_dataset
from hybrid_planner_ros.game.features import ROW_KEYS
from hybrid_planner_ros.game.model import GameModel
from hybrid_planner_ros.game.train import estimate_alpha, loss_reduction_pct, plot_loss, train_potential, train_value

PAPER_VALUE_REDUCTION_PCT = 99.92
PAPER_POTENTIAL_REDUCTION_PCT = 99.82
VALUE_MODEL = "value_model.pt"
GAME_MODEL = "game_model.pt"


class TrainingError(ValueError):
    """An input of a stage is missing or unusable; the message names it and what to run."""


@dataclass(frozen=True)
class StageOptions:
    """The settings of one training stage (hybrid-train's options of the same names)."""

    iterations: int
    lr: float
    batch: int = 256
    seed: int = 0
    holdout: float = 0.1
    optimizer: str = "sgd"
    momentum: float = 0.9
    augment: bool = True
    method: str = "gradient"  # the potential's objective: 'gradient' (the paper) or 'finite_difference'


def permute_agents(dataset: GameDataset) -> GameDataset:
    """The dataset with every row repeated for all 6 orders of the three agents (the simulated agents are
    symmetric, so every order is an equally valid sample of 'me' and two others)."""
    parts = []
    for perm in permutations(range(3)):
        idx = list(perm)
        rows = {k: (dataset.rows[k] if k == "episode" else dataset.rows[k][:, idx]) for k in ROW_KEYS}
        parts.append(GameDataset(dataset.track, dataset.length_m, dataset.lookahead_m, rows))
    return GameDataset.concatenate(parts)


def load_split(data_dir: str | Path, holdout: float, seed: int, augment: bool) -> tuple[GameDataset, GameDataset, int, int]:
    """(training rows, held-out rows, episodes, rows) of a dataset folder, split by episode; the training
    rows in all 6 agent orders with ``augment``."""
    if not 0.0 < holdout < 1.0:
        raise TrainingError(f"--holdout must be in (0, 1), got {holdout}")
    try:
        data = load_dataset(data_dir)
    except (FileNotFoundError, ValueError) as err:
        raise TrainingError(str(err)) from None
    if len(data) < 4:
        raise TrainingError(f"dataset {data_dir} has only {len(data)} rows; need at least 4")
    try:
        train, held = data.split(holdout, seed=seed)
    except ValueError as err:
        raise TrainingError(f"dataset {data_dir}: {err}") from None
    n_episodes = int(len(set(data.rows["episode"].tolist())))
    return (permute_agents(train) if augment else train), held, n_episodes, len(data)


def write_summary(out: Path, name: str, summary: dict) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    file = out / name
    file.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return file


def log_every(iterations: int) -> int:
    return max(1, min(1000, iterations // 10))


def loss_window_means(history: np.ndarray) -> tuple[float, float]:
    """Mean loss over the first and the last 5 % of the iterations (what the summaries report)."""
    window = max(1, len(history) // 20)
    return float(history[:window].mean()), float(history[-window:].mean())


def _common_summary(
    stage: str,
    data_dir: str | Path,
    options: StageOptions,
    n_rows: int,
    n_episodes: int,
    train: GameDataset,
    held: GameDataset,
    wall_s: float,
    history: np.ndarray,
) -> dict:
    first, last = loss_window_means(history)
    return {
        "stage": stage,
        "data": str(data_dir),
        "rows": n_rows,
        "episodes": n_episodes,
        "train_rows": len(train),
        "held_out_rows": len(held),
        "augment_permutations": bool(options.augment),
        "iterations": options.iterations,
        "lr": options.lr,
        "batch": options.batch,
        "optimizer": options.optimizer,
        "momentum": options.momentum,
        "seed": options.seed,
        "holdout": options.holdout,
        "wall_time_s": round(wall_s, 1),
        "loss_first": first,
        "loss_last": last,
        "loss_reduction_pct": loss_reduction_pct(history),
    }


def value_stage(data_dir: str | Path, out_dir: str | Path, options: StageOptions, say: Callable[[str], None] = lambda m: None) -> dict:
    """Train the value networks on the dataset; writes <out>/value_model.pt, value_loss.png / .npy and
    value_summary.json; returns the summary."""
    out = Path(out_dir)
    train, held, n_episodes, n_rows = load_split(data_dir, options.holdout, options.seed, options.augment)
    say(
        f"value: {n_rows} rows from {n_episodes} episodes; {len(train)} training rows"
        f"{' (6 agent orders)' if options.augment else ''}, {len(held)} held out; {options.iterations} iterations"
    )
    start = time.perf_counter()
    try:
        model, history = train_value(
            train,
            iterations=options.iterations,
            lr=options.lr,
            batch=options.batch,
            seed=options.seed,
            log_every=log_every(options.iterations),
            optimizer=options.optimizer,
            momentum=options.momentum,
            log=lambda k, loss: say(f"value: iteration {k}, loss {loss:.5f}"),
        )
    except ValueError as err:
        raise TrainingError(str(err)) from None
    wall = time.perf_counter() - start
    pred, truth = model.value_m(held.features()), held.targets_m
    summary = {
        **_common_summary("value", data_dir, options, n_rows, n_episodes, train, held, wall, history),
        "paper_loss_reduction_pct": PAPER_VALUE_REDUCTION_PCT,
        "held_out_rmse_m": float(np.sqrt(np.mean((pred - truth) ** 2))),
        "held_out_target_std_m": float(truth.std()),
    }
    model = model.with_potential(model.potential, {"value": {**model.info.get("value", {}), **summary}})
    model.save(out / VALUE_MODEL)
    plot_loss(history, out / "value_loss.png", "value networks V_i")
    np.save(out / "value_loss.npy", history.astype(np.float32))
    write_summary(out, "value_summary.json", summary)
    return summary


def potential_stage(
    data_dir: str | Path,
    out_dir: str | Path,
    options: StageOptions,
    model_path: str | Path | None = None,
    say: Callable[[str], None] = lambda m: None,
) -> dict:
    """Train Phi from the value model (default <out>/value_model.pt); writes <out>/game_model.pt,
    potential_loss.png / .npy and potential_summary.json; returns the summary (alpha before and after)."""
    out = Path(out_dir)
    model_file = Path(model_path) if model_path else out / VALUE_MODEL
    if not model_file.is_file():
        raise TrainingError(f"value model not found: {model_file} (run `hybrid-train value` first or pass --model)")
    try:
        model = GameModel.load(model_file)
    except ValueError as err:
        raise TrainingError(str(err)) from None
    train, held, n_episodes, n_rows = load_split(data_dir, options.holdout, options.seed, options.augment)
    alpha_warm = estimate_alpha(model, held, deviations_per_row=8, seed=options.seed)
    say(
        f"potential: {options.method} objective, {len(train)} training rows, {options.iterations} iterations; "
        f"warm start alpha max {alpha_warm.max_m:.2f} m, mean {alpha_warm.mean_m:.3f} m"
    )
    start = time.perf_counter()
    try:
        model, history = train_potential(
            model,
            train,
            iterations=options.iterations,
            lr=options.lr,
            batch=options.batch,
            seed=options.seed,
            method=options.method,
            log_every=log_every(options.iterations),
            optimizer=options.optimizer,
            momentum=options.momentum,
            log=lambda k, loss: say(f"potential: iteration {k}, loss {loss:.6f}"),
        )
    except ValueError as err:
        raise TrainingError(str(err)) from None
    wall = time.perf_counter() - start
    alpha = estimate_alpha(model, held, deviations_per_row=8, seed=options.seed)
    summary = {
        **_common_summary("potential", data_dir, options, n_rows, n_episodes, train, held, wall, history),
        "value_model": str(model_file),
        "method": options.method,
        "paper_loss_reduction_pct": PAPER_POTENTIAL_REDUCTION_PCT,
        "alpha_warm_start_m": {"max": alpha_warm.max_m, "mean": alpha_warm.mean_m, "p95": alpha_warm.p95_m, "pairs": alpha_warm.pairs},
        "alpha_m": {"max": alpha.max_m, "mean": alpha.mean_m, "p95": alpha.p95_m, "pairs": alpha.pairs},
    }
    model = model.with_potential(model.potential, {"potential": {**model.info.get("potential", {}), **summary}})
    model.save(out / GAME_MODEL)
    plot_loss(history, out / "potential_loss.png", f"potential Phi ({options.method})")
    np.save(out / "potential_loss.npy", history.astype(np.float32))
    write_summary(out, "potential_summary.json", summary)
    return summary


def _fmt_pct(value: float) -> str:
    return f"{value:.2f} %"


def joined_manifest(manifests: Sequence[dict]) -> dict:
    """One manifest for datasets of several tracks trained together (``--data A,B,...``), for the card: the
    tracks' names joined by ', ', the seeds and scenario seeds as lists, the counts and run records summed.
    The other settings must agree (one dataset design on every track); ValueError names the first that does not."""
    if len(manifests) == 1:
        return manifests[0]
    first = manifests[0]["settings"]
    varying = ("track", "seed", "episodes", "scenario_seed")
    for m in manifests[1:]:
        for key, value in m["settings"].items():
            if key not in varying and value != first.get(key):
                raise ValueError(f"the datasets differ in setting {key!r} ({first.get(key)!r} and {value!r}): they are not one design")
        if m.get("effective_configs") != manifests[0].get("effective_configs"):
            raise ValueError("the datasets were generated with other planner/simulator settings: they are not one design")
    settings = {**first, "track": ", ".join(m["settings"]["track"] for m in manifests), "seed": [m["settings"]["seed"] for m in manifests]}
    # Per-dataset records (shards, status, ...) stay in each dataset's own manifest; only the shared design is kept.
    shared = ("format", "version", "effective_configs", "sample_times_s")
    return {
        **{key: manifests[0][key] for key in shared if key in manifests[0]},
        "settings": settings,
        "episodes": sum(m["episodes"] for m in manifests),
        "rows": sum(m["rows"] for m in manifests),
        "scenario_seed": [m["scenario_seed"] for m in manifests],
        "runs": [r for m in manifests for r in m.get("runs", [])],
        "wall_time_s_total": round(sum(m["wall_time_s_total"] for m in manifests), 2),
        "datasets": len(manifests),
    }


def model_card(
    manifest: dict, value: dict, potential: dict, sha256: str, size_bytes: int, commands: list[str], path: str = "models/game_model.pt"
) -> str:
    """The model card's markdown; every figure comes from the dataset manifest and the two stage summaries."""
    settings = manifest["settings"]
    tracks = manifest.get("datasets", 1)
    runs = manifest.get("runs", [])
    collisions = sum(r.get("collision_events", 0) for r in runs)
    offtrack = sum(r.get("offtrack_events", 0) for r in runs)
    rate = [r["episodes_per_min"] for r in runs if r.get("episodes_per_min")]
    alpha, warm = potential["alpha_m"], potential["alpha_warm_start_m"]
    lines = [
        f"# Game model card (`{path}`)",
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
        f"| {'tracks' if tracks > 1 else 'track'} | {settings['track']} |",
        f"| episodes | {manifest['episodes']} x {settings['duration_s']:g} s, 3 cars, "
        f"every car the hybrid planner (w_strat {settings['w_strat']:g}) with its own theta |",
        f"| theta resampling | one agent per episode (unilateral deviations), seed {_seeds(settings['seed'])} |",
        f"| start states | randomized set, seed {_seeds(manifest['scenario_seed'])} |",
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
        f"| V_i | {value['iterations']} it, {value['optimizer']} lr {value['lr']:g}{_momentum(value)}, batch {value['batch']}, "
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
        (
            f"- Trained on {tracks} tracks ({settings['track']}); the features are track-relative (curvature, offsets,"
            if tracks > 1
            else f"- Trained on {settings['track']} only; the features are track-relative (curvature, offsets, progress gaps), so"
        ),
        (
            "  progress gaps), each row's gaps on its own lap; a track not among them is out of distribution."
            if tracks > 1
            else "  other tracks run, but their results are out of distribution (docs/results/ has a Monza study)."
        ),
        "- The value targets come from our kinematic simulator, not from the paper's; the absolute scale of Phi is ours.",
        "",
    ]
    return "\n".join(lines)


def release(run_dir: str | Path, data_dir: str | Path, out_dir: str | Path, commands: list[str] | None = None) -> dict:
    """Copy the trained game model of a run (and its loss plots) into ``out_dir`` with MODEL_CARD.md and
    training_summary.json, checking that the run's stages were trained on ``data_dir`` (one folder, or several
    separated by commas as for training) and that the data is complete; returns {"sha256", "path", "size_bytes"}."""
    run = Path(run_dir)
    model_file = run / GAME_MODEL
    folders = [Path(part) for part in str(data_dir).split(",") if part]
    manifests = [folder / "manifest.json" for folder in folders]
    files = {"value": run / "value_summary.json", "potential": run / "potential_summary.json"}
    for name, file in [("model", model_file), *(("manifest", m) for m in manifests), *files.items()]:
        if not file.is_file():
            raise TrainingError(f"{name} file not found: {file} (run the earlier hybrid-train stages first)")
    try:
        GameModel.load(model_file)
    except ValueError as err:
        raise TrainingError(str(err)) from None
    docs = {k: json.loads(v.read_text()) for k, v in files.items()}
    parts = [json.loads(m.read_text()) for m in manifests]
    for folder, manifest in zip(folders, parts):
        if manifest.get("status") != "complete":
            raise TrainingError(f"dataset {folder} is not complete (status {manifest.get('status')!r}); finish `hybrid-train data` first")
    wanted = [f.resolve() for f in folders]
    for stage in ("value", "potential"):
        trained = [Path(part).resolve() for part in str(docs[stage]["data"]).split(",") if part]
        if trained != wanted:
            raise TrainingError(f"the {stage} stage in {run} was trained on {docs[stage]['data']}, not on --data {data_dir}")
    try:
        manifest = joined_manifest(parts)
    except ValueError as err:
        raise TrainingError(str(err)) from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model_file, out / GAME_MODEL)
    for png in ("value_loss.png", "potential_loss.png"):
        if (run / png).is_file():
            shutil.copyfile(run / png, out / png)
    data = bytes((out / GAME_MODEL).read_bytes())
    sha = hashlib.sha256(data).hexdigest()
    card = model_card(manifest, docs["value"], docs["potential"], sha, len(data), commands or [], path=_display_path(out / GAME_MODEL))
    (out / "MODEL_CARD.md").write_text(card)
    summary = {"model_sha256": sha, "manifest": manifest, **docs}
    if len(parts) > 1:
        summary["manifests"] = parts
    write_summary(out, "training_summary.json", summary)
    return {"sha256": sha, "path": str(out / GAME_MODEL), "size_bytes": len(data)}


def _momentum(stage: dict) -> str:
    """' momentum 0.9' for SGD; Adam has none to report."""
    return f" momentum {stage['momentum']:g}" if stage["optimizer"] == "sgd" else ""


def _seeds(seed) -> str:
    return ", ".join(str(s) for s in seed) if isinstance(seed, list) else str(seed)


def _display_path(path: Path) -> str:
    """The file relative to the working directory where it lies under it (models/...), else as given."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
