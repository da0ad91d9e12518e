"""The planner's evaluation in compiled passes: path kinematics, the three checks and the cost of every candidate.

``evaluate_pool`` computes, for each candidate and each time step, exactly the quantities of
kinematics.py, feasibility.py and cost.py (same equations, same floors, same order of operations), and
reduces them per candidate to what the planner needs: the curvature, bounds and acceleration violations,
J_perf and J_strat. For each lateral row, the step values of all its candidates (every longitudinal profile,
n_lon * n_t steps) go to buffers in one loop without reductions or calls, which the compiler vectorises, and
each candidate's maxima and sums follow. The proximity term's lateral
Gaussians exp(-b dd^2) use ``exp_nonpositive``, plain arithmetic that vectorises, not libm's exp: a
scalar libm call in a compiled loop, or numpy's exp on a host without AVX-512, costs about 5 ns a value
(72,000 values a cycle with two opponents). That is what makes it faster than the numpy path (about 90
full-array passes, each a trip through memory, docs/benchmarks.md); the numpy path stays the reference
(test/test_planner_fused.py checks the same feasible set, the same choice and costs equal to 1e-9
relative on random states of both tracks). Sums run in time order, so costs differ from numpy's pairwise
sums in the last bits only.

Layout: longitudinal arrays (n_lon, n_t); lateral arrays (n_lat_all, n_lon, n_t) with n_lat_all = n_sets *
n_lat; results (n_lat_all * n_lon,) in the planner's candidate order. Compiled by numba on first use and
cached on disk (``cache=True``), so a process after the first loads it in well under a second;
``warm_up()`` does that at planner creation, not in the first cycle.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from hybrid_planner_ros.planning.candidates import Candidates, path_kinematics_at, quintic_at, track_relative_at
from hybrid_planner_ros.planning.config import GGShape, PlannerConfig
from hybrid_planner_ros.planning.cost import Costs
from hybrid_planner_ros.planning.feasibility import BOUNDS_TOLERANCE_M, MIN_LIMIT_MPS2, Feasibility
from hybrid_planner_ros.planning.types import IRP, CheckCounts, Predictions
from hybrid_planner_ros.vehicle import VehicleParams

# Order of the scalar parameters handed to the kernel (one float64 array, so the signature stays short).
PARAMETERS = (
    "min_s_dot",
    "kappa_max",
    "half_width",
    "drag_per_mass",
    "ax_max",
    "power",
    "margin",
    "min_limit",
    "brake_lim",
    "inv_ay_lim",
    "ellipse",
    "v_max",
    "speed_tol",
    "w_velocity",
    "w_curvature",
    "w_raceline",
    "p_vel",
    "proximity_dd",
    "dt",
    "strat_scale",
    "has_irp",
    "mass",
    "bounds_tolerance",
    "all_costs",
)


# exp(y) - 1 - y = y^2 q(y) for |y| <= 0.342: q's Taylor coefficients 1/2!, ..., 1/12!.
_Q = tuple(1.0 / math.factorial(k) for k in range(2, 13))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def exp_nonpositive(x):
    """exp(x) for x <= 0 to about 8e-13 relative, in multiplications only: exp(x / 2048) by its Taylor
    series to degree 12 (|x / 2048| <= 0.342 once x is floored at -700), squared 11 times. The series is
    summed by Estrin's scheme (pairs, then pairs of pairs), 1 added last: Horner's rule is one chain of 24
    dependent operations, which left the compiled loop waiting on latency (0.14 against 0.10 ms for a cycle's
    31,000 values on the AVX2-only host). Below -700 it gives e^-700 (1e-304) where libm gives less: nothing
    a cost of order 1 can tell."""
    y = max(x, -700.0) * (1.0 / 2048.0)
    y2 = y * y
    y4 = y2 * y2
    q2, q3, q4, q5, q6, q7, q8, q9, q10, q11, q12 = _Q
    low = (q2 + q3 * y) + (q4 + q5 * y) * y2
    high = ((q6 + q7 * y) + (q8 + q9 * y) * y2) + ((q10 + q11 * y) + q12 * y2) * y4
    p = 1.0 + (y + y2 * (low + high * y4))
    # 2^11 = 2048 squarings, written out: a loop here is left as a loop inside the caller's vectorised one.
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def lateral_factor(d, d_opp, b_dd):
    """The proximity term's lateral Gaussian exp(-b dd^2) of one step (cost.py's expression)."""
    gap = d - d_opp
    return exp_nonpositive(-b_dd * (gap * gap))


@njit(cache=True, nogil=True, error_model="numpy")
def evaluate_pool(
    s_dot,
    s_ddot,
    kappa_ref,
    dkappa_ref,
    w_left,
    w_right,
    inv_v_ref,
    irp_offset,
    lat_c,
    basis5,
    blend,
    shift,
    shift_dot,
    shift_ddot,
    n_sets,
    along,
    d_opp,
    prm,
):
    """Per-candidate (curvature violation, bounds violation [m], acceleration violation, J_perf, J_strat)
    (module doc). The lateral profiles are computed here from the quintics' coefficients lat_c (n_lat, n_lon,
    6), the basis and set 1's shift (candidates.LateralSource), with the expressions of candidates.py.
    along (n_opp, n_lon, n_t): w_pr exp(-a ds_i^2); d_opp (n_opp, n_t): the opponents' offsets, for the
    lateral factor exp(-b dd_i^2). With the parameter all_costs 0, J_perf and J_strat are inf for a candidate
    that fails a check (feasibility.from_violations' rule) and are not computed."""
    n_lat_one, n_lon, _ = lat_c.shape
    n_t = basis5.shape[2]
    n_lat = n_sets * n_lat_one
    b0, b1, b2 = basis5[0], basis5[1], basis5[2]
    n_opp = along.shape[0]
    n = n_lat * n_lon
    curvature = np.empty(n)
    bounds = np.empty(n)
    acceleration = np.empty(n)
    performance = np.empty(n)
    strategy = np.empty(n)
    min_s_dot, kappa_max, h = prm[0], prm[1], prm[2]
    drag_per_mass, ax_max, power, margin, min_limit, mass = prm[3], prm[4], prm[5], prm[6], prm[7], prm[21]
    brake_lim, inv_ay_lim, ellipse, v_max, speed_tol = prm[8], prm[9], prm[10] > 0.5, prm[11], prm[12]
    w_v, w_k, w_rl, p_vel, b_dd, dt, strat_scale, has_irp = prm[13], prm[14], prm[15], prm[16], prm[17], prm[18], prm[19], prm[20] > 0.5
    bounds_tolerance, all_costs = prm[22], prm[23] > 0.5
    backwards = np.empty(n_lon)
    for j in range(n_lon):
        worst = 0.0
        for t in range(n_t):
            worst = max(worst, max(-s_dot[j, t], 0.0))
        backwards[j] = worst / v_max
    # Per-step values go to buffers in a loop without reductions or calls, which the compiler vectorises; the
    # reductions (max, time sums in order) follow per candidate. The buffers hold one lateral row's candidates
    # of every longitudinal profile, (n_lon, n_t) flattened, so that the main loop runs over n_lon * n_t steps
    # at once: one candidate's 30 steps left its long chains of divisions and roots waiting on latency.
    n_steps = n_lon * n_t
    kappa_b = np.empty(n_steps)
    abs_kappa_b = np.empty(n_steps)
    v_b = np.empty(n_steps)
    bound_b = np.empty(n_steps)
    usage_b = np.empty(n_steps)
    excess_b = np.empty(n_steps)
    value_b = np.empty(n_t)
    d_b = np.empty(n_steps)
    d1_b = np.empty(n_steps)
    d2_b = np.empty(n_steps)
    inv_s_dot = np.empty(n_steps)
    upper = np.empty(n_steps)
    lower = np.empty(n_steps)
    for j in range(n_lon):
        for t in range(n_t):
            inv_s_dot[j * n_t + t] = 1.0 / max(s_dot[j, t], min_s_dot)
            upper[j * n_t + t] = w_left[j, t] - h
            lower[j * n_t + t] = h - w_right[j, t]
    s_dot_f, s_ddot_f, kappa_ref_f, dkappa_ref_f = s_dot.ravel(), s_ddot.ravel(), kappa_ref.ravel(), dkappa_ref.ravel()
    for i in range(n_lat):
        track_relative = i >= n_lat_one
        row = i - n_lat_one if track_relative else i
        # The profiles first, in loops of their own (a branch inside the main loop stops it vectorising).
        for j in range(n_lon):
            c0, c1, c2, c3, c4, c5 = lat_c[row, j, 0], lat_c[row, j, 1], lat_c[row, j, 2], lat_c[row, j, 3], lat_c[row, j, 4], lat_c[row, j, 5]
            first = j * n_t
            if track_relative:
                for t in range(n_t):
                    dd0, dd1, dd2 = quintic_at(c0, c1, c2, c3, c4, c5, b0, b1, b2, t)
                    d_b[first + t], d1_b[first + t], d2_b[first + t] = track_relative_at(
                        dd0, dd1, dd2, blend[0, t], blend[1, t], blend[2, t], shift[j, t], shift_dot[j, t], shift_ddot[j, t]
                    )
            else:
                for t in range(n_t):
                    d_b[first + t], d1_b[first + t], d2_b[first + t] = quintic_at(c0, c1, c2, c3, c4, c5, b0, b1, b2, t)
        for m in range(n_steps):
            sd, sdd, kr, dkr = s_dot_f[m], s_ddot_f[m], kappa_ref_f[m], dkappa_ref_f[m]
            dd0, dd1, dd2 = d_b[m], d1_b[m], d2_b[m]
            # -- kinematics (kinematics.py) --
            kappa, v, ax, _, _ = path_kinematics_at(sd, sdd, dd0, dd1, dd2, kr, dkr, inv_s_dot[m])
            ay = v * v * kappa
            # -- checks (feasibility.py) --
            kappa_b[m] = kappa
            abs_kappa_b[m] = abs(kappa)
            v_b[m] = v
            bound_b[m] = max(dd0 - upper[m], lower[m] - dd0)
            a_t = ax + drag_per_mass * v * v
            drive = max(min(ax_max, power / (mass * v)) - margin, min_limit)
            rx = a_t / (drive if a_t >= 0.0 else brake_lim)
            ry = ay * inv_ay_lim
            usage_b[m] = rx * rx + ry * ry if ellipse else abs(rx) + abs(ry)
            excess_b[m] = v - (v_max + speed_tol)  # divided by v_max after the max (below)
        for j in range(n_lon):
            k = i * n_lon + j
            first = j * n_t
            max_abs_kappa = -np.inf
            max_bounds = -np.inf
            max_usage = -np.inf
            max_over = -np.inf
            for t in range(first, first + n_t):
                max_abs_kappa = max(max_abs_kappa, abs_kappa_b[t])
                max_bounds = max(max_bounds, bound_b[t])
                max_usage = max(max_usage, usage_b[t])
                max_over = max(max_over, excess_b[t])
            # max_t max(over_t / v_max, 0) in one division: a correctly rounded division by v_max > 0 keeps the
            # order, so the largest quotient is the quotient of the largest (the same bits, a division less a step).
            max_excess = max(max_over / v_max, 0.0)
            curvature[k] = (max_abs_kappa - kappa_max) / kappa_max
            bounds[k] = max_bounds
            acceleration[k] = max(max_usage - 1.0, max(max_excess, backwards[j]))
            if not all_costs and not (curvature[k] <= 0.0 and bounds[k] <= bounds_tolerance and acceleration[k] <= 0.0):
                # A candidate that fails a check is never chosen while another passes (the planner asks again
                # with all_costs when none passes): its cost, more than half the pass, is not computed.
                performance[k] = np.inf
                strategy[k] = np.inf
                continue
            # -- cost (cost.py) --
            for t in range(n_t):
                rel = v_b[first + t] * inv_v_ref[j, t] - p_vel
                dk = kappa_b[first + t] - kappa_ref[j, t]
                dd0 = d_b[first + t]
                value_b[t] = w_v * (rel * rel) + w_k * (dk * dk) + w_rl * (dd0 * dd0)
            # Two opponents per loop: two independent exp chains per step keep the pipelines fuller. The sum
            # is still opponent by opponent, in order.
            o = 0
            while o + 1 < n_opp:
                for t in range(n_t):
                    term = along[o, j, t] * lateral_factor(d_b[first + t], d_opp[o, t], b_dd)
                    term_next = along[o + 1, j, t] * lateral_factor(d_b[first + t], d_opp[o + 1, t], b_dd)
                    value_b[t] = (value_b[t] + term) + term_next
                o += 2
            if o < n_opp:
                for t in range(n_t):
                    value_b[t] = value_b[t] + along[o, j, t] * lateral_factor(d_b[first + t], d_opp[o, t], b_dd)
            integral = 0.0
            deviation = 0.0
            for t in range(n_t):
                integral += value_b[t]
                if has_irp:
                    deviation += abs(d_b[first + t] - irp_offset[j, t])
            performance[k] = integral * dt
            strategy[k] = deviation * strat_scale
    return curvature, bounds, acceleration, performance, strategy


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interp_into(x, xp, fp, out):
    """np.interp(x, xp, fp) into ``out`` for increasing x and xp, with numpy's formula slope (x - xp_j) + fp_j
    and its end values, so the same bits; written out because numba's np.interp takes seconds to compile,
    which every node would pay on its first start."""
    n = xp.size
    j = 0
    for i in range(x.size):
        value = x[i]
        if value <= xp[0]:
            out[i] = fp[0]
            continue
        if value >= xp[n - 1]:
            out[i] = fp[n - 1]
            continue
        while xp[j + 1] <= value:
            j += 1
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        out[i] = slope * (value - xp[j]) + fp[j]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _opponent_track_into(times, pred_s, pred_d, t_s, length_m, s_unwrapped, s_at, d_at):
    """cost.opponents_at for one opponent, the same bits: its s unwrapped from the first stamp (gaps wrapped
    to [-L/2, L/2), summed first, then added to s0, in numpy's order) and its d at t_s, s extrapolated past
    the last stamp at the last segment's speed and d held."""
    n_pred = pred_s.size
    half = 0.5 * length_m
    s_unwrapped[0] = pred_s[0]
    travelled = 0.0
    for k in range(1, n_pred):
        travelled += np.mod(pred_s[k] - pred_s[k - 1] + half, length_m) - half
        s_unwrapped[k] = pred_s[0] + travelled
    _interp_into(t_s, times, s_unwrapped, s_at)
    _interp_into(t_s, times, pred_d, d_at)
    rate = (s_unwrapped[n_pred - 1] - s_unwrapped[n_pred - 2]) / (times[n_pred - 1] - times[n_pred - 2])
    for t in range(t_s.size):
        if t_s[t] > times[n_pred - 1]:
            s_at[t] += (t_s[t] - times[n_pred - 1]) * rate


@njit(cache=True, nogil=True, error_model="numpy")
def _irp_offsets(s_m, xs, ds, anchor_m, periodic, length_m):
    """IRP.offset_at of a (n_lon, n_t) grid from IRP.interpolation's (xs, ds, anchor, periodic), the same bits:
    the same mapping, then np.interp's formula slope (x - xs_j) + ds_j with its end values, the segment found
    from the previous value's (a row of s rises with time) or by bisection when s went back."""
    n_lon, n_t = s_m.shape
    n = xs.size
    half = 0.5 * length_m
    out = np.empty((n_lon, n_t))
    j = 0
    for row in range(n_lon):
        for t in range(n_t):
            if periodic:
                x = np.mod(s_m[row, t] - anchor_m, length_m) + anchor_m
            else:
                x = anchor_m + (np.mod(s_m[row, t] - anchor_m + half, length_m) - half)
            if x <= xs[0]:
                out[row, t] = ds[0]
                continue
            if x >= xs[n - 1]:
                out[row, t] = ds[n - 1]
                continue
            if xs[j] > x:
                j = np.searchsorted(xs, x, side="right") - 1
            while xs[j + 1] <= x:
                j += 1
            slope = (ds[j + 1] - ds[j]) / (xs[j + 1] - xs[j])
            out[row, t] = slope * (x - xs[j]) + ds[j]
    return out


def irp_offsets(irp: IRP, s_m: np.ndarray, lap_length_m: float) -> np.ndarray:
    """``irp.offset_at(s_m, lap_length_m)`` of a (n_lon, n_t) grid in one compiled pass (the same bits)."""
    xs, ds, anchor_m, periodic = irp.interpolation(lap_length_m)
    return _irp_offsets(np.ascontiguousarray(s_m), np.array(xs, order="C"), np.array(ds, order="C"), anchor_m, periodic, float(lap_length_m))


@njit(cache=True, nogil=True, error_model="numpy")
def opponents_at(t_s, pred_t, pred_s, pred_d, length_m):
    """cost.opponents_at compiled, the same bits: s (unwrapped) and d (n_opp, n_t) at t_s."""
    n_opp, n_pred = pred_s.shape
    s_out = np.empty((n_opp, t_s.size))
    d_out = np.empty((n_opp, t_s.size))
    s_unwrapped = np.empty(n_pred)
    for o in range(n_opp):
        _opponent_track_into(pred_t[o], pred_s[o], pred_d[o], t_s, length_m, s_unwrapped, s_out[o], d_out[o])
    return s_out, d_out


@njit(cache=True, nogil=True, error_model="numpy")
def proximity_factors(s_m, t_s, pred_t, pred_s, pred_d, length_m, w_proximity, a_ds):
    """cost.proximity_along in one compiled pass: the opponents' s and d at t_s (``_opponent_track_into``);
    returns w_pr exp(-a ds^2) (n_opp, n_lon, n_t) with ds the wrapped gap to each candidate's s, and
    d_opp (n_opp, n_t)."""
    n_opp, n_pred = pred_s.shape
    n_lon, n_t = s_m.shape
    half = 0.5 * length_m
    along = np.empty((n_opp, n_lon, n_t))
    d_opp = np.empty((n_opp, n_t))
    s_unwrapped = np.empty(n_pred)
    s_at = np.empty(n_t)
    for o in range(n_opp):
        _opponent_track_into(pred_t[o], pred_s[o], pred_d[o], t_s, length_m, s_unwrapped, s_at, d_opp[o])
        for j in range(n_lon):
            for t in range(n_t):
                gap = np.mod(s_m[j, t] - s_at[t] + half, length_m) - half
                along[o, j, t] = w_proximity * np.exp(-a_ds * gap * gap)
    return along, d_opp


_P_VEL, _DT, _STRAT_SCALE, _HAS_IRP, _ALL_COSTS = (PARAMETERS.index(name) for name in ("p_vel", "dt", "strat_scale", "has_irp", "all_costs"))


@lru_cache(maxsize=8)
def _static_parameters(vehicle: VehicleParams, config: PlannerConfig) -> np.ndarray:
    """The kernel's parameters that depend on the car and the settings only (the per-call ones left at 0)."""
    margin = config.gg_margin_mps2
    values = {
        "min_s_dot": config.min_s_dot_mps,
        "kappa_max": vehicle.max_curvature_1pm,
        "half_width": 0.5 * vehicle.width_m + config.bound_margin_m,
        "drag_per_mass": vehicle.drag_coeff_kgpm / vehicle.mass_kg,
        "ax_max": vehicle.ax_max_mps2,
        "power": vehicle.power_w,
        "margin": margin,
        "min_limit": MIN_LIMIT_MPS2,
        "brake_lim": max(-vehicle.ax_min_mps2 - margin, MIN_LIMIT_MPS2),
        "inv_ay_lim": 1.0 / max(vehicle.ay_max_mps2 - margin, MIN_LIMIT_MPS2),
        "ellipse": float(config.gg_shape is GGShape.ELLIPSE),
        "v_max": vehicle.v_max_mps,
        "speed_tol": config.speed_tolerance_mps,
        "w_velocity": config.w_velocity,
        "w_curvature": config.w_curvature,
        "w_raceline": config.w_raceline,
        "p_vel": 0.0,
        "proximity_dd": config.proximity_dd_coeff_1pm2,
        "dt": 0.0,
        "strat_scale": 0.0,
        "has_irp": 0.0,
        "mass": vehicle.mass_kg,
        "bounds_tolerance": BOUNDS_TOLERANCE_M,
        "all_costs": 1.0,
    }
    return np.array([values[name] for name in PARAMETERS])


@njit(cache=True, nogil=True, error_model="numpy")
def footprint_reach(s_opp, d_opp, t_s, length_m, width_m, margin_m):
    """planner.footprint_reach with the heading footprint, compiled: the hypotheses' rates by np.gradient's
    arithmetic (rates.gradient_along_last_axis), psi = atan2(dd/dt, ds/dt) and the turned rectangle's reach along and
    across, the same expressions in the same order (the same bits where numpy's trigonometry is libm's, as on
    the AVX2-only host; numpy's own SIMD loops on other hosts may differ in the last bit). n_t >= 2."""
    n_h, n_t = s_opp.shape
    along = np.empty((n_h, n_t))
    across = np.empty((n_h, n_t))
    uniform = True
    for t in range(1, n_t - 1):
        uniform = uniform and (t_s[t + 1] - t_s[t]) == (t_s[1] - t_s[0])
    for h in range(n_h):
        for t in range(n_t):
            if t == 0 or t == n_t - 1:
                lo, hi = (0, 1) if t == 0 else (n_t - 2, n_t - 1)
                step = t_s[hi] - t_s[lo]
                d_rate = (d_opp[h, hi] - d_opp[h, lo]) / step
                s_rate = (s_opp[h, hi] - s_opp[h, lo]) / step
            elif uniform:
                step = t_s[1] - t_s[0]
                d_rate = (d_opp[h, t + 1] - d_opp[h, t - 1]) / (2.0 * step)
                s_rate = (s_opp[h, t + 1] - s_opp[h, t - 1]) / (2.0 * step)
            else:
                dx1, dx2 = t_s[t] - t_s[t - 1], t_s[t + 1] - t_s[t]
                a = -(dx2) / (dx1 * (dx1 + dx2))
                b = (dx2 - dx1) / (dx1 * dx2)
                c = dx1 / (dx2 * (dx1 + dx2))
                d_rate = a * d_opp[h, t - 1] + b * d_opp[h, t] + c * d_opp[h, t + 1]
                s_rate = a * s_opp[h, t - 1] + b * s_opp[h, t] + c * s_opp[h, t + 1]
            heading = np.arctan2(d_rate, s_rate)
            cos, sin = abs(np.cos(heading)), abs(np.sin(heading))
            along[h, t] = 0.5 * length_m + (0.5 * length_m * cos + 0.5 * width_m * sin) + margin_m
            across[h, t] = 0.5 * width_m + (0.5 * length_m * sin + 0.5 * width_m * cos) + margin_m
    return along, across


@njit(cache=True, nogil=True, error_model="numpy")
def contact_pool(
    coefficients,
    basis5,
    blend,
    shift,
    n_sets,
    n_check,
    s_m,
    s_opp,
    d_opp,
    length_m,
    along_m,
    across_m,
    s_dot,
    shift_dot,
    ego_length_m,
    ego_width_m,
    closing_s,
    d_rate,
):
    """The planner's first_contact_steps on a pool's LateralSource: (n_sets * n_lat * n_lon,) the first step t <
    n_check (n_check: none) at which a candidate's d is within ``across_m[h, t]`` of opponent hypothesis h's d_opp[h, t] while its
    s (longitudinal profile j, s_m[j, t]) is within ``along_m[h, t]`` of s_opp[h, t] (the gap wrapped as wrap_gap does).
    d is the lateral profiles' own expression (quintic_at, track_relative_at), so the answer is the numpy one
    bit for bit; a longitudinal profile that no opponent comes near skips its lateral profiles, and a hit ends
    the search. ``ego_length_m`` > 0 widens each threshold by the ego's own reach across when turned by the
    candidate's heading (planner.ego_heading_reach's arithmetic, from d's rate and s_dot[j, t]); 0 = aligned.
    ``closing_s`` > 0 widens it by closing_s |d_rate[h, t]| where hypothesis h moves across towards the candidate."""
    n_lat, n_lon, _ = coefficients.shape
    n_h = d_opp.shape[0]
    half = 0.5 * length_m
    along = np.empty((n_h, n_lon, n_check), dtype=np.bool_)
    for h in range(n_h):
        for j in range(n_lon):
            for t in range(n_check):
                along[h, j, t] = abs(np.mod(s_m[j, t] - s_opp[h, t] + half, length_m) - half) < along_m[h, t]
    out = np.full(n_sets * n_lat * n_lon, n_check, dtype=np.int64)
    b0, b1, b2 = basis5[0], basis5[1], basis5[2]
    for j in range(n_lon):
        near = False
        for h in range(n_h):
            for t in range(n_check):
                near = near or along[h, j, t]
        if not near:
            continue
        for i in range(n_lat):
            c0, c1, c2, c3, c4, c5 = (
                coefficients[i, j, 0],
                coefficients[i, j, 1],
                coefficients[i, j, 2],
                coefficients[i, j, 3],
                coefficients[i, j, 4],
                coefficients[i, j, 5],
            )
            for k in range(n_sets):
                first = n_check
                for t in range(n_check):
                    value, rate, accel = quintic_at(c0, c1, c2, c3, c4, c5, b0, b1, b2, t)
                    if k == 1:
                        value, rate, accel = track_relative_at(
                            value, rate, accel, blend[0, t], blend[1, t], blend[2, t], shift[j, t], shift_dot[j, t], 0.0
                        )
                    extra = 0.0
                    if ego_length_m > 0.0:
                        v = s_dot[j, t]
                        norm = np.sqrt(rate * rate + v * v)
                        if norm > 0.0:
                            extra = (0.5 * ego_length_m * abs(rate) + 0.5 * ego_width_m * (v - norm)) / norm
                    for h in range(n_h):
                        if along[h, j, t]:
                            gap = value - d_opp[h, t]
                            reach = across_m[h, t] + extra
                            if closing_s > 0.0 and gap * d_rate[h, t] > 0.0:
                                reach = reach + closing_s * abs(d_rate[h, t])
                            if abs(gap) < reach:
                                first = t
                                break
                    if first < n_check:
                        break
                out[(k * n_lat + i) * n_lon + j] = first
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def violation_summary(curvature, bounds, acceleration, bounds_tolerance):
    """feasibility.from_violations' arrays and counts in one pass, the same values: (feasible, the curvature and
    acceleration violations clipped at 0 as np.maximum(x, 0.0) clips them (NaN kept, -0.0 to 0.0), the bounds violation
    (0 within the tolerance), counts (removed by curvature, by bounds, by acceleration, feasible))."""
    n = curvature.size
    feasible = np.empty(n, np.bool_)
    curvature_v, bounds_v, acceleration_v = np.empty(n), np.empty(n), np.empty(n)
    counts = np.zeros(4, np.int64)
    for k in range(n):
        c, b, a = curvature[k], bounds[k], acceleration[k]
        ok_bounds = b <= bounds_tolerance
        curvature_v[k] = c if (c > 0.0 or c != c) else 0.0
        bounds_v[k] = 0.0 if ok_bounds else b
        acceleration_v[k] = a if (a > 0.0 or a != a) else 0.0
        passed = False
        if not c <= 0.0:
            counts[0] += 1
        elif not ok_bounds:
            counts[1] += 1
        elif not a <= 0.0:
            counts[2] += 1
        else:
            counts[3] += 1
            passed = True
        feasible[k] = passed
    return feasible, curvature_v, bounds_v, acceleration_v, counts


@njit(cache=True, nogil=True, error_model="numpy")
def track_hold_offsets(s_m, d_m, offset_m, w_left, w_right, length_m):
    """planner.track_hold_alternative's d (n_opp, n_t), the same bits: the share min(|d(t_1)| / offset, 1) of the
    centre line's shift c(s(t)) - c(s(t_1)), c = (w_l - w_r) / 2 by Reference.centre_offset's lookup."""
    n_opp, n_t = s_m.shape
    n = w_left.size
    ds = length_m / n
    out = np.empty((n_opp, n_t))
    centre = np.empty(n_t)
    for o in range(n_opp):
        share = abs(d_m[o, 0]) / offset_m
        share = share if (share <= 1.0 or share != share) else 1.0
        for t in range(n_t):
            pos = np.mod(np.mod(s_m[o, t], length_m), length_m) / ds
            k = min(int(np.floor(pos)), n - 1)
            u = pos - k
            k1 = (k + 1) % n
            centre[t] = 0.5 * ((w_left[k] * (1.0 - u) + w_left[k1] * u) - (w_right[k] * (1.0 - u) + w_right[k1] * u))
        for t in range(n_t):
            out[o, t] = d_m[o, t] + share * (centre[t] - centre[0])
    return out


def warm_up() -> None:
    """Compile (or load from the disk cache) the kernels on a tiny pool."""
    lon = np.ones((1, 2))
    coefficients, basis, blend = np.zeros((1, 1, 6)), np.zeros((3, 6, 2)), np.zeros((3, 2))
    prm = np.ones(len(PARAMETERS))
    evaluate_pool(lon, lon, lon, lon, lon, lon, lon, lon, coefficients, basis, blend, lon, lon, lon, 2, np.zeros((1, 1, 2)), np.zeros((1, 2)), prm)
    stamps = np.array([[0.0, 1.0]])
    proximity_factors(lon, np.array([0.5, 1.5]), stamps, stamps, stamps, 10.0, 1.0, 1.0)
    opponents_at(np.array([0.5, 1.5]), stamps, stamps, stamps, 10.0)
    contact_pool(coefficients, basis, blend, lon, 2, 2, lon, lon, lon, 10.0, lon, lon, lon, lon, 0.0, 1.0, 0.0, lon)
    _irp_offsets(lon, np.array([0.0, 1.0]), np.array([0.0, 1.0]), 0.5, False, 10.0)
    footprint_reach(lon, lon, np.array([0.5, 1.5]), 4.0, 2.0, 0.3)
    violation_summary(np.zeros(2), np.zeros(2), np.zeros(2), 0.0)
    track_hold_offsets(lon, lon, 1.0, np.ones(2), np.ones(2), 10.0)


def fused_evaluation(
    cands: Candidates,
    vehicle: VehicleParams,
    config: PlannerConfig,
    lap_length_m: float,
    predictions: Predictions | None = None,
    irp: IRP | None = None,
    p_vel: float = 1.0,
    w_strat: float = 0.0,
    all_costs: bool = True,
) -> tuple[Feasibility, Costs]:
    """check_feasibility and candidate_costs of a pool generated without kinematics, in one pass. With
    ``all_costs`` False the costs of the candidates that fail a check are inf (not computed; J_strat stays 0
    without an IRP), for a caller that chooses among the feasible ones only."""
    n_sets, n_lat, n_lon = cands.grid_shape
    n_t = cands.t_s.size
    dt = float(cands.t_s[1] - cands.t_s[0]) if n_t > 1 else config.dt_s
    source = cands.lateral
    if source is None:
        raise ValueError("the fused evaluation needs the pool's LateralSource (generate_candidates)")
    if predictions is not None and predictions.n_opponents and config.w_proximity > 0.0:
        # Writable C copies (Predictions' arrays are read-only, a type numba would compile once more for, in the
        # first planning cycle of a node: that cost the graph its first trajectory).
        along, d_opp = proximity_factors(
            np.array(cands.s_m, order="C"),
            np.array(cands.t_s, order="C"),
            np.array(predictions.t_s, order="C"),
            np.array(predictions.s_m, order="C"),
            np.array(predictions.d_m, order="C"),
            float(lap_length_m),
            float(config.w_proximity),
            float(config.proximity_ds_coeff_1pm2),
        )
    else:
        along, d_opp = np.zeros((0, n_lon, n_t)), np.zeros((0, n_t))
    irp_offset = irp_offsets(irp, cands.s_m, lap_length_m) if irp is not None else cands.s_m  # the latter is not read
    prm = _static_parameters(vehicle, config).copy()
    prm[_P_VEL], prm[_DT], prm[_HAS_IRP] = float(p_vel), dt, float(irp is not None)
    prm[_STRAT_SCALE] = max(cands.s_dot0_mps, config.min_s_dot_mps) * dt
    prm[_ALL_COSTS] = float(all_costs)
    # Unpacked by name (not *list) so that the type checker sees evaluate_pool's 18 arguments.
    s_dot, s_ddot, kappa_ref, dkappa_ref, w_left, w_right, inv_v_ref, offset = (
        np.ascontiguousarray(a)
        for a in (
            cands.s_dot_mps,
            cands.s_ddot_mps2,
            cands.kappa_ref_1pm,
            cands.dkappa_ref_1pm2,
            cands.w_left_m,
            cands.w_right_m,
            1.0 / cands.v_ref_mps,
            irp_offset,
        )
    )
    curvature, bounds, acceleration, performance, strategy = evaluate_pool(
        s_dot,
        s_ddot,
        kappa_ref,
        dkappa_ref,
        w_left,
        w_right,
        inv_v_ref,
        offset,
        source.coefficients,
        source.basis5,
        source.blend,
        np.ascontiguousarray(source.shift),
        np.ascontiguousarray(source.shift_dot),
        np.ascontiguousarray(source.shift_ddot),
        source.n_sets,
        np.ascontiguousarray(along),
        np.ascontiguousarray(d_opp),
        prm,
    )
    if irp is None:
        strategy = np.zeros_like(performance)
    total = performance + w_strat * strategy if w_strat else performance
    return feasibility_of(curvature, bounds, acceleration), Costs(total, performance, strategy)


def feasibility_of(curvature: np.ndarray, bounds: np.ndarray, acceleration: np.ndarray) -> Feasibility:
    """feasibility.from_violations by the compiled ``violation_summary`` (the same Feasibility)."""
    feasible, curvature_v, bounds_v, acceleration_v, counts = violation_summary(curvature, bounds, acceleration, BOUNDS_TOLERANCE_M)
    removed_curvature, removed_bounds, removed_acceleration, n_feasible = (int(c) for c in counts)
    return Feasibility(
        feasible,
        curvature_v,
        bounds_v,
        acceleration_v,
        CheckCounts(curvature.size, removed_curvature, removed_bounds, removed_acceleration, n_feasible),
    )
