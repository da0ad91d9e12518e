"""Situation-aware weight of the strategic term: w_strat per planning call (config/sampling_planner.yaml, ``schedule``).

For the planned car e and every opponent i, with the wrapped arc-length gap g_i = wrap(s_i - s_e) [m]
(> 0: i is ahead) and the Frenet speeds s_dot [m/s]:

    behind (g_i < 0):  f_i = prox(-g_i / R_behind) * clip((c_i + c_0) / c_ref, 0, 1),  c_i = s_dot_i - s_dot_e
    ahead  (g_i >= 0): f_i = prox( g_i / R_ahead)                     (R_ahead = 0: f_i = 0, blocks only)
    prox(x) = clip(1 - x, 0, 1),   f = max_i f_i,   w = w_strat * f   (schedule off: w = w_strat)

so the strategic term counts when an opponent is close behind and closing (a block is worth its cost) or
close ahead (the overtaking path matters), and fades out when nobody is near or a car behind drops back
faster than c_0. c_0 > 0 keeps a car sitting right behind at equal speed (slipstream) in play.
With H = ``pass_hold_gap_m`` > 0 a car less than H behind counts as ahead (f_i = 1 while R_ahead > 0): it is still being
passed, and the IRP keeps its passing shift until then (irp.pass_hold_gap_m), so the weight must not fade
as it would for a car behind that drops back.

Two safety rules (each off at 0):
    alongside:  f is scaled by clip((min_i |g_i| - A) / (F - A), 0, 1), A = ``alongside_gap_m``,
                F = ``clear_gap_m`` (F <= A: a step at A): 0 while a car is beside the ego (a lateral move
                towards the IRP would cut across it, so only J_perf decides), full once every car is F clear;
    no brake test: p_vel >= P = ``behind_min_p_vel`` while a car behind counts (f_i > 0 for some g_i < 0):
                a speed strategy below P in front of a closing car invites it into the ego's gearbox.
The simulator's SamplingPolicy and the sampling_planner node both call ``WStratSchedule.weight`` and
``WStratSchedule.speed_scale``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.settings import check_fields, load_section, setting

SCHEDULE_SECTION = "schedule"


@dataclass(frozen=True)
class WStratSchedule:
    """Parameters of the schedule (module doc); units in the names."""

    enabled: bool = setting("scale w_strat by the situation factor f (false: the fixed weight w_strat)")
    behind_range_m: float = setting("R_behind: a car behind counts within this gap", "m", 0.1, 1000.0)
    ahead_range_m: float = setting("R_ahead: a car ahead counts within this gap; 0 = a car ahead never counts (blocks only)", "m", 0.0, 1000.0)
    closing_ref_mps: float = setting("c_ref: closing speed at which a car behind counts fully", "m/s", 0.01, 100.0)
    closing_offset_mps: float = setting("c_0: a car behind counts until it drops back faster than this", "m/s", -100.0, 100.0)
    alongside_gap_m: float = setting("A: f = 0 while a car is within this gap along s (beside the ego); 0 = off", "m", 0.0, 100.0)
    clear_gap_m: float = setting("F: f is back in full once every car is this far along s (<= A: a step at A)", "m", 0.0, 100.0)
    behind_min_p_vel: float = setting("P: p_vel is at least this while a car behind counts; 0 = off", "", 0.0, 2.0)
    pass_hold_gap_m: float = setting("H: a car less than this behind counts as one being passed (as a car ahead); 0 = off", "m", 0.0, 100.0)

    def __post_init__(self) -> None:
        check_fields(self, "schedule")

    def factor(self, gaps_m: ArrayLike, closing_mps: ArrayLike) -> float:
        """f in [0, 1] for opponents at wrapped gaps ``gaps_m`` (> 0 ahead) with closing speeds
        ``closing_mps`` = s_dot_opponent - s_dot_ego (used for cars behind); 0 with no opponent."""
        g = np.asarray(gaps_m, dtype=np.float64).ravel()
        c = np.asarray(closing_mps, dtype=np.float64).ravel()
        if g.shape != c.shape:
            raise ValueError(f"gaps and closing speeds must have the same size, got {g.size} and {c.size}")
        if g.size == 0:
            return 0.0
        return float(np.max(self._factors(g, c))) * self._clearance(g)

    def _clearance(self, g: np.ndarray) -> float:
        """The alongside rule's scale of f (module doc): 1 with the rule off."""
        nearest, a, f = float(np.min(np.abs(g))), self.alongside_gap_m, self.clear_gap_m
        if a <= 0.0 and f <= 0.0:
            return 1.0
        if f <= a:
            return float(nearest >= a)
        return float(np.clip((nearest - a) / (f - a), 0.0, 1.0))

    def _factors(self, g: np.ndarray, c: np.ndarray) -> np.ndarray:
        """f_i of every opponent (module doc), before the alongside rule."""
        behind = g < -self.pass_hold_gap_m  # H = 0: g < 0
        ahead = np.maximum(g, 0.0) / self.ahead_range_m if self.ahead_range_m > 0.0 else np.inf
        prox = np.clip(1.0 - np.where(behind, -g / self.behind_range_m, ahead), 0.0, 1.0)
        closing = np.clip((c + self.closing_offset_mps) / self.closing_ref_mps, 0.0, 1.0)
        return np.where(behind, prox * closing, prox)

    def weight(
        self, w_strat: float, ego_s_m: float, ego_s_dot_mps: float, others_s_m: ArrayLike, others_s_dot_mps: ArrayLike, lap_length_m: float
    ) -> float:
        """The weight of J_strat for the car at (ego_s_m, ego_s_dot_mps) among the others (module doc)."""
        if not self.enabled:
            return float(w_strat)
        return float(w_strat) * self.factor(*_gaps_and_closing(ego_s_m, ego_s_dot_mps, others_s_m, others_s_dot_mps, lap_length_m))

    def speed_scale(
        self, p_vel: float, ego_s_m: float, ego_s_dot_mps: float, others_s_m: ArrayLike, others_s_dot_mps: ArrayLike, lap_length_m: float
    ) -> float:
        """p_vel under the no-brake-test rule (module doc): unchanged with the schedule or the rule off."""
        if not self.enabled or self.behind_min_p_vel <= 0.0 or p_vel >= self.behind_min_p_vel:
            return float(p_vel)
        g, c = _gaps_and_closing(ego_s_m, ego_s_dot_mps, others_s_m, others_s_dot_mps, lap_length_m)
        behind = g < -self.pass_hold_gap_m
        if g.size and np.any(behind & (self._factors(g, c) > 0.0)):
            return float(self.behind_min_p_vel)
        return float(p_vel)


def _gaps_and_closing(
    ego_s_m: float, ego_s_dot_mps: float, others_s_m: ArrayLike, others_s_dot_mps: ArrayLike, lap_length_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Wrapped gaps g_i [m] (> 0 ahead) and closing speeds c_i = s_dot_i - s_dot_e [m/s], flat arrays."""
    gaps = wrap_gap(np.asarray(others_s_m, dtype=np.float64).ravel() - ego_s_m, lap_length_m)
    closing = np.asarray(others_s_dot_mps, dtype=np.float64).ravel() - ego_s_dot_mps
    if gaps.shape != closing.shape:
        raise ValueError(f"gaps and closing speeds must have the same size, got {gaps.size} and {closing.size}")
    return gaps, closing


def load_schedule(path=None) -> WStratSchedule:
    """The schedule of config/sampling_planner.yaml (``schedule`` section), ``path``'s keys laid over it."""
    return load_section(WStratSchedule, "sampling_planner", SCHEDULE_SECTION, path)
