"""Speed profile on a closed path from the vehicle's limits: forward/backward pass under a gg ellipse."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]


def speed_profile(kappa_1pm: FloatArray, ds_m: float, vehicle: VehicleParams) -> FloatArray:
    """Fastest speed v(s) [m/s] on a closed path sampled every ``ds_m`` with curvature ``kappa_1pm``.

    Limits: v <= v_max and v^2 |kappa| <= ay_max (cornering); along the path the longitudinal acceleration
    must stay inside the ellipse (ax/ax_lim)^2 + (ay/ay_max)^2 <= 1 with ax_lim = ax_max (drive) or
    |ax_min| (braking), the drive force also <= power / v, and drag F = c v^2 slows the car in both cases.
    Forward pass: v_k+1^2 = v_k^2 + 2 ds (a_drive(v_k) - c v_k^2 / m); backward pass mirrors it with braking.
    The loop is closed by running three laps and keeping the middle one.
    """
    kappa = np.abs(np.asarray(kappa_1pm, dtype=np.float64))
    n = kappa.size
    v_corner = np.sqrt(vehicle.ay_max_mps2 / np.maximum(kappa, 1e-9))
    v_cap = np.minimum(v_corner, vehicle.v_max_mps)
    cap3 = np.tile(v_cap, 3)
    kappa3 = np.tile(kappa, 3)
    drag_per_mass = vehicle.drag_coeff_kgpm / vehicle.mass_kg

    def grip_fraction(v: float, k: float) -> float:
        ratio = v * v * k / vehicle.ay_max_mps2
        return np.sqrt(max(0.0, 1.0 - ratio * ratio))

    # The grip left for ax is taken at the faster end of each step and the larger curvature of its two
    # samples (one fixed-point update), so the ellipse holds at both ends, not just at one.
    forward = cap3.copy()
    for i in range(1, 3 * n):
        v = forward[i - 1]
        k = max(kappa3[i - 1], kappa3[i])
        a_power = vehicle.power_w / (vehicle.mass_kg * max(v, 1.0)) - drag_per_mass * v * v
        v_new = v
        for _ in range(2):
            a = min(vehicle.ax_max_mps2 * grip_fraction(max(v, v_new), k) - drag_per_mass * v * v, a_power)
            v_new = min(cap3[i], np.sqrt(max(v * v + 2.0 * ds_m * a, 0.0)))
        forward[i] = v_new
    backward = forward.copy()
    for i in range(3 * n - 2, -1, -1):
        v = backward[i + 1]
        k = max(kappa3[i], kappa3[i + 1])
        v_new = v
        for _ in range(2):
            a_brake = -vehicle.ax_min_mps2 * grip_fraction(max(v, v_new), k) + drag_per_mass * v * v
            v_new = min(backward[i], np.sqrt(v * v + 2.0 * ds_m * a_brake))
        backward[i] = v_new
    return backward[n : 2 * n].copy()


def lap_time_s(v_mps: FloatArray, ds_m: float) -> float:
    """Lap time of a closed profile: sum of ds over the mean speed of each segment."""
    v = np.asarray(v_mps, dtype=np.float64)
    v_mean = 0.5 * (v + np.roll(v, -1))
    return float(np.sum(ds_m / np.maximum(v_mean, 1e-6)))
