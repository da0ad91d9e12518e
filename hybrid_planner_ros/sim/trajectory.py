"""Planned trajectories as the simulator holds them: one ``Trajectory`` per agent, stacked into a batch.

A trajectory starts at t = 0, the time it was planned (a ``PlanResult`` samples t = dt .. T, so the car's
state at planning time is prepended). Frenet arrays are optional (a policy may return plain map arrays);
Frenet s is kept unwrapped (continuous across the lap line). ``TrajectoryBatch`` stacks n agents'
trajectories of equal length into (n_agents, n_points) arrays so that tracking is vectorised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.sim import kernels
from hybrid_planner_ros.planning.types import FrenetState, PlanResult

FloatArray = NDArray[np.float64]

_MAP_FIELDS = ("x_m", "y_m", "yaw_rad", "v_mps", "a_mps2")
_FRENET_FIELDS = ("s_m", "s_dot_mps", "s_ddot_mps2", "d_m", "d_dot_mps", "d_ddot_mps2")


@dataclass(frozen=True)
class Trajectory:
    """A planned trajectory, arrays (n_points,): t [s] from 0 (planning time), strictly increasing; map pose
    x, y [m], yaw [rad], speed v [m/s], tangential acceleration a [m/s^2]; optional Frenet arrays (all or none),
    s [m] unwrapped. Raises ValueError for mismatched shapes, non-finite values or non-increasing t."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    v_mps: FloatArray
    a_mps2: FloatArray
    s_m: FloatArray | None = None
    s_dot_mps: FloatArray | None = None
    s_ddot_mps2: FloatArray | None = None
    d_m: FloatArray | None = None
    d_dot_mps: FloatArray | None = None
    d_ddot_mps2: FloatArray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or not (t[1:] > t[:-1]).all() or not np.isfinite(t).all():
            raise ValueError("Trajectory.t_s must be 1-D, finite, strictly increasing, with >= 2 samples")
        object.__setattr__(self, "t_s", t)
        present = [getattr(self, f) is not None for f in _FRENET_FIELDS]
        if any(present) and not all(present):
            raise ValueError("Trajectory Frenet arrays must be given all together or not at all")
        names = _MAP_FIELDS + (_FRENET_FIELDS if all(present) else ())
        arrays = [np.asarray(getattr(self, name), dtype=np.float64) for name in names]
        # One finiteness test over all arrays (a trajectory is built at every replan); the loop below runs
        # only to name the array at fault.
        shapes_ok = all(array.shape == t.shape for array in arrays)
        if not (shapes_ok and np.isfinite(np.stack(arrays)).all()):
            for name, array in zip(names, arrays):
                if array.shape != t.shape or not np.all(np.isfinite(array)):
                    raise ValueError(f"Trajectory.{name} must be finite with shape {t.shape}, got {array.shape}")
        for name, array in zip(names, arrays):
            object.__setattr__(self, name, array)

    @property
    def has_frenet(self) -> bool:
        return self.s_m is not None

    @property
    def n_points(self) -> int:
        return int(self.t_s.size)

    @classmethod
    def from_plan(
        cls,
        plan: PlanResult,
        start: FrenetState,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        v_mps: float,
        a_mps2: float,
        lap_length_m: float,
        compiled: bool = True,
    ) -> "Trajectory":
        """The plan with the planning-time state (Frenet ``start`` and map pose) prepended at t = 0, s unwrapped from
        the start's and yaw unwrapped. ``compiled``: the rows by sim.kernels.trajectory_rows, the same bits; False:
        by numpy, the reference."""
        start_values = (
            0.0,
            x_m,
            y_m,
            yaw_rad,
            v_mps,
            a_mps2,
            start.s_m,
            start.s_dot_mps,
            start.s_ddot_mps2,
            start.d_m,
            start.d_dot_mps,
            start.d_ddot_mps2,
        )
        plan_arrays: tuple[FloatArray, ...] = (plan.t_s, plan.x_m, plan.y_m, plan.yaw_rad, plan.v_mps, plan.ax_mps2, plan.s_m)
        plan_arrays += (plan.s_dot_mps, plan.s_ddot_mps2, plan.d_m, plan.d_dot_mps, plan.d_ddot_mps2)
        if compiled:
            t, x, y, yaw, v, a, s, s_dot, s_ddot, d, d_dot, d_ddot = plan_arrays
            rows = kernels.trajectory_rows(np.array(start_values), t, x, y, yaw, v, a, s, s_dot, s_ddot, d, d_dot, d_ddot, float(lap_length_m))
        else:
            rows = np.empty((12, plan.t_s.size + 1))
            rows[:, 0] = start_values
            for row, values in enumerate(plan_arrays):
                rows[row, 1:] = values
            rows[6, 1:] = start.s_m + np.cumsum(wrap_gap(np.diff(rows[6]), lap_length_m))  # s unwrapped from the start's
            rows[3] = np.unwrap(rows[3])
        return cls._of_rows(rows)

    @classmethod
    def _of_rows(cls, rows: FloatArray) -> "Trajectory":
        """The trajectory whose fields, in their order, are the rows of one float64 (12, n) array (from_plan's), with
        __post_init__'s checks made on that array at once; where one fails, the constructor names it."""
        t = rows[0]
        if not (rows.shape[1] >= 2 and (t[1:] > t[:-1]).all() and np.isfinite(rows).all()):
            return cls(*rows)
        trajectory = object.__new__(cls)
        for name, row in zip(("t_s",) + _MAP_FIELDS + _FRENET_FIELDS, rows):
            object.__setattr__(trajectory, name, row)
        return trajectory

    @classmethod
    def from_plan_pose(cls, plan: PlanResult, x_m: float, y_m: float, yaw_rad: float, v_mps: float, a_mps2: float) -> "Trajectory":
        """The plan's map arrays with the planning-time pose prepended at t = 0 (no Frenet arrays): what a
        controller that sees only the car's pose follows."""
        return cls(
            t_s=np.concatenate([[0.0], plan.t_s]),
            x_m=np.concatenate([[x_m], plan.x_m]),
            y_m=np.concatenate([[y_m], plan.y_m]),
            yaw_rad=np.unwrap(np.concatenate([[yaw_rad], plan.yaw_rad])),
            v_mps=np.concatenate([[v_mps], plan.v_mps]),
            a_mps2=np.concatenate([[a_mps2], plan.ax_mps2]),
        )

    def resampled(self, n_points: int) -> "Trajectory":
        """The same trajectory at n_points uniform times over [t_0, t_end] (linear interpolation; yaw unwrapped)."""
        t = np.linspace(self.t_s[0], self.t_s[-1], n_points)
        values = {}
        for name in _MAP_FIELDS + (_FRENET_FIELDS if self.has_frenet else ()):
            source = np.unwrap(getattr(self, name)) if name == "yaw_rad" else getattr(self, name)
            values[name] = np.interp(t, self.t_s, source)
        return Trajectory(t_s=t, **values)


def interp_rows(t_query: FloatArray, t: FloatArray, values: FloatArray) -> FloatArray:
    """Row-wise linear interpolation: row i of ``values`` (..., n, m) over ``t`` (n, m) at ``t_query`` (n,).

    Outside [t_i0, t_i,m-1] the end values are held. Returns (..., n).
    """
    n, m = t.shape
    idx = np.clip(np.sum(t <= t_query[:, None], axis=1) - 1, 0, m - 2)
    rows = np.arange(n)
    t0, t1 = t[rows, idx], t[rows, idx + 1]
    u = np.clip((t_query - t0) / (t1 - t0), 0.0, 1.0)
    v0, v1 = values[..., rows, idx], values[..., rows, idx + 1]
    return v0 + u * (v1 - v0)


@dataclass(frozen=True)
class TrajectoryBatch:
    """n agents' trajectories of one length, stacked: t (n, m); map values (5, n, m) in the order x, y, yaw,
    v, a; Frenet values (6, n, m) in the order s, s_dot, s_ddot, d, d_dot, d_ddot (NaN rows where missing);
    has_frenet (n,) bool."""

    t_s: FloatArray
    map_values: FloatArray
    frenet_values: FloatArray
    has_frenet: NDArray[np.bool_]

    @classmethod
    def stack(cls, trajectories: list[Trajectory]) -> "TrajectoryBatch":
        m = trajectories[0].n_points
        if any(tr.n_points != m for tr in trajectories):
            raise ValueError("TrajectoryBatch.stack needs trajectories of one length (resample them first)")
        n = len(trajectories)
        t = np.empty((n, m))
        map_values = np.empty((len(_MAP_FIELDS), n, m))
        frenet = np.full((len(_FRENET_FIELDS), n, m), np.nan)
        # Row by row into arrays made once: nested np.stack calls were a tenth of a replanning step.
        for i, tr in enumerate(trajectories):
            t[i] = tr.t_s
            for row, name in enumerate(_MAP_FIELDS):
                map_values[row, i] = getattr(tr, name)
            if tr.has_frenet:
                for row, name in enumerate(_FRENET_FIELDS):
                    frenet[row, i] = getattr(tr, name)
        return cls(t, map_values, frenet, np.array([tr.has_frenet for tr in trajectories]))

    def sample_map(self, elapsed_s: FloatArray) -> FloatArray:
        """x, y, yaw, v, a (5, n) at each agent's time since its plan."""
        return interp_rows(elapsed_s, self.t_s, self.map_values)

    def sample_frenet(self, elapsed_s: FloatArray) -> FloatArray:
        """s (unwrapped), s_dot, s_ddot, d, d_dot, d_ddot (6, n) at each agent's time since its plan (NaN if none)."""
        return interp_rows(elapsed_s, self.t_s, self.frenet_values)
