"""Feasibility checks of a candidate pool, vectorised over (candidates, steps), and their soft violations.

Checks, applied in this order for the counts:
1. curvature:    max_t |kappa| <= kappa_max                         violation (max|kappa| - kappa_max) / kappa_max
2. bounds:       -w_r(s) + h <= d <= w_l(s) - h for all t (to 1e-9 m), violation in metres beyond the corridor
                 h = width / 2 + bound margin
3. acceleration: the tyre demand a_t = ax + c_d v^2 / m (drag helps braking, costs drive force) and ay
                 inside the gg shape with limits reduced by the margin m_a:
                   ax_lim = min(ax_max, P / (m v)) - m_a   if a_t >= 0   (traction or power)
                   ax_lim = |ax_min| - m_a                 if a_t < 0
                   ay_lim = ay_max - m_a
                 ellipse (a_t/ax_lim)^2 + (ay/ay_lim)^2 <= 1 or diamond |a_t|/ax_lim + |ay|/ay_lim <= 1;
                 also 0 <= s_dot and v <= v_max + tolerance. violation = max(shape - 1, speed excess / v_max).
The total violation (sum of the three) ranks candidates when none is feasible (the soft fallback).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.planning.candidates import Candidates
from hybrid_planner_ros.planning.config import GGShape, PlannerConfig
from hybrid_planner_ros.planning.types import CheckCounts
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]

# Smallest acceleration limit after the margin, so a large margin cannot divide by zero.
MIN_LIMIT_MPS2 = 0.1
# The outermost end offsets are sampled exactly on the shrunk bounds, so their bounds value is 0 up to
# rounding: without a tolerance the last bit of the arithmetic decided whether they passed.
BOUNDS_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class Feasibility:
    """Per-candidate results (n_candidates,): feasible mask, the three violations (>= 0) and the counts."""

    feasible: NDArray[np.bool_]
    curvature_violation: FloatArray
    bounds_violation_m: FloatArray
    acceleration_violation: FloatArray
    counts: CheckCounts

    @property
    def total_violation(self) -> FloatArray:
        return self.curvature_violation + self.bounds_violation_m + self.acceleration_violation


def check_feasibility(cands: Candidates, vehicle: VehicleParams, config: PlannerConfig) -> Feasibility:
    """Run the three checks (module doc) on every candidate; returns masks, violations and sequential counts."""
    kin = cands.computed_kin("check_feasibility")
    h = 0.5 * vehicle.width_m + config.bound_margin_m
    kappa_max = vehicle.max_curvature_1pm
    curvature = (np.abs(kin.kappa_1pm).max(axis=-1) - kappa_max).ravel() / kappa_max
    upper = cands.w_left_m - h
    lower = h - cands.w_right_m
    bounds = np.maximum(cands.d_m - upper, lower - cands.d_m).max(axis=-1).ravel()

    margin = config.gg_margin_mps2
    v = kin.v_mps
    a_t = kin.ax_mps2 + (vehicle.drag_coeff_kgpm / vehicle.mass_kg) * v * v
    drive_lim = np.maximum(np.minimum(vehicle.ax_max_mps2, vehicle.power_w / (vehicle.mass_kg * v)) - margin, MIN_LIMIT_MPS2)
    brake_lim = max(-vehicle.ax_min_mps2 - margin, MIN_LIMIT_MPS2)
    inv_ay_lim = 1.0 / max(vehicle.ay_max_mps2 - margin, MIN_LIMIT_MPS2)
    rx = a_t / np.where(a_t >= 0.0, drive_lim, brake_lim)
    ry = kin.ay_mps2 * inv_ay_lim
    if config.gg_shape is GGShape.ELLIPSE:
        usage = rx * rx + ry * ry
    else:
        usage = np.abs(rx) + np.abs(ry)
    acceleration = usage.max(axis=-1) - 1.0
    v_max = vehicle.v_max_mps
    speed_excess = np.maximum((v - (v_max + config.speed_tolerance_mps)) / v_max, 0.0).max(axis=-1)
    backwards = np.maximum(-cands.s_dot_mps, 0.0).max(axis=-1) / v_max  # longitudinal: (n_lon,)
    acceleration = np.maximum(acceleration, np.maximum(speed_excess, backwards)).ravel()
    return from_violations(curvature, bounds, acceleration)


def from_violations(curvature: FloatArray, bounds: FloatArray, acceleration: FloatArray) -> Feasibility:
    """Feasibility from the signed per-candidate check values (<= 0: passed), with the sequential counts."""
    ok_curv = curvature <= 0.0
    ok_bounds = bounds <= BOUNDS_TOLERANCE_M
    ok_acc = acceleration <= 0.0
    after_curv = ok_curv
    after_bounds = after_curv & ok_bounds
    feasible = after_bounds & ok_acc
    n = curvature.size
    counts = CheckCounts(
        total=n,
        removed_curvature=int(n - np.count_nonzero(after_curv)),
        removed_bounds=int(np.count_nonzero(after_curv) - np.count_nonzero(after_bounds)),
        removed_acceleration=int(np.count_nonzero(after_bounds) - np.count_nonzero(feasible)),
        feasible=int(np.count_nonzero(feasible)),
    )
    bounds_violation = np.where(ok_bounds, 0.0, bounds)
    return Feasibility(feasible, np.maximum(curvature, 0.0), bounds_violation, np.maximum(acceleration, 0.0), counts)
