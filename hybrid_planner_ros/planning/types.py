"""Planner inputs and outputs as frozen dataclasses: ego Frenet state, opponent predictions, IRP, result.

Times are relative to the ego state (t = 0 is "now"); the core never reads a clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.laps import wrap_gap

FloatArray = NDArray[np.float64]


def _finite_array(name: str, value: object, ndim: int | None = None) -> FloatArray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {value!r}") from None
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class FrenetState:
    """Ego state in the race-line Frenet frame: s [m] along it, d [m] left of it, and their time derivatives.

    s_dot_mps must be >= 0 (the planner does not reverse); every value must be finite, else ValueError.
    """

    s_m: float
    s_dot_mps: float
    s_ddot_mps2: float
    d_m: float
    d_dot_mps: float
    d_ddot_mps2: float

    def __post_init__(self) -> None:
        for name in ("s_m", "s_dot_mps", "s_ddot_mps2", "d_m", "d_dot_mps", "d_ddot_mps2"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"FrenetState.{name} must be a number, got {value!r}")
            try:
                number = float(value)
            except OverflowError:  # an int too large for a float
                raise ValueError(f"FrenetState.{name} must be finite, got {value}") from None
            if not math.isfinite(number):  # math's: numpy's isfinite costs a microsecond per call on a Python float
                raise ValueError(f"FrenetState.{name} must be finite, got {value}")
            object.__setattr__(self, name, number)
        if self.s_dot_mps < 0.0:
            raise ValueError(f"FrenetState.s_dot_mps must be >= 0, got {self.s_dot_mps}")


@dataclass(frozen=True)
class Predictions:
    """Predicted Frenet positions of n_opp opponents.

    t_s: (n_pred,) shared or (n_opp, n_pred) per-opponent time stamps [s], strictly increasing, relative to
    the ego state; s_m, d_m: (n_opp, n_pred) positions [m]. s may wrap at the lap length (it is unwrapped
    before interpolation). Between stamps positions are interpolated linearly; after the last stamp s is
    extrapolated with the last segment's speed and d is held; before the first both are held.
    """

    t_s: FloatArray
    s_m: FloatArray
    d_m: FloatArray

    def __post_init__(self) -> None:
        s = _finite_array("Predictions.s_m", self.s_m, 2)
        d = _finite_array("Predictions.d_m", self.d_m, 2)
        t = _finite_array("Predictions.t_s", self.t_s)
        if d.shape != s.shape:
            raise ValueError(f"Predictions.d_m shape {d.shape} must equal s_m shape {s.shape}")
        if s.shape[1] < 2 and s.shape[0] > 0:
            raise ValueError("Predictions need at least 2 time stamps per opponent")
        shared = t.ndim == 1
        if shared:
            t = np.broadcast_to(t, s.shape)
        if t.shape != s.shape:
            raise ValueError(f"Predictions.t_s shape {t.shape} must be ({s.shape[1]},) or {s.shape}")
        rows = t[:1] if shared else t  # shared stamps: one row to test, the others are views of it
        if t.size and not (rows[:, 1:] > rows[:, :-1]).all():
            raise ValueError("Predictions.t_s must be strictly increasing along each row")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "s_m", s)
        object.__setattr__(self, "d_m", d)

    @property
    def n_opponents(self) -> int:
        return int(self.s_m.shape[0])

    @classmethod
    def empty(cls) -> "Predictions":
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))


@dataclass(frozen=True)
class IRP:
    """Interaction-aware reference path as lateral offset over arc length: d_m [m] at s_m [m] (1-D, same size).

    s_m must be strictly increasing (values beyond the lap length are fine). A path spanning a whole lap
    (s_m[-1] - s_m[0] >= lap length - 1 sample spacing) is treated as periodic; a shorter window is queried
    on the lap copy nearest its middle and holds its end values outside.
    """

    s_m: FloatArray
    d_m: FloatArray

    def __post_init__(self) -> None:
        s = _finite_array("IRP.s_m", self.s_m, 1)
        d = _finite_array("IRP.d_m", self.d_m, 1)
        if s.shape != d.shape or s.size < 2:
            raise ValueError(f"IRP.s_m and IRP.d_m must be 1-D of the same size >= 2, got {s.shape} and {d.shape}")
        if not (s[1:] > s[:-1]).all():
            raise ValueError("IRP.s_m must be strictly increasing")
        object.__setattr__(self, "s_m", s)
        object.__setattr__(self, "d_m", d)

    def offset_at(self, s_query_m: FloatArray, lap_length_m: float) -> FloatArray:
        """d_IRP at arc lengths ``s_query_m`` (any shape, any lap) by linear interpolation."""
        query = np.asarray(s_query_m, dtype=np.float64)
        xs, ds, anchor_m, periodic = self.interpolation(lap_length_m)
        if periodic:
            return np.interp(np.mod(query - anchor_m, lap_length_m) + anchor_m, xs, ds)
        return np.interp(anchor_m + wrap_gap(query - anchor_m, lap_length_m), xs, ds)

    def interpolation(self, lap_length_m: float) -> tuple[FloatArray, FloatArray, float, bool]:
        """(xs, ds, anchor_m, periodic): ``offset_at`` is np.interp of the query mapped onto xs. Periodic (the
        path spans a lap): the query wrapped onto [anchor, anchor + L), anchor = s_m[0], and xs closed by the
        first point one lap on. A window: the query on the lap copy nearest anchor, the window's middle."""
        s0, s1 = float(self.s_m[0]), float(self.s_m[-1])
        spacing = float(np.max(np.diff(self.s_m)))
        if s1 - s0 >= lap_length_m - spacing - 1e-9:
            keep = self.s_m < s0 + lap_length_m
            return np.concatenate([self.s_m[keep], [s0 + lap_length_m]]), np.concatenate([self.d_m[keep], self.d_m[:1]]), s0, True
        return self.s_m, self.d_m, 0.5 * (s0 + s1), False


@dataclass(frozen=True)
class CheckCounts:
    """Candidates removed by each feasibility check, applied in order (curvature, bounds, acceleration)."""

    total: int
    removed_curvature: int
    removed_bounds: int
    removed_acceleration: int
    feasible: int


@dataclass(frozen=True)
class PlanResult:
    """The chosen trajectory, arrays of shape (n_steps,) sampled at t_s = dt, 2 dt, ..., T.

    s [m], s_dot [m/s], s_ddot [m/s^2], d [m], d_dot [m/s], d_ddot [m/s^2] in the race-line Frenet frame;
    x, y [m], yaw [rad] in the map frame; kappa [1/m] of the driven path; v [m/s] speed; ax [m/s^2]
    tangential and ay [m/s^2] lateral (v^2 kappa) acceleration. cost is J_total, strategy_cost J_strat
    (unweighted); index is the candidate index (-1 for a braking trajectory); fallback is True when no
    candidate passed every check and the least-violating one was taken (always True for braking).
    """

    t_s: FloatArray
    s_m: FloatArray
    s_dot_mps: FloatArray
    s_ddot_mps2: FloatArray
    d_m: FloatArray
    d_dot_mps: FloatArray
    d_ddot_mps2: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    kappa_1pm: FloatArray
    v_mps: FloatArray
    ax_mps2: FloatArray
    ay_mps2: FloatArray
    cost: float
    strategy_cost: float
    counts: CheckCounts
    fallback: bool
    braking: bool
    index: int
    evasive: bool = False  # taken from the evasive or the braking pool (planner module doc); index counts on from the main pool

    def state_at(self, step: int) -> FrenetState:
        """Frenet state at sample ``step`` (0: t = dt), e.g. to advance a simulation by one step."""
        return FrenetState(
            float(self.s_m[step]),
            max(float(self.s_dot_mps[step]), 0.0),
            float(self.s_ddot_mps2[step]),
            float(self.d_m[step]),
            float(self.d_dot_mps[step]),
            float(self.d_ddot_mps2[step]),
        )
