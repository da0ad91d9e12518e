"""Offline training of the value networks and the potential (paper III-B; alpha-RACER), torch on the CPU.

Stage 1, train_value: the three V_i by MSE to the penalised progress targets (normalised, Normaliser):

    L_V = 1/3 sum_i mean_b (f_i(z_b) - (y_b,i - c) / k)^2

Stage 2, train_potential: Phi warm-started as the block-diagonal sum of the V_i, the V_i frozen. With
u_i in [0, 1]^4 agent i's normalised theta (theta_i = low + u_i * range, dz/du_i = range / std):

    "gradient":           L = mean_b sum_i || dg/du_i(z_b) - df_i/du_i(z_b) ||^2          (paper, autograd
                          with create_graph=True; df_i/du_i is fixed and computed once for all rows)
    "finite_difference":  L = mean_b ( (g(z_b) - g(z'_b)) - (f_i(z_b) - f_i(z'_b)) )^2      (alpha-RACER)
                          where z'_b is z_b with agent i's theta (i drawn per row) resampled uniformly in its
                          range, so the unilateral deviation pairs come from the learned V_i, no simulation.

Both losses are in normalised output units (metres / k). Optimiser: torch.optim.SGD with momentum (default,
as the paper says SGD) or Adam (alpha-RACER, lr 1e-3). Every random draw comes from torch.manual_seed(seed)
and a seeded torch.Generator. alpha is estimated on held-out rows (estimate_alpha) as the worst unilateral
deviation mismatch |(Phi(x,theta) - Phi(x,theta')) - (V_i(x,theta) - V_i(x,theta'))| [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from numpy.typing import NDArray

from hybrid_planner_ros.game.dataset import GameDataset
from hybrid_planner_ros.game.features import N_AGENTS, N_THETA, FeatureLayout, Normaliser
from hybrid_planner_ros.game.irp import THETA_LOW, THETA_RANGE
from hybrid_planner_ros.game.model import GameModel, block_diagonal_potential

FloatArray = NDArray[np.float64]
OPTIMIZERS = ("sgd", "adam")
POTENTIAL_METHODS = ("gradient", "finite_difference")
LogFn = Callable[[int, float], None]


@dataclass(frozen=True)
class AlphaEstimate:
    """Unilateral-deviation mismatch |dPhi - dV_i| [m] over ``pairs`` (row, agent, theta') samples."""

    max_m: float
    mean_m: float
    p95_m: float
    pairs: int


def _check_common(iterations: int, lr: float, batch: int, log_every: int, optimizer: str) -> None:
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be an int >= 1, got {iterations!r}")
    if not (np.isfinite(lr) and lr > 0.0):
        raise ValueError(f"lr must be > 0, got {lr}")
    if not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be an int >= 1, got {batch!r}")
    if not isinstance(log_every, int) or log_every < 1:
        raise ValueError(f"log_every must be an int >= 1, got {log_every!r}")
    if optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {optimizer!r}")


def _optimizer(params, name: str, lr: float, momentum: float) -> torch.optim.Optimizer:
    if name == "sgd":
        return torch.optim.SGD(params, lr=lr, momentum=momentum)
    return torch.optim.Adam(params, lr=lr)


def _smoothed(history: FloatArray, k: int, window: int) -> float:
    lo = max(0, k - window + 1)
    return float(np.mean(history[lo : k + 1]))


def smoothing_window(n: int) -> int:
    """Window of the loss smoothing: 5 % of the run, between 1 and 1000 iterations."""
    return int(min(1000, max(1, n // 20)))


def loss_reduction_pct(history: FloatArray, window: int | None = None) -> float:
    """100 * (1 - mean(last window) / mean(first window)) of a loss history (window: smoothing_window)."""
    h = np.asarray(history, dtype=np.float64)
    if h.size == 0:
        raise ValueError("empty loss history")
    w = smoothing_window(h.size) if window is None else int(window)
    first, last = float(np.mean(h[:w])), float(np.mean(h[-w:]))
    return 100.0 * (1.0 - last / first) if first > 0.0 else 0.0


def plot_loss(history: FloatArray, path: str | Path, title: str) -> Path:
    """Loss curve PNG: the raw loss (light) and its moving average (smoothing_window), log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = np.asarray(history, dtype=np.float64)
    w = smoothing_window(h.size)
    smooth = np.convolve(h, np.ones(w) / w, mode="valid")
    file = Path(path)
    file.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.0, 3.5), dpi=120)
    ax.semilogy(np.arange(1, h.size + 1), np.maximum(h, 1e-12), color="tab:blue", alpha=0.25, lw=0.6, label="loss")
    ax.semilogy(np.arange(w, h.size + 1), np.maximum(smooth, 1e-12), color="tab:blue", lw=1.6, label=f"mean of {w}")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss (normalised units)")
    ax.set_title(f"{title}: {loss_reduction_pct(h):.2f} % reduction")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(file)
    plt.close(fig)
    return file


def train_value(
    dataset: GameDataset,
    iterations: int = 50_000,
    lr: float = 1e-2,
    batch: int = 256,
    seed: int = 0,
    log_every: int = 1000,
    optimizer: str = "sgd",
    momentum: float = 0.9,
    log: LogFn | None = None,
) -> tuple[GameModel, FloatArray]:
    """Stage 1 (module doc): fit the Normaliser on ``dataset`` and train the three V_i.

    dataset: the training rows; iterations: optimiser steps on random mini-batches of ``batch`` rows;
    lr, momentum, optimizer ("sgd" | "adam"); seed: network init and batch draws; log(iteration, smoothed
    loss) is called every log_every iterations. Returns (GameModel with the potential warm-started from the
    trained V_i, per-iteration loss history (iterations,) in normalised units).
    """
    _check_common(iterations, lr, batch, log_every, optimizer)
    if len(dataset) < 2:
        raise ValueError(f"train_value needs at least 2 rows, got {len(dataset)}")
    layout = FeatureLayout(lookahead_m=dataset.lookahead_m)
    x, y = dataset.features(), dataset.targets_m
    normaliser = Normaliser.fit(x, y)
    model = GameModel.create(layout, normaliser, seed)
    z = torch.as_tensor(normaliser.normalise(x), dtype=torch.float32)
    target = torch.as_tensor((y - normaliser.target_offset_m) / normaliser.target_scale_m, dtype=torch.float32)
    generator = torch.Generator().manual_seed(seed)
    opt = _optimizer(model.values.parameters(), optimizer, lr, momentum)
    history = np.empty(iterations)
    window = smoothing_window(iterations)
    for k in range(iterations):
        idx = torch.randint(len(dataset), (batch,), generator=generator)
        loss = torch.mean((model.value_norm(z[idx]) - target[idx]) ** 2)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        history[k] = float(loss.detach())
        if log is not None and (k + 1) % log_every == 0:
            log(k + 1, _smoothed(history, k, window))
    info = {
        "value": {
            "iterations": iterations,
            "lr": lr,
            "batch": batch,
            "seed": seed,
            "optimizer": optimizer,
            "momentum": momentum,
            "rows": len(dataset),
            "track": dataset.track,
            "loss_reduction_pct": loss_reduction_pct(history),
        }
    }
    model = GameModel(layout, normaliser, model.values, block_diagonal_potential(model.value_networks()), info)
    return model, history


def _theta_dz_du(model: GameModel) -> torch.Tensor:
    """(3, 4) dz/du of every agent's theta columns."""
    start = model.layout.theta_start
    std = model.normaliser.feature_std[start : start + N_AGENTS * N_THETA].reshape(N_AGENTS, N_THETA)
    return torch.as_tensor(THETA_RANGE[None, :] / std, dtype=torch.float32)


def value_theta_gradients(model: GameModel, z: torch.Tensor) -> torch.Tensor:
    """(B, 3, 4) df_i/du_i: each value network's gradient w.r.t. its own agent's normalised theta."""
    start = model.layout.theta_start
    dz_du = _theta_dz_du(model)
    out = torch.empty(z.shape[0], N_AGENTS, N_THETA)
    for i, net in enumerate(model.values):
        zz = z.detach().clone().requires_grad_(True)
        (grad,) = torch.autograd.grad(net(zz).sum(), zz)
        cols = slice(start + N_THETA * i, start + N_THETA * (i + 1))
        out[:, i] = grad[:, cols] * dz_du[i]
    return out


def _deviate(model: GameModel, z: torch.Tensor, generator: torch.Generator, per_row: int = 1) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Copies of z (repeated per_row times) with one agent's theta resampled: (z, z', agent index)."""
    zr = z.repeat(per_row, 1)
    agent = torch.randint(N_AGENTS, (zr.shape[0],), generator=generator)
    u = torch.rand(zr.shape[0], N_THETA, generator=generator, dtype=torch.float32)
    theta = torch.tensor(THETA_LOW, dtype=torch.float32) + u * torch.tensor(THETA_RANGE, dtype=torch.float32)
    start = model.layout.theta_start
    mean = torch.tensor(model.normaliser.feature_mean, dtype=torch.float32)
    std = torch.tensor(model.normaliser.feature_std, dtype=torch.float32)
    cols = start + agent[:, None] * N_THETA + torch.arange(N_THETA)[None, :]  # (B, 4)
    z_dev = zr.clone()
    z_dev.scatter_(1, cols, (theta - mean[cols]) / std[cols])
    return zr, z_dev, agent


def train_potential(
    model: GameModel,
    dataset: GameDataset,
    iterations: int = 50_000,
    lr: float = 1e-3,
    batch: int = 256,
    seed: int = 0,
    method: str = "gradient",
    log_every: int = 1000,
    optimizer: str = "sgd",
    momentum: float = 0.9,
    log: LogFn | None = None,
) -> tuple[GameModel, FloatArray]:
    """Stage 2 (module doc): train Phi from the block-diagonal warm start of ``model``'s V_i (kept fixed).

    model: from train_value (its normaliser is reused); dataset: training rows (the states x and the thetas);
    method: "gradient" | "finite_difference"; other arguments as train_value. Returns (a new GameModel with
    the trained potential and the run's summary in info["potential"], loss history (iterations,)).
    """
    _check_common(iterations, lr, batch, log_every, optimizer)
    if method not in POTENTIAL_METHODS:
        raise ValueError(f"method must be one of {POTENTIAL_METHODS}, got {method!r}")
    if len(dataset) < 1:
        raise ValueError("train_potential needs at least 1 row")
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    potential = block_diagonal_potential(model.value_networks())
    z = model.normalised_tensor(dataset.features())
    value_params = list(model.values.parameters())
    flags = [p.requires_grad for p in value_params]
    for p in value_params:
        p.requires_grad_(False)
    try:
        start = model.layout.theta_start
        theta_cols = slice(start, start + N_AGENTS * N_THETA)
        dz_du = _theta_dz_du(model)
        target_grads = value_theta_gradients(model, z) if method == "gradient" else None
        opt = _optimizer(potential.parameters(), optimizer, lr, momentum)
        history = np.empty(iterations)
        window = smoothing_window(iterations)
        for k in range(iterations):
            idx = torch.randint(len(dataset), (batch,), generator=generator)
            if target_grads is not None:  # method == "gradient"
                zb = z[idx].clone().requires_grad_(True)
                (grad,) = torch.autograd.grad(potential(zb).sum(), zb, create_graph=True)
                dphi = grad[:, theta_cols].reshape(-1, N_AGENTS, N_THETA) * dz_du
                loss = torch.mean(torch.sum((dphi - target_grads[idx]) ** 2, dim=(1, 2)))
            else:
                zb, zd, agent = _deviate(model, z[idx], generator)
                with torch.no_grad():
                    rows = torch.arange(zb.shape[0])
                    dv = model.value_norm(zb)[rows, agent] - model.value_norm(zd)[rows, agent]
                loss = torch.mean((potential(zb)[:, 0] - potential(zd)[:, 0] - dv) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            history[k] = float(loss.detach())
            if log is not None and (k + 1) % log_every == 0:
                log(k + 1, _smoothed(history, k, window))
    finally:
        for p, flag in zip(value_params, flags):
            p.requires_grad_(flag)
    info = {
        "potential": {
            "method": method,
            "iterations": iterations,
            "lr": lr,
            "batch": batch,
            "seed": seed,
            "optimizer": optimizer,
            "momentum": momentum,
            "rows": len(dataset),
            "loss_reduction_pct": loss_reduction_pct(history),
        }
    }
    return model.with_potential(potential, info), history


def estimate_alpha(model: GameModel, dataset: GameDataset, deviations_per_row: int = 8, seed: int = 0, max_rows: int = 4096) -> AlphaEstimate:
    """alpha on (held-out) rows: for up to max_rows rows (the first ones) and deviations_per_row random
    unilateral deviations each (agent and theta' drawn uniformly, seeded), the mismatch
    |(Phi(x,theta) - Phi(x,theta')) - (V_i(x,theta) - V_i(x,theta'))| [m]; returns max, mean, p95."""
    if len(dataset) < 1 or deviations_per_row < 1:
        raise ValueError("estimate_alpha needs at least one row and one deviation per row")
    generator = torch.Generator().manual_seed(seed)
    rows = dataset.subset(np.arange(min(len(dataset), max_rows)))
    z = model.normalised_tensor(rows.features())
    with torch.no_grad():
        zb, zd, agent = _deviate(model, z, generator, deviations_per_row)
        r = torch.arange(zb.shape[0])
        dv = model.value_norm(zb)[r, agent] - model.value_norm(zd)[r, agent]
        dphi = model.potential_norm(zb) - model.potential_norm(zd)
        gap = (torch.abs(dphi - dv) * model.normaliser.target_scale_m).double().numpy()
    return AlphaEstimate(float(gap.max()), float(gap.mean()), float(np.percentile(gap, 95)), int(gap.size))
