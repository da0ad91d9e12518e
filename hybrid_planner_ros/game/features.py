"""Joint state features of three agents (after alpha-RACER) and their z-score normaliser.

Ordering is fixed: agent 0 is "me" (the ego online, the car whose strategy is optimised), agents 1 and 2
the others. Every value network V_i reads the same joint vector and predicts agent i's progress, so no
permutation or one-hot is needed: seat i simply has its own network, and the potential Phi reads the same
vector. For data from symmetric simulations the caller may add rows with permuted agents (augmentation).

Feature vector (width 30, FeatureLayout.names gives the names):

    gap_01, gap_02, gap_12      wrap(s_j - s_i) to [-L/2, L/2)  [m]
    d_0, d_1, d_2               lateral offsets from the race line  [m]
    v_0, v_1, v_2               speeds  [m/s]
    psi_0, psi_1, psi_2         heading errors to the race line  [rad]
    kappa_0 .. kappa_2          race-line curvature at each car  [1/m]
    kappa_ahead_0 .. _2         race-line curvature lookahead_m ahead of each car  [1/m]
    theta_a_{p_vel,p_amp,p_decay,p_block}, a = 0, 1, 2   every agent's theta in its own units

alpha-RACER also feeds v_y and yaw rate; the planner's Frenet states do not carry them, so they are left out.
All inputs are z-scored with the mean and std of the value-training data (Normaliser, stored with the model).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hybrid_planner_ros.game.irp import THETA_HIGH, THETA_LOW, THETA_NAMES
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.track import Reference

FloatArray = NDArray[np.float64]

N_AGENTS = 3
N_THETA = len(THETA_NAMES)
PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (0, 2), (1, 2))
# Per-agent quantities of a data row, each of shape (B, N_AGENTS); "theta" is (B, N_AGENTS, 4).
ROW_AGENT_KEYS: tuple[str, ...] = ("s_m", "d_m", "v_mps", "heading_err_rad", "kappa_1pm", "kappa_ahead_1pm")
ROW_KEYS: tuple[str, ...] = ROW_AGENT_KEYS + ("theta", "progress_m", "episode")
_THETA_SLACK = 1e-6


@dataclass(frozen=True)
class FeatureLayout:
    """Names and positions of the joint features (module doc); lookahead_m [m] for kappa_ahead."""

    n_agents: int = N_AGENTS
    lookahead_m: float = 50.0

    def __post_init__(self) -> None:
        if self.n_agents != N_AGENTS:
            raise ValueError(f"FeatureLayout.n_agents must be {N_AGENTS} (pairwise gaps of 3 cars), got {self.n_agents}")
        if not (isinstance(self.lookahead_m, (int, float)) and np.isfinite(self.lookahead_m) and self.lookahead_m >= 0):
            raise ValueError(f"FeatureLayout.lookahead_m must be a finite number >= 0, got {self.lookahead_m!r}")
        object.__setattr__(self, "lookahead_m", float(self.lookahead_m))

    @property
    def names(self) -> tuple[str, ...]:
        agents = range(self.n_agents)
        names = [f"gap_{i}{j}" for i, j in PAIRS]
        for prefix in ("d", "v", "psi", "kappa", "kappa_ahead"):
            names += [f"{prefix}_{a}" for a in agents]
        names += [f"theta_{a}_{p}" for a in agents for p in THETA_NAMES]
        return tuple(names)

    @property
    def width(self) -> int:
        return len(self.names)

    @property
    def theta_start(self) -> int:
        """Column of theta_0_p_vel; agent a's theta occupies theta_start + 4 a .. + 4."""
        return 3 + 5 * self.n_agents

    def theta_columns(self, agent: int) -> slice:
        """Columns of agent ``agent``'s theta in the feature vector."""
        if not 0 <= agent < self.n_agents:
            raise ValueError(f"agent must be in [0, {self.n_agents}), got {agent}")
        start = self.theta_start + N_THETA * agent
        return slice(start, start + N_THETA)

    def to_dict(self) -> dict:
        return {"n_agents": self.n_agents, "lookahead_m": self.lookahead_m, "names": list(self.names)}

    @classmethod
    def from_dict(cls, data: Mapping) -> "FeatureLayout":
        layout = cls(int(data["n_agents"]), float(data["lookahead_m"]))
        if "names" in data and tuple(data["names"]) != layout.names:
            raise ValueError("feature names differ from this version's layout")
        return layout


@dataclass(frozen=True)
class Normaliser:
    """z-score of the features and the affine map of the progress targets.

    x_norm = (x - feature_mean) / feature_std, (width,) each; progress [m] = target_offset_m +
    target_scale_m * y_norm, one offset and scale shared by all agents, so that a sum of value networks
    stays a sum after scaling (Phi_0 = sum_i V_i holds in metres too, with offset N_AGENTS * target_offset_m).
    """

    feature_mean: FloatArray
    feature_std: FloatArray
    target_offset_m: float = 0.0
    target_scale_m: float = 1.0

    def __post_init__(self) -> None:
        mean = np.array(self.feature_mean, dtype=np.float64)
        std = np.array(self.feature_std, dtype=np.float64)
        if mean.ndim != 1 or mean.shape != std.shape:
            raise ValueError(f"Normaliser mean and std must be 1-D of the same size, got {mean.shape} and {std.shape}")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(std)) and np.all(std > 0.0)):
            raise ValueError("Normaliser mean must be finite and std finite and > 0")
        if not (np.isfinite(self.target_offset_m) and np.isfinite(self.target_scale_m) and self.target_scale_m > 0.0):
            raise ValueError(f"Normaliser target scale must be finite and > 0, got {self.target_scale_m}")
        mean.setflags(write=False)
        std.setflags(write=False)
        object.__setattr__(self, "feature_mean", mean)
        object.__setattr__(self, "feature_std", std)
        object.__setattr__(self, "target_offset_m", float(self.target_offset_m))
        object.__setattr__(self, "target_scale_m", float(self.target_scale_m))

    @property
    def width(self) -> int:
        return int(self.feature_mean.size)

    @classmethod
    def fit(cls, features: FloatArray, targets_m: FloatArray, min_std: float = 1e-6) -> "Normaliser":
        """Mean and std per feature column (std below ``min_std`` -> 1) and of all targets together."""
        x = np.asarray(features, dtype=np.float64)
        y = np.asarray(targets_m, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < 2:
            raise ValueError(f"features must be (B, width) with B >= 2, got shape {x.shape}")
        std = x.std(axis=0)
        std = np.where(std < min_std, 1.0, std)
        y_std = float(y.std())
        return cls(x.mean(axis=0), std, float(y.mean()), y_std if y_std >= min_std else 1.0)

    @classmethod
    def identity(cls, width: int) -> "Normaliser":
        return cls(np.zeros(width), np.ones(width))

    def normalise(self, features: FloatArray) -> FloatArray:
        x = np.asarray(features, dtype=np.float64)
        if x.shape[-1] != self.width:
            raise ValueError(f"features have width {x.shape[-1]}, the normaliser {self.width}")
        return (x - self.feature_mean) / self.feature_std

    def to_dict(self) -> dict:
        return {
            "feature_mean": self.feature_mean.tolist(),
            "feature_std": self.feature_std.tolist(),
            "target_offset_m": self.target_offset_m,
            "target_scale_m": self.target_scale_m,
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> "Normaliser":
        return cls(np.asarray(data["feature_mean"]), np.asarray(data["feature_std"]), float(data["target_offset_m"]), float(data["target_scale_m"]))


def _agent_array(name: str, value: ArrayLike, batch: int | None = None) -> FloatArray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric") from None
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != N_AGENTS:
        raise ValueError(f"{name} must have shape (B, {N_AGENTS}) or ({N_AGENTS},), got {np.shape(value)}")
    if batch is not None and array.shape[0] != batch:
        raise ValueError(f"{name} has {array.shape[0]} rows, expected {batch}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def _theta_array(value: ArrayLike, batch: int) -> FloatArray:
    array = np.array(value, dtype=np.float64)
    if array.ndim == 2:
        array = array[None]
    if array.shape != (batch, N_AGENTS, N_THETA):
        raise ValueError(f"thetas must have shape (B, {N_AGENTS}, {N_THETA}) or ({N_AGENTS}, {N_THETA}), got {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise ValueError("thetas must be finite")
    if np.any(array < THETA_LOW - _THETA_SLACK) or np.any(array > THETA_HIGH + _THETA_SLACK):
        raise ValueError(f"thetas must be inside the Table I ranges {THETA_LOW.tolist()} .. {THETA_HIGH.tolist()}")
    return np.clip(array, THETA_LOW, THETA_HIGH)


def curvature_at(ref: Reference, s_m: FloatArray, lookahead_m: float) -> tuple[FloatArray, FloatArray]:
    """Race-line curvature [1/m] at ``s_m`` and at ``s_m + lookahead_m`` (any shape, periodic)."""
    s = np.asarray(s_m, dtype=np.float64)
    return ref.interp(ref.kappa_1pm, s), ref.interp(ref.kappa_1pm, s + lookahead_m)


def make_rows(
    ref: Reference,
    agents_s: FloatArray,
    agents_d: FloatArray,
    agents_v: FloatArray,
    agents_heading_err: FloatArray,
    thetas: FloatArray,
    progress_targets: FloatArray,
    lookahead_m: float = 50.0,
    episode: NDArray[np.int64] | None = None,
) -> dict[str, NDArray]:
    """Data rows for GameDataset from simulated joint states, one row per (state, theta) sample.

    agents_s, agents_d, agents_v, agents_heading_err: (B, 3) or (3,) Frenet s [m], d [m], speed [m/s] and
    heading error [rad] of the three agents (fixed order, agent 0 first); thetas: (B, 3, 4) or (3, 4) each
    agent's theta in THETA_NAMES order, inside the Table I ranges; progress_targets: (B, 3) or (3,) each
    agent's penalised progress [m] over the value horizon; lookahead_m: distance of kappa_ahead [m];
    episode: optional (B,) integer episode ids (default -1), used to split by episode.
    Returns a dict with ROW_KEYS: the six per-agent arrays (B, 3) (kappa added from ``ref``), "theta"
    (B, 3, 4), "progress_m" (B, 3), "episode" (B,) int64.
    """
    s = _agent_array("agents_s", agents_s)
    batch = s.shape[0]
    d = _agent_array("agents_d", agents_d, batch)
    v = _agent_array("agents_v", agents_v, batch)
    psi = _agent_array("agents_heading_err", agents_heading_err, batch)
    progress = _agent_array("progress_targets", progress_targets, batch)
    theta = _theta_array(thetas, batch)
    if np.any(v < 0.0):
        raise ValueError("agents_v must be >= 0")
    if episode is None:
        episodes = np.full(batch, -1, dtype=np.int64)
    else:
        episodes = np.asarray(episode).astype(np.int64).reshape(-1)
        if episodes.shape != (batch,):
            raise ValueError(f"episode must have shape ({batch},), got {np.shape(episode)}")
    kappa, kappa_ahead = curvature_at(ref, s, lookahead_m)
    return {
        "s_m": s,
        "d_m": d,
        "v_mps": v,
        "heading_err_rad": psi,
        "kappa_1pm": kappa,
        "kappa_ahead_1pm": kappa_ahead,
        "theta": theta,
        "progress_m": progress,
        "episode": episodes,
    }


def features_from_rows(rows: Mapping[str, NDArray], length_m: float) -> FloatArray:
    """Joint features (B, 30) (module doc order) of data rows; length_m: lap length [m] for the gap wrap."""
    s = np.asarray(rows["s_m"], dtype=np.float64)
    gaps = np.stack([wrap_gap(s[:, j] - s[:, i], length_m) for i, j in PAIRS], axis=1)
    theta = np.asarray(rows["theta"], dtype=np.float64).reshape(s.shape[0], N_AGENTS * N_THETA)
    parts = [gaps] + [np.asarray(rows[k], dtype=np.float64) for k in ("d_m", "v_mps", "heading_err_rad", "kappa_1pm", "kappa_ahead_1pm")]
    return np.concatenate(parts + [theta], axis=1)


_PAIR_FIRST = np.array([i for i, _ in PAIRS])
_PAIR_SECOND = np.array([j for _, j in PAIRS])


def state_features(
    ref: Reference, s_m: FloatArray, d_m: FloatArray, v_mps: FloatArray, heading_err_rad: FloatArray, thetas: FloatArray, lookahead_m: float
) -> FloatArray:
    """The joint features (30,) of one state whose inputs are already checked (the game step's seats: (3,) each,
    thetas (3, 4) inside the ranges): the arithmetic of ``joint_features``, the same bits, without its checks
    and per-key arrays (a tenth of the game step)."""
    kappa = ref.interp(ref.kappa_1pm, np.concatenate([s_m, s_m + lookahead_m]))
    gaps = wrap_gap(s_m[_PAIR_SECOND] - s_m[_PAIR_FIRST], ref.length_m)
    return np.concatenate([gaps, d_m, v_mps, heading_err_rad, kappa, thetas.ravel()])


def joint_features(
    ref: Reference,
    agents_s: FloatArray,
    agents_d: FloatArray,
    agents_v: FloatArray,
    agents_heading_err: FloatArray,
    thetas: FloatArray,
    layout: FeatureLayout = FeatureLayout(),
) -> FloatArray:
    """Joint features (B, 30) straight from agent states (shapes as make_rows), kappa looked up in ``ref``."""
    batch = _agent_array("agents_s", agents_s).shape[0]
    rows = make_rows(ref, agents_s, agents_d, agents_v, agents_heading_err, thetas, np.zeros((batch, N_AGENTS)), layout.lookahead_m)
    return features_from_rows(rows, ref.length_m)
