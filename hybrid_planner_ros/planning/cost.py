"""Cost of every candidate: J_total = J_perf + w_strat J_strat, integrals as sums over t = dt..T times dt.

    c_dv   = int ((v - p_vel v_ref(s)) / v_ref(s))^2 dt      (p_vel = 1: the baseline's normalised form)
    c_dk   = int (kappa - kappa_ref(s))^2 dt                 (deviation from the race line's curvature)
    c_drl  = int d^2 dt                                      (d is the offset from the race line)
    c_pr,i = int exp(-a ds_i^2 - b dd_i^2) dt,  ds_i = s - s_i(t) wrapped to [-L/2, L/2), dd_i = d - d_i(t)
    J_perf = w_dv c_dv + w_dk c_dk + w_drl c_drl + w_pr sum_i c_pr,i
    J_strat = int |d - d_IRP(s)| ds  with ds = v0 dt:  v0 sum_t |d(t) - d_IRP(s(t))| dt,  v0 = max(s_dot0, min_s_dot)

The arc-length element of J_strat is taken at the current speed v0, the same for every candidate, while
d_IRP is read where each candidate actually is, s(t). With each candidate's own ds = s_dot dt (the literal
reading of the paper's formula) a slower candidate is cheaper merely because it covers less track, and the
time-parametrised lateral transient d(t) is squeezed into fewer metres: with w_strat >> w_dv the car brakes
to a stop rather than follow the IRP (seen in T1 at w_strat = 1e4: 134 m in 20 s). With ds = v0 dt the same
lateral motion costs the same at every end speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.planning.candidates import Candidates
from hybrid_planner_ros.planning.config import PlannerConfig
from hybrid_planner_ros.planning.types import IRP, Predictions

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Costs:
    """Per-candidate cost terms (n_candidates,): weighted total, J_perf, J_strat (unweighted)."""

    total: FloatArray
    performance: FloatArray
    strategy: FloatArray


def opponents_at(predictions: Predictions, t_s: FloatArray, lap_length_m: float) -> tuple[FloatArray, FloatArray]:
    """Opponent s [m] (unwrapped) and d [m] at times t_s, shapes (n_opp, n_t); rules in Predictions' doc."""
    n_opp = predictions.n_opponents
    s_out = np.empty((n_opp, t_s.size))
    d_out = np.empty((n_opp, t_s.size))
    for i in range(n_opp):  # loop over opponents (a handful), not over candidates
        times = predictions.t_s[i]
        steps = wrap_gap(np.diff(predictions.s_m[i]), lap_length_m)
        s = predictions.s_m[i, 0] + np.concatenate([[0.0], np.cumsum(steps)])
        s_out[i] = np.interp(t_s, times, s)
        rate = (s[-1] - s[-2]) / (times[-1] - times[-2])
        s_out[i] += np.where(t_s > times[-1], (t_s - times[-1]) * rate, 0.0)
        d_out[i] = np.interp(t_s, times, predictions.d_m[i])
    return s_out, d_out


def proximity_along(cands: Candidates, config: PlannerConfig, lap_length_m: float, predictions: Predictions) -> tuple[FloatArray, FloatArray]:
    """The longitudinal factor of the proximity term, w_pr exp(-a ds_i^2) (n_opp, n_lon, n_t), and the
    opponents' d_i(t) (n_opp, n_t)."""
    s_opp, d_opp = opponents_at(predictions, cands.t_s, lap_length_m)
    ds = wrap_gap(cands.s_m[None] - s_opp[:, None, :], lap_length_m)  # (n_opp, n_lon, n_t)
    return config.w_proximity * np.exp(-config.proximity_ds_coeff_1pm2 * ds * ds), d_opp


def candidate_costs(
    cands: Candidates,
    config: PlannerConfig,
    lap_length_m: float,
    predictions: Predictions | None = None,
    irp: IRP | None = None,
    p_vel: float = 1.0,
    w_strat: float = 0.0,
) -> Costs:
    """Costs of every candidate (module doc). ``w_strat`` weights J_strat; without an IRP J_strat is 0."""
    dt = float(cands.t_s[1] - cands.t_s[0]) if cands.t_s.size > 1 else config.dt_s
    kin = cands.computed_kin("candidate_costs")
    d = cands.d_m
    inv_vref = 1.0 / cands.v_ref_mps
    rel = kin.v_mps * inv_vref - p_vel
    dk = kin.kappa_1pm - cands.kappa_ref_1pm
    integrand = config.w_velocity * (rel * rel) + config.w_curvature * (dk * dk) + config.w_raceline * (d * d)
    if predictions is not None and predictions.n_opponents and config.w_proximity > 0.0:
        along, d_opp = proximity_along(cands, config, lap_length_m, predictions)
        for i in range(d_opp.shape[0]):
            dd = d - d_opp[i]
            integrand = integrand + along[i] * np.exp(-config.proximity_dd_coeff_1pm2 * (dd * dd))
    performance = integrand.sum(axis=-1).ravel() * dt
    if irp is not None:
        strategy = strategy_costs(cands, irp, lap_length_m, dt, config.min_s_dot_mps)
    else:
        strategy = np.zeros_like(performance)
    total = performance + w_strat * strategy if w_strat else performance
    return Costs(total, performance, strategy)


def strategy_costs(cands: Candidates, irp: IRP, lap_length_m: float, dt_s: float, min_s_dot_mps: float) -> FloatArray:
    """J_strat of every candidate (n_candidates,) [m^2] (module doc)."""
    v0 = max(cands.s_dot0_mps, min_s_dot_mps)
    return (np.abs(cands.d_m - irp.offset_at(cands.s_m, lap_length_m)).sum(axis=-1) * (v0 * dt_s)).ravel()
