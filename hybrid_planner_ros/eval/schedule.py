"""Situation-aware weight of the strategic term (the paper's future work): w_strat computed per planning call.

For the ego e and every opponent i, with the wrapped arc-length gap g_i = wrap(s_i - s_e) [m] (> 0: i is
ahead) and the Frenet speeds s_dot [m/s]:

    behind (g_i < 0):  f_i = prox(-g_i / R_behind) * clip((c_i + c_0) / c_ref, 0, 1),  c_i = s_dot_i - s_dot_e
    ahead  (g_i >= 0): f_i = prox( g_i / R_ahead)
    prox(x) = clip(1 - x, 0, 1),   f = max_i f_i,   w_strat = w_min + (w_max - w_min) f

so the weight is high when an opponent is close behind and closing (a block is worth its cost) or close
ahead (the overtaking/avoiding path matters), and falls to w_min when nobody is near or a car behind is
dropping back faster than c_0. c_0 > 0 keeps a car that sits right behind at equal speed (slipstream) in
play. ``ScheduledSamplingPolicy`` is the sampling-planner policy with this weight.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.planning.types import PlanResult
from hybrid_planner_ros.sim.policies import IRPProvider, Observation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WStratSchedule:
    """Parameters of the schedule (module doc); units in the names."""

    w_max: float = 1e4
    w_min: float = 0.0
    behind_range_m: float = 40.0
    ahead_range_m: float = 30.0
    closing_ref_mps: float = 5.0
    closing_offset_mps: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.w_max) and np.isfinite(self.w_min) and 0.0 <= self.w_min <= self.w_max):
            raise ValueError(f"need 0 <= w_min <= w_max (finite), got {self.w_min}, {self.w_max}")
        for name in ("behind_range_m", "ahead_range_m", "closing_ref_mps"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not np.isfinite(self.closing_offset_mps):
            raise ValueError(f"closing_offset_mps must be finite, got {self.closing_offset_mps}")

    def as_dict(self) -> dict:
        return asdict(self)

    def factor(self, gaps_m: FloatArray, closing_mps: FloatArray) -> float:
        """f in [0, 1] for opponents at wrapped gaps ``gaps_m`` (> 0 ahead) with closing speeds
        ``closing_mps`` = s_dot_opponent - s_dot_ego (used for cars behind); 0 with no opponent."""
        g = np.asarray(gaps_m, dtype=np.float64).ravel()
        c = np.asarray(closing_mps, dtype=np.float64).ravel()
        if g.shape != c.shape:
            raise ValueError(f"gaps and closing speeds must have the same size, got {g.size} and {c.size}")
        if g.size == 0:
            return 0.0
        behind = g < 0.0
        prox = np.clip(1.0 - np.where(behind, -g / self.behind_range_m, g / self.ahead_range_m), 0.0, 1.0)
        closing = np.clip((c + self.closing_offset_mps) / self.closing_ref_mps, 0.0, 1.0)
        f = np.where(behind, prox * closing, prox)
        return float(np.max(f))

    def weight_from_factor(self, factor: float) -> float:
        return float(self.w_min + (self.w_max - self.w_min) * np.clip(factor, 0.0, 1.0))

    def weight(self, agent_index: int, observation: Observation, lap_length_m: float) -> float:
        """w_strat of agent ``agent_index`` from the observation (module doc)."""
        others = np.arange(observation.n_agents) != agent_index
        half = 0.5 * lap_length_m
        gaps = np.mod(observation.s_m[others] - observation.s_m[agent_index] + half, lap_length_m) - half
        closing = observation.s_dot_mps[others] - observation.s_dot_mps[agent_index]
        return self.weight_from_factor(self.factor(gaps, closing))


class ScheduledSamplingPolicy:
    """The sampling-planner policy (sim.SamplingPolicy) with w_strat from ``schedule`` at every call.

    planner: a SamplingPlanner (or a wrapper with the same ``plan`` and ``reference``); p_vel: the speed
    scale when no provider is given; irp_provider: the IRP / p_vel hook. ``weights`` lists every weight used.
    """

    def __init__(self, planner, schedule: WStratSchedule, p_vel: float = 1.0, irp_provider: IRPProvider | None = None) -> None:
        if not isinstance(schedule, WStratSchedule):
            raise ValueError(f"schedule must be a WStratSchedule, got {type(schedule).__name__}")
        if not (np.isfinite(p_vel) and p_vel > 0.0):
            raise ValueError(f"p_vel must be a finite number > 0, got {p_vel}")
        self.planner, self.schedule, self.p_vel, self.irp_provider = planner, schedule, float(p_vel), irp_provider
        self.lap_length_m = float(planner.reference.length_m)
        self.weights: list[float] = []

    def __call__(self, agent_index: int, observation: Observation) -> PlanResult:
        w = self.schedule.weight(agent_index, observation, self.lap_length_m)
        self.weights.append(w)
        state = observation.frenet_state(agent_index)
        predictions = observation.predictions_of_others(agent_index)
        irp, p_vel = (None, self.p_vel) if self.irp_provider is None else self.irp_provider(agent_index, observation.time_s, observation)
        return self.planner.plan(state, predictions, irp=irp, p_vel=float(p_vel), w_strat=w)
