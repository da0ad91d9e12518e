"""Opponent prediction in the race-line Frenet frame, vectorised over opponents.

Two speed models (``SpeedModel``) for s(t):

- CONSTANT: the Frenet speed is held,          s(t) = s0 + s_dot0 t;
- RACELINE: the car keeps its ratio to the race line's speed profile,
                                               ds/dt = r v_ref(s),  r = s_dot0 / v_ref(s0),
  integrated with ``substeps`` midpoint (RK2) steps per sample.

and one lateral model for d(t), with the time constant tau = ``lateral_time_constant_s``:

    d(t) = d0 + d_dot0 tau (1 - exp(-t / tau)),   tau = 0: d(t) = d0 (the offset held),

a lateral move that goes on at first and dies out (a car rejoining the line or moving over to block does not
cross the track), kept between the track's edges at s(t) (or where the car already is, when it is beyond one).
The offset held (tau = 0) is blind to a car that is moving across: the cars that then ran into the ego
had been predicted to stay where they were (docs/evaluation.md).

With ``lateral_bounds`` 'track' the bounds are the track's at s(t), ``edge_clearance_m`` inside the edges,
for the held offset too (a car already beyond keeps only its present excess): the offset is from the race
line, which crosses the track in a chicane, so an offset held through one would leave the track where the
car must in fact turn back towards the line ('edges' keeps such a car where it is, off the track).

With ``track_hold_offset_m`` > 0 a car at least that far off the race line is predicted to hold its place
on the track instead of its offset from the race line (the centre line's shift relative to the race line,
c = (w_l - w_r) / 2, is added; a car less far off gets that share of it, one on the line follows the line).

Samples are at t_k = k dt, k = 1..n_steps (dt = horizon / n_steps, the planner's grid), with t = 0 prepended
when ``include_start`` is set. s is wrapped into [0, lap length); the planner's ``Predictions`` unwraps it
before interpolating. No clock is read: times are relative to the states given.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numba import njit
from numpy.typing import NDArray

from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.planning.types import Predictions
from hybrid_planner_ros.settings import check_fields, load_section, setting
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.track.reference import ReferenceAt

FloatArray = NDArray[np.float64]


LATERAL_BOUNDS = ("edges", "track")


class SpeedModel(str, Enum):
    """How an opponent's speed evolves over the prediction horizon."""

    CONSTANT = "constant"  # Frenet speed s_dot held
    RACELINE = "raceline"  # s_dot = (s_dot0 / v_ref(s0)) v_ref(s): follows the race line's speed profile


@dataclass(frozen=True)
class PredictionConfig:
    """Horizon and speed model of the opponent prediction; values in config/opponent_prediction.yaml
    (``prediction``), which the node and the simulator both read."""

    horizon_s: float = setting("prediction horizon (the planner's)", "s", 0.1, 20.0)
    n_steps: int = setting("samples over the horizon, at dt .. T", "", 1, 500)
    speed_model: SpeedModel = setting(
        "'constant' Frenet speed, or 'raceline': keep the ratio to v_ref(s)", "", choices=tuple(m.value for m in SpeedModel)
    )
    include_start: bool = setting("prepend the sample at t = 0 (the current state)")
    substeps: int = setting("RK2 steps per sample of the 'raceline' model", "", 1, 100)
    min_v_ref_mps: float = setting("floor of v_ref in the speed ratio (avoids a division by ~0)", "m/s", 0.01, 100.0)
    lateral_time_constant_s: float = setting("tau of the lateral model d0 + d_dot0 tau (1 - exp(-t/tau)); 0 = d held", "s", 0.0, 10.0)
    lateral_bounds: str = setting(
        "'edges': inside the edges at s(t) or no further out than d0, with a lateral speed only; "
        "'track': edge_clearance_m inside the edges at s(t), always, beyond only by the excess now",
        "",
        choices=LATERAL_BOUNDS,
    )
    edge_clearance_m: float = setting("with lateral_bounds 'track': the predicted centre stays this far inside the edges", "m", 0.0, 10.0)
    speed_ratio_time_constant_s: float = setting(
        "'raceline' model: the ratio r to v_ref relaxes to 1 with this time constant, r(t) = 1 + (r0 - 1) exp(-t / tau); 0 = r held",
        "s",
        0.0,
        100.0,
    )
    follow_gap_m: float = setting(
        "a car predicted to close on a car ahead of it in its lane keeps at least this gap along s (no pass-through); 0 = off",
        "m",
        0.0,
        100.0,
    )
    brake_hold_s: float = setting(
        "a car measured braking (s_ddot < 0) is predicted no faster than if it kept that deceleration for this long "
        "and then held its speed (it stops at 0); 0 = off",
        "s",
        0.0,
        20.0,
    )
    track_hold_offset_m: float = setting(
        "a car this far (or more) off the race line holds its place on the track, not its offset "
        "from the race line (the shift of the centre line is added; less off: that share of it); 0 = off",
        "m",
        0.0,
        20.0,
    )

    def __post_init__(self) -> None:
        try:
            check_fields(self, "prediction")
        except ConfigError as err:
            raise ValueError(str(err)) from None

    @property
    def dt_s(self) -> float:
        return self.horizon_s / self.n_steps

    def times_s(self) -> FloatArray:
        """The sample times (n_pred,) [s]: dt .. T, or 0 .. T with include_start."""
        first = 0 if self.include_start else 1
        return np.arange(first, self.n_steps + 1, dtype=np.float64) * self.dt_s


@dataclass(frozen=True)
class OpponentPrediction:
    """Predicted motion of n_opp cars, arrays (n_opp, n_pred) except t_s (n_pred,).

    t_s [s] relative to now; s_m [m] in [0, lap) and d_m [m] in the race-line frame; s_dot_mps [m/s] the
    Frenet speed; x_m, y_m [m] map positions; v_mps [m/s] the map-frame speed,
    v = sqrt((s_dot (1 - kappa(s) d))^2 + d_dot^2) with d_dot(t) = d_dot0 exp(-t / tau) (0 with d held).
    """

    t_s: FloatArray
    s_m: FloatArray
    d_m: FloatArray
    s_dot_mps: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    v_mps: FloatArray

    @property
    def n_opponents(self) -> int:
        return int(self.s_m.shape[0])

    def to_predictions(self, indices: NDArray[np.int64] | list[int] | None = None) -> Predictions:
        """The planner's ``Predictions`` for the rows ``indices`` (None: all), sharing the time stamps."""
        rows = np.arange(self.n_opponents) if indices is None else np.asarray(indices, dtype=np.int64)
        if rows.size == 0:
            return Predictions.empty()
        if self.t_s.size < 2:
            raise ValueError("the planner needs at least 2 prediction samples (n_steps >= 2 or include_start)")
        return Predictions(self.t_s, self.s_m[rows], self.d_m[rows])


def _as_row(name: str, value: FloatArray) -> FloatArray:
    array = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if array.ndim != 1:
        raise ValueError(f"{name} must be a scalar or 1-D (one value per opponent), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite")
    return array


@njit(cache=True, nogil=True, error_model="numpy")
def _integrate_relaxing(s0, ratio, tau_s, v_ref, length_m, ds_m, h, n_steps, substeps, s_out, s_dot_out):
    """The RACELINE model's RK2 steps with the ratio relaxing to 1, r(t) = 1 + (r0 - 1) exp(-t / tau)."""
    n = v_ref.size
    for i in range(s0.size):
        current = s0[i]
        excess = ratio[i] - 1.0
        t = 0.0
        for column in range(n_steps):
            for _ in range(substeps):
                r_now = 1.0 + excess * np.exp(-t / tau_s)
                r_mid = 1.0 + excess * np.exp(-(t + 0.5 * h) / tau_s)
                mid = current + 0.5 * h * r_now * _interp(v_ref, n, length_m, ds_m, current)
                current = current + h * r_mid * _interp(v_ref, n, length_m, ds_m, mid)
                t += h
            s_out[i, column] = current
            s_dot_out[i, column] = (1.0 + excess * np.exp(-t / tau_s)) * _interp(v_ref, n, length_m, ds_m, current)


@njit(cache=True, nogil=True, error_model="numpy")
def _integrate_raceline(s0, ratio, v_ref, length_m, ds_m, h, n_steps, substeps, s_out, s_dot_out):
    """The RACELINE model's RK2 steps (module doc), sample by sample into s_out, s_dot_out (n_opp, n_steps).
    v_ref is interpolated as Reference.interp does, operation for operation, so the result equals the numpy
    loop it replaces bit for bit (test/test_prediction.py); compiled because that loop made 9 small numpy
    calls per sample and was a quarter of a simulated episode's time."""
    n = v_ref.size
    for i in range(s0.size):
        current = s0[i]
        r = ratio[i]
        for column in range(n_steps):
            for _ in range(substeps):
                mid = current + 0.5 * h * r * _interp(v_ref, n, length_m, ds_m, current)
                current = current + h * r * _interp(v_ref, n, length_m, ds_m, mid)
            s_out[i, column] = current
            s_dot_out[i, column] = r * _interp(v_ref, n, length_m, ds_m, current)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interp(values, n, length_m, ds_m, s):
    pos = np.mod(s, length_m) / ds_m
    k = min(np.int64(np.floor(pos)), n - 1)
    u = pos - k
    return values[k] * (1.0 - u) + values[(k + 1) % n] * u


def predict_opponents(
    ref: Reference,
    s_m: FloatArray,
    d_m: FloatArray,
    s_dot_mps: FloatArray,
    config: PredictionConfig | None = None,
    d_dot_mps: FloatArray | None = None,
    s_ddot_mps2: FloatArray | None = None,
) -> OpponentPrediction:
    """Predict n_opp opponents from their current Frenet positions s, d [m], speeds s_dot, d_dot [m/s] and
    accelerations s_ddot [m/s^2], shape (n_opp,); ``d_dot_mps`` None: no lateral speed; ``s_ddot_mps2`` None:
    not measured (only ``brake_hold_s`` reads it).

    Negative speeds are floored at 0 (cars do not reverse). Raises ValueError for mismatched shapes or
    non-finite input. See the module docstring for the equations.
    """
    config = config if config is not None else load_prediction_config()
    s0 = _as_row("s_m", s_m)
    d0 = _as_row("d_m", d_m)
    v0 = np.maximum(_as_row("s_dot_mps", s_dot_mps), 0.0)
    lateral = np.zeros_like(d0) if d_dot_mps is None else _as_row("d_dot_mps", d_dot_mps)
    if not (s0.shape == d0.shape == v0.shape == lateral.shape):
        raise ValueError(f"s_m, d_m, s_dot_mps and d_dot_mps must have the same shape, got {s0.shape}, {d0.shape}, {v0.shape}, {lateral.shape}")
    a0 = None if s_ddot_mps2 is None else _as_row("s_ddot_mps2", s_ddot_mps2)
    if a0 is not None and a0.shape != s0.shape:
        raise ValueError(f"s_ddot_mps2 must have the shape of s_m, {s0.shape}, got {a0.shape}")
    t = config.times_s()
    length = ref.length_m
    if config.speed_model is SpeedModel.CONSTANT:
        s = s0[:, None] + v0[:, None] * t[None, :]
        s_dot = np.broadcast_to(v0[:, None], s.shape).copy()
    else:
        ratio = v0 / np.maximum(ref.interp(ref.v_ref_mps, s0), config.min_v_ref_mps)
        s = np.empty((s0.size, t.size))
        s_dot = np.empty_like(s)
        column = 0
        if config.include_start:
            s[:, 0], s_dot[:, 0] = s0, v0
            column = 1
        steps = (
            ref.v_ref_mps,
            ref.length_m,
            ref.ds_m,
            config.dt_s / config.substeps,
            config.n_steps,
            config.substeps,
            s[:, column:],
            s_dot[:, column:],
        )
        if config.speed_ratio_time_constant_s > 0.0:
            _integrate_relaxing(s0, ratio, config.speed_ratio_time_constant_s, *steps)
        else:
            _integrate_raceline(s0, ratio, *steps)
    if config.brake_hold_s > 0.0 and a0 is not None:
        s, s_dot = _keep_braking(s0, v0, a0, t, s, s_dot, config.brake_hold_s)
    if config.follow_gap_m > 0.0:
        s, s_dot = _follow(s0, d0, s, s_dot, length, config.follow_gap_m)
    s = np.mod(s, length)
    at = ref.at(s)  # one segment lookup for every value of the track at s(t) below
    d, d_dot = _lateral(ref, at, d0, lateral, t, config.lateral_time_constant_s)
    if config.track_hold_offset_m > 0.0:
        d = _hold_on_track(ref, at, s0, d0, d, config.track_hold_offset_m)
    if config.lateral_bounds == "track":
        d, d_dot = _keep_on_track(ref, at, s0, d0, d, d_dot, config.edge_clearance_m)
    x, y = at.to_cartesian(d)
    along = s_dot * (1.0 - at.interp(ref.kappa_1pm) * d)
    v = along if d_dot is None else np.hypot(along, d_dot)
    return OpponentPrediction(t_s=t, s_m=s, d_m=d, s_dot_mps=s_dot, x_m=x, y_m=y, v_mps=v)


def _keep_braking(
    s0: FloatArray, v0: FloatArray, a0: FloatArray, t: FloatArray, s: FloatArray, s_dot: FloatArray, hold_s: float, compiled: bool = True
) -> tuple[FloatArray, FloatArray]:
    """s, s_dot (unwrapped) no further on than a car that keeps its measured deceleration a0 < 0 for ``hold_s``
    (or until it stands) and then holds its speed. The speed model keeps a braking car's ratio to v_ref, so a
    car that brakes harder than the race line (a start, a car making room) is predicted faster than it is,
    which is what the ego's rear-ends met; a car not braking, or predicted slower by the model, is unchanged.
    ``compiled``: by _keep_braking_loop, the same bits; False: the numpy formulation below, the reference."""
    braking = a0 < 0.0
    if not braking.any():
        return s, s_dot
    if compiled:
        return _keep_braking_loop(s0, v0, a0, np.ascontiguousarray(t), s, s_dot, float(hold_s))
    a = np.where(braking, a0, 0.0)[:, None]
    v = v0[:, None]
    # Braking lasts until hold_s or until the car stands, whichever comes first.
    t_brake = np.minimum(hold_s, np.where(braking, v0 / np.maximum(-a0, 1e-9), np.inf))[:, None]
    tb = np.minimum(t[None, :], t_brake)
    v_end = v + a * t_brake
    s_braking = s0[:, None] + v * tb + 0.5 * a * tb * tb + v_end * (t[None, :] - tb)
    v_braking = np.maximum(v + a * tb, 0.0)
    slower = braking[:, None] & (s_braking < s)
    return np.where(slower, s_braking, s), np.where(slower, np.minimum(v_braking, s_dot), s_dot)


@njit(cache=True, nogil=True, error_model="numpy")
def _keep_braking_loop(s0, v0, a0, t, s, s_dot, hold_s):
    """_keep_braking's numpy arithmetic, car by car and sample by sample (np.minimum / np.maximum of finite values:
    the first where it is strictly smaller / larger, else the second)."""
    n, m = s.shape
    s_out, s_dot_out = s.copy(), s_dot.copy()
    for i in range(n):
        a = a0[i]
        if not a < 0.0:
            continue
        v = v0[i]
        decel = -a if -a > 1e-9 else 1e-9
        stands = v / decel
        t_brake = hold_s if hold_s < stands else stands
        v_end = v + a * t_brake
        for k in range(m):
            tb = t[k] if t[k] < t_brake else t_brake
            s_braking = s0[i] + v * tb + 0.5 * a * tb * tb + v_end * (t[k] - tb)
            if s_braking < s[i, k]:
                v_braking = v + a * tb
                v_braking = v_braking if v_braking > 0.0 else 0.0
                s_out[i, k] = s_braking
                s_dot_out[i, k] = v_braking if v_braking < s_dot[i, k] else s_dot[i, k]
    return s_out, s_dot_out


@njit(cache=True, nogil=True, error_model="numpy")
def _lateral_loop(d0, d_dot0, t, tau_s, w_left, w_right):
    """_lateral's numpy arithmetic after the edges' lookup (w_left, w_right at s(t), (n_opp, n_pred)), sample by
    sample: np.clip(d, lo, hi) is min(max(d, lo), hi) with max x > lo ? x : lo and min y < hi ? y : hi."""
    n, m = w_left.shape
    d = np.empty((n, m))
    d_dot = np.empty((n, m))
    for k in range(m):
        decay = np.exp(-t[k] / tau_s)
        for i in range(n):
            free = d0[i] + (d_dot0[i] * tau_s) * (1.0 - decay)
            left = w_left[i, k] if w_left[i, k] > d0[i] else d0[i]
            right = -w_right[i, k]
            right = right if right < d0[i] else d0[i]
            clipped = free if free > right else right
            clipped = clipped if clipped < left else left
            d[i, k] = clipped
            d_dot[i, k] = d_dot0[i] * decay if clipped == free else 0.0
    return d, d_dot


# A car counts as in the lane of the car ahead when their offsets differ by less than this (about a car
# width and a half): closer than that it cannot pass without moving over, which the prediction does not foresee.
FOLLOW_LANE_M = 3.0
# Cars further ahead than this do not constrain the prediction (3 s at the speed difference of a pass).
FOLLOW_RANGE_M = 60.0


def _follow(s0: FloatArray, d0: FloatArray, s: FloatArray, s_dot: FloatArray, length_m: float, gap_m: float) -> tuple[FloatArray, FloatArray]:
    """s, s_dot (n, n_pred, unwrapped from each s0) with no car closing to less than ``gap_m`` on the car ahead of
    it in its lane (or closer than it already is); n - 1 passes over all pairs, so a chain of n cars slows
    behind its leader. A car behind is not pushed back by the one ahead braking into it
    (what is predicted for it already came from the cars ahead of it)."""
    n = s0.size
    if n < 2:
        return s, s_dot
    s, s_dot = s.copy(), s_dot.copy()
    gaps = np.mod(s0[None, :] - s0[:, None] + 0.5 * length_m, length_m) - 0.5 * length_m  # gaps[i, j] = s_j - s_i
    for _ in range(n - 1):  # enough passes for a chain of n cars
        for i in range(n):
            for j in range(n):
                g0 = gaps[i, j]
                if i == j or not (0.0 < g0 <= FOLLOW_RANGE_M) or abs(d0[i] - d0[j]) >= FOLLOW_LANE_M:
                    continue
                limit = s0[i] + max(g0 - gap_m, 0.0) + (s[j] - s0[j])
                over = s[i] > limit
                if over.any():
                    s[i] = np.where(over, limit, s[i])
                    s_dot[i] = np.where(over, np.minimum(s_dot[i], s_dot[j]), s_dot[i])
    return s, s_dot


def _lateral(ref: Reference, at: ReferenceAt, d0: FloatArray, d_dot0: FloatArray, t: FloatArray, tau_s: float, compiled: bool = True):
    """d (n_opp, n_pred) of the lateral model (module doc) and its rate (None where d is held); ``at``: the
    reference at the predicted s (n_opp, n_pred). ``compiled``: the arithmetic after the edges' lookup by
    _lateral_loop, the same bits; False: the numpy formulation below, the reference."""
    if tau_s <= 0.0 or not np.any(d_dot0):
        return np.broadcast_to(d0[:, None], at.u.shape).copy(), None
    if compiled:
        w_left, w_right = at.interp(ref.w_left_m), at.interp(ref.w_right_m)
        return _lateral_loop(d0, d_dot0, np.ascontiguousarray(t), float(tau_s), w_left, w_right)
    decay = np.exp(-t / tau_s)[None, :]
    d = d0[:, None] + (d_dot0 * tau_s)[:, None] * (1.0 - decay)
    # Between the edges at s(t), or no further out than the car already is when it is beyond one.
    left = np.maximum(at.interp(ref.w_left_m), d0[:, None])
    right = np.minimum(-at.interp(ref.w_right_m), d0[:, None])
    clipped = np.clip(d, right, left)
    d_dot = np.where(clipped == d, d_dot0[:, None] * decay, 0.0)
    return clipped, d_dot


def _hold_on_track(ref: Reference, at: ReferenceAt, s0: FloatArray, d0: FloatArray, d: FloatArray, offset_m: float) -> FloatArray:
    """d plus share * (c(s(t)) - c(s0)), c = (w_l - w_r) / 2 the centre line's offset from the race line and
    share = min(|d0| / offset_m, 1): a car on the race line follows it, one clearly off it keeps its place on
    the track where the race line sweeps across (Monza's first chicane), kept between the edges at s(t)."""
    share = np.minimum(np.abs(d0) / offset_m, 1.0)[:, None]
    held = d + share * (at.centre_offset() - ref.centre_offset(s0)[:, None])
    return np.clip(held, np.minimum(-at.interp(ref.w_right_m), d), np.maximum(at.interp(ref.w_left_m), d))


def _keep_on_track(ref: Reference, at: ReferenceAt, s0: FloatArray, d0: FloatArray, d: FloatArray, d_dot: FloatArray | None, clearance_m: float):
    """d kept ``clearance_m`` inside the edges at s(t) (lateral_bounds 'track'); a car already further out
    keeps only that excess. The race line crosses the track in a chicane: a car holding its offset from it
    would be predicted off the track, where it must in fact turn back towards the line."""
    left_now = ref.interp(ref.w_left_m, s0) - clearance_m
    right_now = -ref.interp(ref.w_right_m, s0) + clearance_m
    left = at.interp(ref.w_left_m) - clearance_m + np.maximum(d0 - left_now, 0.0)[:, None]
    right = -at.interp(ref.w_right_m) + clearance_m + np.minimum(d0 - right_now, 0.0)[:, None]
    clipped = np.clip(d, right, np.maximum(left, right))
    if d_dot is None:
        return clipped, None
    return clipped, np.where(clipped == d, d_dot, 0.0)


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the prediction's loops on a tiny case: a node calls it before it
    reports its track built, so that a cold cache costs its start-up and not the first states of a race."""
    one, grid = np.ones(1), np.ones((1, 1))
    table = np.ones(2)
    _integrate_raceline(one, one, table, 10.0, 5.0, 0.1, 1, 1, grid.copy(), grid.copy())
    _integrate_relaxing(one, one, 1.0, table, 10.0, 5.0, 0.1, 1, 1, grid.copy(), grid.copy())
    _keep_braking_loop(one, one, -one, one, grid, grid, 1.0)
    _lateral_loop(one, one, one, 1.0, grid, grid)


def load_prediction_config(path=None) -> PredictionConfig:
    """PredictionConfig from config/opponent_prediction.yaml (``prediction``), ``path``'s keys laid over it."""
    return load_section(PredictionConfig, "opponent_prediction", "prediction", path)


def predictions_for_agent(prediction: OpponentPrediction, agent_index: int) -> Predictions:
    """The planner's ``Predictions`` of every car but ``agent_index`` from a prediction of all cars."""
    n = prediction.n_opponents
    if not 0 <= agent_index < n:
        raise ValueError(f"agent_index must be in [0, {n}), got {agent_index}")
    return prediction.to_predictions([k for k in range(n) if k != agent_index])  # np.delete's overhead was a third of the call
