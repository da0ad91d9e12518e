"""Online inference: theta* = argmax_theta Phi(x_t, theta) by projected gradient ascent, then the IRP.

The ascent runs on u in [0, 1]^4 (theta = THETA_LOW + u * THETA_RANGE) of the ego (agent 0), or on all three
agents' u jointly (AscentConfig.joint, alpha-RACER's way; only the ego's result is applied). With g the
normalised potential (Phi = 3 c + k g, model module doc) and eta the step size:

    step_k  = eta_k * grad_u g(u_k)                       (normalise_step=False)
    step_k  = eta_k * grad_u g(u_k) / ||grad_u g(u_k)||   (normalise_step=True, the default: scale-free)
    u_k+1   = clip(u_best + step_k, 0, 1)                  (projection onto the box)
    accept if g(u_k+1) >= g(u_best), else keep u_best and halve eta (backtracking)

It stops after max_iterations steps (the paper's budget: 20) or when ||u_k+1 - u_best||_2 < tol, starts from
the previous solution (warm start), and returns the best point seen, so Phi(theta*) >= Phi(theta_start).

Backends: "numpy" (default) evaluates the MLP and its input gradient by hand with the weights extracted once
(float32): forward a_l = W_l h_l-1 + b_l, h_l = relu(a_l); backward g_L = w_out, g_l-1 = (g_l * [a_l > 0]) W_l;
only the first layer's theta columns change during the ascent, so W_1 z is updated by a rank-4 (or 12) term.
"torch" uses autograd on the same network, for comparison (several times slower at batch size 1).

The opponents' thetas are unknown online: opponent_thetas (default the middle of the ranges) fill them; with
fewer than two opponents the empty seats hold a phantom car far_gap_m behind the ego at its speed on the race
line; with more, the two nearest (by |wrapped gap|) enter Phi, while every opponent in range shapes the IRP.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.game.compiled import compiled_ascent
from hybrid_planner_ros.game.features import N_AGENTS, N_THETA, state_features
from hybrid_planner_ros.game.irp import (
    THETA_HIGH,
    THETA_LOW,
    THETA_RANGE,
    AgentState,
    IRPConfig,
    IRPPath,
    Theta,
    build_irp,
    load_irp_config,
    wrap_gap,
)
from hybrid_planner_ros.game.potential import PotentialWeights
from hybrid_planner_ros.settings import check_fields, load_section, setting
from hybrid_planner_ros.track import Reference

if TYPE_CHECKING:
    from hybrid_planner_ros.game.model import GameModel

FloatArray = NDArray[np.float64]
BACKENDS = ("compiled", "numpy", "torch")


@dataclass(frozen=True)
class AscentConfig:
    """Settings of the projected gradient ascent (module doc); values in config/irp_inference.yaml
    (``ascent``). ``irp``: the IRP built from theta* (None: config/irp_inference.yaml's ``irp``)."""

    max_iterations: int = setting("gradient-ascent iterations at most (the paper's budget: 20)", "", 0, 1000)
    step_size: float = setting("eta: step length in the normalised theta cube", "", 1e-6, 1.0)
    tol: float = setting("stop when a step moves theta less than this; 0 = never early", "", 0.0, 1.0)
    normalise_step: bool = setting("step along the unit gradient (scale-free) instead of eta * gradient")
    joint: bool = setting("ascend all three seats' theta jointly and apply the ego's")
    backend: str = setting(
        "'compiled' (game/compiled.py), 'numpy' (hand-written MLP gradient, its reference) or 'torch' (autograd)", "", choices=BACKENDS
    )
    far_gap_m: float = setting("an empty seat holds a phantom car this far behind the ego", "m", 1.0, 10000.0)
    irp: IRPConfig | None = None

    def __post_init__(self) -> None:
        check_fields(self, "AscentConfig")
        if self.irp is None:
            object.__setattr__(self, "irp", load_irp_config())


def load_ascent_config(path=None) -> AscentConfig:
    """AscentConfig from config/irp_inference.yaml (``ascent``; its IRP from ``irp``), ``path``'s keys laid over both."""
    return replace(load_section(AscentConfig, "irp_inference", "ascent", path), irp=load_irp_config(path))


class SolveResult(NamedTuple):
    """theta: the ego's Theta*; phi: Phi(x, theta*) [m]; iterations: ascent steps taken; irp: the IRPPath
    for theta*; thetas: (3, 4) all seats' theta at the solution (warm start of a joint ascent)."""

    theta: Theta
    phi: float
    iterations: int
    irp: IRPPath
    thetas: FloatArray


class NumpyPotential:
    """The potential network as float32 numpy arrays, with its input gradient (module doc); from a GameModel
    or from its PotentialWeights (game/potential.py), which give the same arrays."""

    def __init__(self, model: "GameModel | PotentialWeights") -> None:
        if not isinstance(model, PotentialWeights):
            model = PotentialWeights.from_model(model)
        self.weights = list(model.weights)
        self.biases = list(model.biases)
        self.w_out = self.weights[-1][0].copy()
        self.b_out = float(self.biases[-1][0])
        norm = model.normaliser
        self.mean, self.std = norm.feature_mean, norm.feature_std
        self.offset_m = N_AGENTS * norm.target_offset_m
        self.scale_m = norm.target_scale_m
        start = model.layout.theta_start
        self.theta_cols = np.arange(start, start + N_AGENTS * N_THETA)
        # dz/du of every theta column: z = (low + u * range - mean) / std.
        self.dz_du = np.tile(THETA_RANGE, N_AGENTS) / self.std[self.theta_cols]
        self.w1_u = (self.weights[0][:, self.theta_cols] * self.dz_du[None, :]).astype(np.float32)
        self.transposed = [np.ascontiguousarray(w.T) for w in self.weights[1:3]]  # the compiled forward walks rows
        self._columns: dict[tuple[int, ...], tuple[NDArray[np.int64], NDArray[np.float32]]] = {}

    def _ascent_columns(self, agents: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """The u columns of ``agents`` and W1u's columns for them (contiguous), made once per set of agents."""
        key = tuple(int(a) for a in agents)
        if key not in self._columns:
            cols = (agents[:, None] * N_THETA + np.arange(N_THETA)[None, :]).ravel()
            self._columns[key] = cols, np.ascontiguousarray(self.w1_u[:, cols])
        return self._columns[key]

    def forward_gradient(self, z: FloatArray) -> tuple[float, FloatArray]:
        """g(z) and dg/dz (width,) for one normalised feature vector z (width,), float64 results."""
        acts = [z.astype(np.float32)]
        pre = []
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            a = w @ acts[-1] + b
            pre.append(a)
            acts.append(np.maximum(a, 0.0))
        value = float(self.w_out @ acts[-1] + self.b_out)
        grad = self.w_out
        for w, a in zip(reversed(self.weights[:-1]), reversed(pre)):
            grad = (grad * (a > 0.0)) @ w
        return value, grad.astype(np.float64)

    def ascent(self, z0: FloatArray, u0: FloatArray, agents: NDArray[np.int64], config: AscentConfig) -> tuple[FloatArray, float, int]:
        """Projected ascent on the u of ``agents`` from u0 (3, 4); z0: the normalised features at u0.
        Returns (u (3, 4), g at u, steps)."""
        cols, w1u = self._ascent_columns(agents)
        w1, b1 = self.weights[0], self.biases[0]
        (w2, w3), (b2, b3) = self.weights[1:3], self.biases[1:3]
        w_out, b_out = self.w_out, self.b_out
        a1_base = w1 @ z0.astype(np.float32) + b1
        u_start = u0.ravel()[cols].copy()
        if config.backend == "compiled":
            u_best, g_best, steps = compiled_ascent(
                u_start,
                a1_base,
                w1u,
                self.transposed[0],
                b2,
                w3,
                self.transposed[1],
                b3,
                w_out,
                b_out,
                config.max_iterations,
                config.step_size,
                config.tol,
                config.normalise_step,
            )
            u_out = u0.copy().ravel()
            u_out[cols] = u_best
            return u_out.reshape(N_AGENTS, N_THETA), g_best, steps

        def evaluate(u: FloatArray, need_grad: bool) -> tuple[float, FloatArray | None]:
            a1 = a1_base + w1u @ (u - u_start).astype(np.float32)
            h1 = np.maximum(a1, 0.0)
            a2 = w2 @ h1 + b2
            h2 = np.maximum(a2, 0.0)
            a3 = w3 @ h2 + b3
            value = float(w_out @ np.maximum(a3, 0.0) + b_out)
            if not need_grad:
                return value, None
            g = ((w_out * (a3 > 0.0)) @ w3) * (a2 > 0.0)
            g = ((g @ w2) * (a1 > 0.0)) @ w1u
            return value, g.astype(np.float64)

        u_best, steps = _projected_ascent(evaluate, u_start, config)
        u_out = u0.copy().ravel()
        u_out[cols] = u_best[0]
        return u_out.reshape(N_AGENTS, N_THETA), u_best[1], steps


def _projected_ascent(evaluate, u_start: FloatArray, config: AscentConfig) -> tuple[tuple[FloatArray, float], int]:
    """The ascent loop of the module doc on a flat u; ``evaluate(u, need_grad) -> (g, grad or None)``."""
    u_best = np.clip(u_start, 0.0, 1.0)
    g_best, grad = evaluate(u_best, config.max_iterations > 0)
    eta = config.step_size
    steps = 0
    while steps < config.max_iterations:
        if config.normalise_step:
            norm = float(np.sqrt(grad @ grad))
            step = eta * grad / norm if norm > 0.0 else np.zeros_like(grad)
        else:
            step = eta * grad
        u_new = np.clip(u_best + step, 0.0, 1.0)
        if float(np.sqrt(np.sum((u_new - u_best) ** 2))) < config.tol or not np.any(u_new != u_best):
            break
        steps += 1
        g_new, grad_new = evaluate(u_new, steps < config.max_iterations)
        if g_new >= g_best:
            u_best, g_best, grad = u_new, g_new, grad_new
        else:
            eta *= 0.5
    return (u_best, g_best), steps


def _torch_ascent(
    model: "GameModel", z0: FloatArray, u0: FloatArray, agents: NDArray[np.int64], config: AscentConfig
) -> tuple[FloatArray, float, int]:
    """The same ascent with torch autograd through model.potential (comparison backend)."""
    import torch  # only this backend needs it: the node's start-up does not pay for it (game/potential.py)

    start = model.layout.theta_start
    cols = (agents[:, None] * N_THETA + np.arange(N_THETA)[None, :]).ravel()
    feature_cols = torch.as_tensor(start + cols)
    dz_du = torch.as_tensor(np.tile(THETA_RANGE, N_AGENTS)[cols] / model.normaliser.feature_std[start + cols], dtype=torch.float32)
    z_base = torch.as_tensor(z0, dtype=torch.float32)
    u_start = u0.ravel()[cols].copy()
    u_start_t = torch.as_tensor(u_start, dtype=torch.float32)

    def evaluate(u: FloatArray, need_grad: bool) -> tuple[float, FloatArray | None]:
        u_t = torch.as_tensor(u, dtype=torch.float32).requires_grad_(need_grad)
        z = z_base.index_add(0, feature_cols, (u_t - u_start_t) * dz_du)
        with torch.set_grad_enabled(need_grad):
            out = model.potential(z[None, :])[0, 0]
        if not need_grad:
            return float(out), None
        (grad,) = torch.autograd.grad(out, u_t)
        return float(out.detach()), grad.double().numpy()

    params = list(model.potential.parameters())
    flags = [p.requires_grad for p in params]
    for p in params:
        p.requires_grad_(False)
    try:
        u_best, steps = _projected_ascent(evaluate, u_start, config)
    finally:
        for p, flag in zip(params, flags):
            p.requires_grad_(flag)
    u_out = u0.copy().ravel()
    u_out[cols] = u_best[0]
    return u_out.reshape(N_AGENTS, N_THETA), u_best[1], steps


_NUMPY_CACHE: "weakref.WeakKeyDictionary[GameModel | PotentialWeights, NumpyPotential]" = weakref.WeakKeyDictionary()


def check_model(model: object, allow_none: bool = False) -> None:
    """ValueError unless ``model`` is a GameModel or PotentialWeights (or None where allowed); never imports torch
    for PotentialWeights."""
    if isinstance(model, PotentialWeights) or (allow_none and model is None):
        return
    from hybrid_planner_ros.game.model import GameModel

    if not isinstance(model, GameModel):
        kinds = "a GameModel, PotentialWeights" + (" or None" if allow_none else "")
        raise ValueError(f"model must be {kinds}, got {type(model).__name__}")


def numpy_potential(model: "GameModel | PotentialWeights") -> NumpyPotential:
    """The numpy copy of ``model``'s potential, extracted on first use and cached per model object.
    (Training returns new GameModel objects; after changing weights in place, call NumpyPotential(model).)"""
    cached = _NUMPY_CACHE.get(model)
    if cached is None:
        cached = NumpyPotential(model)
        _NUMPY_CACHE[model] = cached
    return cached


def seat_agents(ref: Reference, ego: AgentState, opponents: Sequence[AgentState], far_gap_m: float) -> list[AgentState]:
    """The three seats of the joint state: the ego, then the two nearest opponents (|wrapped gap|), phantoms
    (far_gap_m behind the ego, on the race line, at its speed) where there are fewer."""
    order = sorted(range(len(opponents)), key=lambda k: abs(float(wrap_gap(opponents[k].s_m - ego.s_m, ref.length_m))))
    seats = [ego] + [opponents[k] for k in order[: N_AGENTS - 1]]
    while len(seats) < N_AGENTS:
        seats.append(AgentState(ego.s_m - far_gap_m, 0.0, ego.v_mps, 0.0))
    return seats


_MIDDLE = Theta.middle().as_array()


def _start_thetas(theta_prev: Theta | FloatArray | None, opponent_thetas: Sequence[Theta] | None) -> FloatArray:
    thetas = np.tile(_MIDDLE, (N_AGENTS, 1))
    if opponent_thetas is not None:
        if len(opponent_thetas) > N_AGENTS - 1:
            raise ValueError(f"opponent_thetas: at most {N_AGENTS - 1}, got {len(opponent_thetas)}")
        for k, th in enumerate(opponent_thetas):
            thetas[k + 1] = th.as_array()
    if isinstance(theta_prev, Theta):
        thetas[0] = theta_prev.as_array()
    elif theta_prev is not None:
        array = np.asarray(theta_prev, dtype=np.float64)
        if array.shape != (N_AGENTS, N_THETA):
            raise ValueError(f"theta_prev must be a Theta or a ({N_AGENTS}, {N_THETA}) array, got shape {array.shape}")
        thetas = np.array([Theta.from_array(row).as_array() for row in array])
    return thetas


def solve(
    model: "GameModel | PotentialWeights",
    ref: Reference,
    ego: AgentState,
    opponents: Sequence[AgentState],
    theta_prev: Theta | FloatArray | None = None,
    config: AscentConfig | None = None,
    opponent_thetas: Sequence[Theta] | None = None,
) -> SolveResult:
    """theta* for the ego by ascent on Phi, and the IRP built from it.

    model: a trained GameModel, or its PotentialWeights (the same theta*; the torch backend then reads the
    model file); ref: the race-line reference; ego, opponents: Frenet states now (opponents
    may be empty); theta_prev: the previous solution (Theta of the ego, or the (3, 4) SolveResult.thetas of a
    joint ascent), None starts at the middle of the ranges; opponent_thetas: the opponents' assumed thetas
    for the seats in seat order (default middle; ignored when theta_prev is a (3, 4) array).
    Returns SolveResult(theta, phi [m], iterations, irp, thetas).
    """
    check_model(model)
    config = config if config is not None else load_ascent_config()
    seats = seat_agents(ref, ego, opponents, config.far_gap_m)
    thetas = _start_thetas(theta_prev, opponent_thetas)
    rows = np.array([[a.s_m, a.d_m, a.v_mps, a.heading_err_rad] for a in seats]).T
    x0 = state_features(ref, rows[0], rows[1], rows[2], rows[3], thetas, model.layout.lookahead_m)
    z0 = model.normaliser.normalise(x0)
    u0 = (thetas - THETA_LOW) / THETA_RANGE
    agents = np.arange(N_AGENTS) if config.joint else np.array([0])
    if config.backend in ("numpy", "compiled"):
        u, g, steps = numpy_potential(model).ascent(z0, u0, agents, config)
    else:
        u, g, steps = _torch_ascent(model.game_model() if isinstance(model, PotentialWeights) else model, z0, u0, agents, config)
    thetas_out = np.clip(THETA_LOW + u * THETA_RANGE, THETA_LOW, THETA_HIGH)
    theta = Theta.of_clipped(thetas_out[0].tolist())  # clipped onto the ranges above
    phi = N_AGENTS * model.normaliser.target_offset_m + model.normaliser.target_scale_m * g
    return SolveResult(theta, float(phi), steps, build_irp(ref, ego, opponents, theta, config.irp), thetas_out)
