"""The compiled half of Reference.to_frenet: the Newton slide along the reference and the projection onto a
segment, point by point.

The same arithmetic as the numpy formulation it replaced, operation for operation and in the same order
(no fastmath, so no fused multiply-adds), so the same bits: test_track compares it with that formulation, kept
there as the reference. A call on a few hundred points was about a hundred small numpy calls; the IRP that the
planner projects at every step (126 points) took 0.45 ms that way. Imported on the first projection, so that
a process that never projects (the track server) never loads numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INT64_MIN = -9223372036854775808  # what numpy casts NaN and inf to on this platform (x86-64)


@njit(cache=True, nogil=True, error_model="numpy")
def _mod(a: float, b: float) -> float:
    """numpy's float remainder: numba's np.mod is its formula (npy_divmod), the sign of the divisor."""
    return np.mod(a, b)


@njit(cache=True, nogil=True, error_model="numpy")
def _maximum(a: float, b: float) -> float:
    """np.maximum of a value and a constant: NaN stays NaN (Python's max would give the constant)."""
    return a if a >= b or a != a else b


@njit(cache=True, nogil=True, error_model="numpy")
def _minimum(a: float, b: float) -> float:
    return a if a <= b or a != a else b


@njit(cache=True, nogil=True, error_model="numpy")
def segment(s: float, length: float, ds: float, n: int) -> tuple[int, float]:
    """Reference._segment of one arc length: the sample index k and the fraction u after it."""
    pos = _mod(s, length) / ds
    k = min(int(math.floor(pos)), n - 1)
    return k, pos - k


@njit(cache=True, nogil=True, error_model="numpy")
def _segment_fraction(px, py, k, x, y, nx, ny, seg_dnx, seg_dny, seg_a2, seg_cross_dn0) -> float:
    qx, qy = px - x[k], py - y[k]
    a2 = seg_a2[k]
    a1 = qx * seg_dny[k] - qy * seg_dnx[k] - seg_cross_dn0[k]
    a0 = qx * ny[k] - qy * nx[k]
    disc = math.sqrt(_maximum(a1 * a1 - 4.0 * a2 * a0, 0.0))
    denom = a1 + math.copysign(disc, a1)
    return -2.0 * a0 / denom if abs(denom) > 1e-15 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def project(px, py, s_start, steps, tables, length, ds):  # pragma: no cover - compiled
    """(s, d) of each point: ``steps`` Newton steps s += e / max(1 - kappa d, 0.2) from ``s_start`` (e the along-track
    error), the nearest sample, then p = P_k(u) + d N_k(u) solved on the segment after it, or the one before it.
    ``tables``: the reference's per-sample arrays (Reference._frenet_tables)."""
    x, y, nx, ny, seg_dx, seg_dy, seg_dnx, seg_dny, seg_a2, seg_cross_dn0, kappa, s_samples = tables
    n = x.size
    out_s = np.empty(px.size)
    out_d = np.empty(px.size)
    for i in range(px.size):
        p_x, p_y, s = px[i], py[i], s_start[i]
        for _ in range(steps):
            k, u = segment(s, length, ds, n)
            k1 = (k + 1) % n
            rx = x[k] + u * seg_dx[k] - p_x
            ry = y[k] + u * seg_dy[k] - p_y
            tx, ty = ny[k], -nx[k]
            along = -(rx * tx + ry * ty)
            lateral = -(-rx * ty + ry * tx)
            curvature = kappa[k] * (1.0 - u) + kappa[k1] * u
            s += along / _maximum(1.0 - curvature * lateral, 0.2)
        nearest = np.rint(_mod(s, length) / ds)
        if not math.isfinite(nearest):  # a point at NaN or inf: numpy's cast gives the int64 minimum, not C's undefined value
            k = INT64_MIN % n
        else:
            k = int(nearest) % n
        u = _segment_fraction(p_x, p_y, k, x, y, nx, ny, seg_dnx, seg_dny, seg_a2, seg_cross_dn0)
        if u < 0.0:
            k = (k - 1) % n
            u = _segment_fraction(p_x, p_y, k, x, y, nx, ny, seg_dnx, seg_dny, seg_a2, seg_cross_dn0)
        u = _minimum(_maximum(u, 0.0), 1.0)
        fx = x[k] + u * seg_dx[k]
        fy = y[k] + u * seg_dy[k]
        n_x = nx[k] + u * seg_dnx[k]
        n_y = ny[k] + u * seg_dny[k]
        out_d[i] = ((p_x - fx) * n_x + (p_y - fy) * n_y) / math.hypot(n_x, n_y)
        out_s[i] = _mod(s_samples[k] + u * ds, length)
    return out_s, out_d


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def frame_at(k, u, x_ref, y_ref, nx_ref, ny_ref, seg_dx, seg_dy, seg_dnx, seg_dny):
    """The reference's point and unit normal at segment k, fraction u, in Reference._cartesian_at's and _normal's
    arithmetic: (x, y, nx, ny). The point at offset d is (x + d nx, y + d ny), the heading atan2(-nx, ny)."""
    nx = nx_ref[k] + u * seg_dnx[k]
    ny = ny_ref[k] + u * seg_dny[k]
    norm = math.hypot(nx, ny)
    return x_ref[k] + u * seg_dx[k], y_ref[k] + u * seg_dy[k], nx / norm, ny / norm


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def wrap_angle(angle: float) -> float:
    """angles.wrap_angle of one value: np.mod(angle + pi, 2 pi) - pi."""
    return _mod(angle + np.pi, 2.0 * np.pi) - np.pi


@njit(cache=True, nogil=True, error_model="numpy")
def poses(s, d, heading_tan, tables, length, ds):  # pragma: no cover - compiled
    """x, y and yaw of the points (s, d) (n,): Reference.at(s).to_cartesian(d), and at.heading() + arctan(heading_tan)
    wrapped to [-pi, pi), in their arithmetic; ``tables``: the reference's x_m, y_m, _nx, _ny, _seg_dx, _seg_dy,
    _seg_dnx, _seg_dny."""
    x_ref, y_ref, nx_ref, ny_ref, seg_dx, seg_dy, seg_dnx, seg_dny = tables
    n_ref = x_ref.size
    n = s.size
    x, y, yaw = np.empty(n), np.empty(n), np.empty(n)
    for j in range(n):
        k, u = segment(s[j], length, ds, n_ref)
        cx, cy, nx, ny = frame_at(k, u, x_ref, y_ref, nx_ref, ny_ref, seg_dx, seg_dy, seg_dnx, seg_dny)
        x[j] = cx + d[j] * nx
        y[j] = cy + d[j] * ny
        yaw[j] = wrap_angle(math.atan2(-nx, ny) + math.atan(heading_tan[j]))
    return x, y, yaw
