"""Werling motion primitives in closed form, for many end states at once.

Longitudinal: quartic s(t) = sum_k c_k t^k (k = 0..4) with s(0) = s0, s'(0) = v0, s''(0) = a0 and
s'(T) = v1, s''(T) = 0 (end position free). With dv = v1 - v0 - a0 T and da = -a0:
    c3 = (3 dv - T da) / (3 T^2),    c4 = (T da - 2 dv) / (4 T^3).
Lateral: quintic d(t) = sum_k c_k t^k (k = 0..5) with d(0) = d0, d'(0) = v0, d''(0) = a0 and
d(T) = d1, d'(T) = 0, d''(T) = 0. With e0 = d1 - (d0 + v0 T + a0 T^2 / 2), e1 = -(v0 + a0 T), e2 = -a0:
    c3 = (10 e0 - 4 T e1 + T^2 e2 / 2) / T^3
    c4 = (-15 e0 + 7 T e1 - T^2 e2) / T^4
    c5 = (6 e0 - 3 T e1 + T^2 e2 / 2) / T^5.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def quartic_coefficients(s0_m: float, v0_mps: float, a0_mps2: float, v_end_mps: FloatArray, horizon_s: float) -> FloatArray:
    """Coefficients c0..c4 (last axis, ascending powers of t [s]) of the quartics to each end speed.

    Inputs: start position [m], speed [m/s], acceleration [m/s^2]; end speeds (any shape) [m/s]; end time
    T [s]. Output shape v_end.shape + (5,). End acceleration is 0.
    """
    if not horizon_s > 0:
        raise ValueError(f"horizon_s must be > 0, got {horizon_s}")
    v1 = np.asarray(v_end_mps, dtype=np.float64)
    T = float(horizon_s)
    dv = v1 - v0_mps - a0_mps2 * T
    da = -a0_mps2
    out = np.empty(v1.shape + (5,))
    out[..., 0] = s0_m
    out[..., 1] = v0_mps
    out[..., 2] = 0.5 * a0_mps2
    out[..., 3] = (3.0 * dv - T * da) / (3.0 * T * T)
    out[..., 4] = (T * da - 2.0 * dv) / (4.0 * T**3)
    return out


def quintic_coefficients(d0_m: float, v0_mps: float, a0_mps2: float, d_end_m: FloatArray, horizon_s: float) -> FloatArray:
    """Coefficients c0..c5 (last axis, ascending powers of t [s]) of the quintics to each end offset.

    Inputs: start offset [m], lateral speed [m/s], lateral acceleration [m/s^2]; end offsets (any shape)
    [m]; end time T [s]. Output shape d_end.shape + (6,). End lateral speed and acceleration are 0.
    """
    if not horizon_s > 0:
        raise ValueError(f"horizon_s must be > 0, got {horizon_s}")
    d1 = np.asarray(d_end_m, dtype=np.float64)
    T = float(horizon_s)
    e0 = d1 - (d0_m + v0_mps * T + 0.5 * a0_mps2 * T * T)
    e1 = -(v0_mps + a0_mps2 * T)
    e2 = -a0_mps2
    out = np.empty(d1.shape + (6,))
    out[..., 0] = d0_m
    out[..., 1] = v0_mps
    out[..., 2] = 0.5 * a0_mps2
    out[..., 3] = (10.0 * e0 - 4.0 * T * e1 + 0.5 * T * T * e2) / T**3
    out[..., 4] = (-15.0 * e0 + 7.0 * T * e1 - T * T * e2) / T**4
    out[..., 5] = (6.0 * e0 - 3.0 * T * e1 + 0.5 * T * T * e2) / T**5
    return out


def power_basis(t_s: FloatArray, degree: int) -> FloatArray:
    """Matrices B_r (r = 0, 1, 2) of shape (3, degree + 1, n_t) with c @ B_r = r-th time derivative at t_s.

    B_0[k] = t^k, B_1[k] = k t^(k-1), B_2[k] = k (k - 1) t^(k-2); precompute once per time grid.
    """
    t = np.asarray(t_s, dtype=np.float64)
    k = np.arange(degree + 1)[:, None]
    basis = np.zeros((3, degree + 1, t.size))
    basis[0] = t[None, :] ** k
    basis[1, 1:] = k[1:] * t[None, :] ** (k[1:] - 1)
    basis[2, 2:] = k[2:] * (k[2:] - 1) * t[None, :] ** (k[2:] - 2)
    return basis


def evaluate(coefficients: FloatArray, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Value, first and second time derivative of polynomials (coefficients on the last axis) at times t_s.

    Output shapes coefficients.shape[:-1] + t_s.shape (t_s 1-D).
    """
    c = np.asarray(coefficients, dtype=np.float64)
    basis = power_basis(np.atleast_1d(t_s), c.shape[-1] - 1)
    return c @ basis[0], c @ basis[1], c @ basis[2]
