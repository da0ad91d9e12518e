"""A toy GameDataset for smoke tests, benchmarks and examples: NOT a race simulation.

Rows: agent 0 uniform on the lap, agents 1 and 2 at gaps uniform in [-gap_m, gap_m]; d uniform within 80 %
of the half-widths; v = v_ref(s) * U(0.75, 1.0); heading error N(0, 0.02 rad); thetas uniform in Table I.
Target, a smooth closed form with interactions (so that Phi has externalities to learn), over T = 5 s:

    progress_i = T v_i p_vel,i - 0.5 p_amp,i |d_i|
                 - sum_{j != i} 8 (0.5 + p_block,j) [j ahead of i] exp(-(gap_ij / 15)^2 - (d_i - d_j)^2 / 2)

Rows come in episodes of ``rows_per_episode`` consecutive rows (episode ids for the split).
"""

from __future__ import annotations

import numpy as np

from hybrid_planner_ros.game.dataset import GameDataset
from hybrid_planner_ros.game.features import N_AGENTS, N_THETA, make_rows
from hybrid_planner_ros.game.irp import THETA_LOW, THETA_RANGE
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.track import Reference

HORIZON_S = 5.0


def synthetic_dataset(
    ref: Reference, n_rows: int, seed: int = 0, gap_m: float = 40.0, rows_per_episode: int = 10, lookahead_m: float = 50.0
) -> GameDataset:
    """``n_rows`` toy rows on ``ref`` (module doc), drawn from numpy default_rng(seed)."""
    if n_rows < 1:
        raise ValueError(f"n_rows must be >= 1, got {n_rows}")
    rng = np.random.default_rng(seed)
    s0 = rng.uniform(0.0, ref.length_m, n_rows)
    s = np.column_stack([s0, s0 + rng.uniform(-gap_m, gap_m, n_rows), s0 + rng.uniform(-gap_m, gap_m, n_rows)])
    s = np.mod(s, ref.length_m)
    w_l, w_r = ref.interp(ref.w_left_m, s), ref.interp(ref.w_right_m, s)
    d = rng.uniform(-0.8, 0.8, s.shape) * np.where(rng.uniform(size=s.shape) < 0.5, w_l, w_r)
    d = np.clip(d, -0.8 * w_r, 0.8 * w_l)
    v = ref.interp(ref.v_ref_mps, s) * rng.uniform(0.75, 1.0, s.shape)
    psi = rng.normal(0.0, 0.02, s.shape)
    theta = THETA_LOW + rng.uniform(size=(n_rows, N_AGENTS, N_THETA)) * THETA_RANGE
    progress = HORIZON_S * v * theta[:, :, 0] - 0.5 * theta[:, :, 1] * np.abs(d)
    for i in range(N_AGENTS):
        for j in range(N_AGENTS):
            if i == j:
                continue
            gap = wrap_gap(s[:, j] - s[:, i], ref.length_m)
            ahead = gap > 0.0
            progress[:, i] -= 8.0 * (0.5 + theta[:, j, 3]) * ahead * np.exp(-((gap / 15.0) ** 2) - 0.5 * (d[:, i] - d[:, j]) ** 2)
    episode = np.arange(n_rows) // max(1, rows_per_episode)
    rows = make_rows(ref, s, d, v, psi, theta, progress, lookahead_m, episode)
    return GameDataset.from_rows(rows, ref.name, ref.length_m, lookahead_m)
