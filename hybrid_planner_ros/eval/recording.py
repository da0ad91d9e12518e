"""Wrappers that watch a run without changing it: planner-cycle timing and IRP recording.

* ``TimedPlanner(planner)``: ``plan`` is the planner's, timed with time.perf_counter into ``plan_times_s``,
  with the weight of J_strat of every call in ``w_strat``; every other attribute is the wrapped planner's.
  Timing only reads the clock, it never feeds back.
* ``RecordingIRP(provider, record_period_s, fixed_p_vel)``: calls the provider, times the call
  (``call_times_s``), keeps the p_vel, whether the IRP was non-zero, the call's episode time (``call_t_s``)
  and the IRP's shift ``shift_m`` = max |d_IRP| over the ``shift_window_m`` (50 m) ahead of the agent (0 for
  no IRP: the race line; ``lap_m`` None: the provider's ``ref.length_m``) at every call, and every
  ``record_period_s`` (0: never) a copy of the IRP with the time and the provider's theta when it has one
  (``GameIRP.last_theta``). ``fixed_p_vel`` not None replaces the provider's p_vel by that value (the
  IRP-only variant: the strategy shapes the path but not the speed); ``default_p_vel`` is the policy's own
  p_vel, which applies where the provider gives none (a race-line fallback).
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

import numpy as np

from hybrid_planner_ros.planning.types import IRP
from hybrid_planner_ros.sim.policies import IRPProvider, Observation
from hybrid_planner_ros.track import Reference


class TimedPlanner:
    """A planner whose ``plan`` calls are timed (module doc)."""

    def __init__(self, planner) -> None:
        self._planner = planner
        self.plan_times_s: list[float] = []
        self.w_strat: list[float] = []
        self.evasive_plans = 0  # plans taken from the evasive pool (PlanResult.evasive)

    def plan(self, *args, **kwargs):
        start = time.perf_counter()
        result = self._planner.plan(*args, **kwargs)
        self.plan_times_s.append(time.perf_counter() - start)
        self.w_strat.append(float(kwargs.get("w_strat", 0.0)))
        self.evasive_plans += int(result.evasive)
        return result

    @property
    def reference(self):
        return self._planner.reference

    def __getattr__(self, name: str):
        return getattr(self._planner, name)


def irp_shift_m(irp: IRP, s_m: float, window_m: float, lap_m: float) -> float:
    """max |d_IRP| [m] over the IRP's points within [s, s + window_m] along the lap (wrapped; 0 if none)."""
    ahead = np.mod(irp.s_m - s_m, lap_m)
    inside = ahead <= window_m
    return float(np.max(np.abs(irp.d_m[inside]))) if inside.any() else 0.0


@runtime_checkable
class ProviderWithReference(Protocol):
    """An IRP provider that carries its race-line reference (those of game/providers.py): RecordingIRP's lap_m."""

    ref: Reference


class RecordingIRP:
    """An IRP provider that records what the wrapped provider returns (module doc)."""

    def __init__(
        self,
        provider: IRPProvider,
        record_period_s: float = 0.0,
        fixed_p_vel: float | None = None,
        default_p_vel: float = 1.0,
        shift_window_m: float = 50.0,
        lap_m: float | None = None,
    ) -> None:
        if record_period_s < 0.0:
            raise ValueError(f"record_period_s must be >= 0, got {record_period_s}")
        if not shift_window_m > 0.0:
            raise ValueError(f"shift_window_m must be > 0, got {shift_window_m}")
        self.shift_window_m = float(shift_window_m)
        if lap_m is None:  # the providers' race-line reference
            if not isinstance(provider, ProviderWithReference):
                raise ValueError("RecordingIRP needs lap_m for a provider without a race-line reference (ref)")
            lap_m = provider.ref.length_m
        self.lap_m = float(lap_m)
        self.call_t_s: list[float] = []
        self.shift_m: list[float] = []
        self.provider = provider
        self.record_period_s = float(record_period_s)
        self.fixed_p_vel = fixed_p_vel
        self.default_p_vel = float(default_p_vel)
        self.call_times_s: list[float] = []
        self.p_vel: list[float] = []
        self.active: list[bool] = []
        self.records: list[dict] = []
        self._next_record_s = 0.0

    def __call__(self, agent_index: int, time_s: float, observation: Observation) -> tuple[IRP | None, float | None]:
        start = time.perf_counter()
        irp, p_vel = self.provider(agent_index, time_s, observation)
        self.call_times_s.append(time.perf_counter() - start)
        if self.fixed_p_vel is not None:
            p_vel = self.fixed_p_vel
        elif p_vel is None:
            p_vel = self.default_p_vel
        self.p_vel.append(float(p_vel))
        self.active.append(bool(irp is not None and np.any(np.abs(irp.d_m) > 1e-6)))
        self.call_t_s.append(float(time_s))
        self.shift_m.append(irp_shift_m(irp, float(observation.s_m[agent_index]), self.shift_window_m, self.lap_m) if irp is not None else 0.0)
        if self.record_period_s > 0.0 and irp is not None and time_s >= self._next_record_s - 1e-9:
            self._next_record_s = time_s + self.record_period_s
            theta = getattr(self.provider, "last_theta", None)
            theta = theta(agent_index) if callable(theta) else getattr(self.provider, "theta", None)
            self.records.append(
                {
                    "t_s": round(float(time_s), 4),
                    "s_m": [round(float(v), 3) for v in irp.s_m],
                    "d_m": [round(float(v), 4) for v in irp.d_m],
                    "p_vel": float(p_vel),
                    "theta": None if theta is None else [round(float(v), 5) for v in theta.as_array()],
                }
            )
        return irp, p_vel
