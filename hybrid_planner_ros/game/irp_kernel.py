"""The IRP of game/irp.py in one compiled call: the shift of each opponent in range, its clip to the track, and
the poses for the Path, grid point by grid point.

The same arithmetic as the numpy formulation it replaced (irp.py's module doc), operation for operation and in
the same order, without fastmath: libm's exp, atan2 and hypot, as numpy calls them for float64 on a host
without AVX-512, so the same bits there (on an AVX-512 host numpy's own exp differs from libm's in the last
bit). test/test_game_irp.py keeps that formulation as the reference and compares the two on random states of
both tracks. It was about forty numpy calls on arrays of 2 and 126 values, 0.2 ms of the game step's 0.7.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hybrid_planner_ros.track.frenet_kernel import frame_at, segment, wrap_angle

# Order of the scalars handed to the kernel (one float64 array, so the signature stays short).
SCALARS = (
    "ego_s",
    "ego_d",
    "ego_v",
    "p_amp",
    "p_decay",
    "p_block",
    "block_range",
    "overtake_range",
    "decay_length",
    "clip_margin",
    "side_deadband",
    "block_overlap_gap",
    "pass_clearance",
    "pass_hold_gap",
    "length",
    "ds",
)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interp(values, k, u, n):
    return values[k] * (1.0 - u) + values[(k + 1) % n] * u


@njit(cache=True, nogil=True, error_model="numpy")
def irp_path(s_grid, opp_s, opp_d, opp_v, scalars, tables):  # pragma: no cover - compiled
    """(d_raw, d_irp, x, y, yaw), each like ``s_grid``, for the opponents (opp_s, opp_d, opp_v) and the ``scalars``
    in SCALARS order; ``tables``: Reference's x_m, y_m, _nx, _ny, _seg_dx, _seg_dy, _seg_dnx, _seg_dny, kappa_1pm,
    w_left_m, w_right_m."""
    ego_s, ego_d, ego_v, p_amp, p_decay, p_block = scalars[0], scalars[1], scalars[2], scalars[3], scalars[4], scalars[5]
    block_range, overtake_range, decay_length, clip_margin = scalars[6], scalars[7], scalars[8], scalars[9]
    side_deadband, overlap_gap, clearance, hold = scalars[10], scalars[11], scalars[12], scalars[13]
    length, ds = scalars[14], scalars[15]
    x_ref, y_ref, nx_ref, ny_ref, seg_dx, seg_dy, seg_dnx, seg_dny, kappa_ref, w_left_ref, w_right_ref = tables
    n_ref = x_ref.size

    # The opponents in range, in their order: where the shift is centred, the blocking amplitude, the side, the
    # offset.
    n_opp = opp_s.size
    centre = np.empty(n_opp)
    blocking = np.empty(n_opp)
    side = np.empty(n_opp)
    offset = np.empty(n_opp)
    blocks = np.zeros(n_opp, np.bool_)
    m = 0
    for i in range(n_opp):
        gap = np.mod(opp_s[i] - ego_s + 0.5 * length, length) - 0.5 * length  # laps.wrap_gap, > 0: ahead
        dv = opp_v[i] - ego_v
        block = (gap < -hold) and (-gap <= block_range) and (dv > 0.0)
        overtake = (gap > -hold) and (gap <= overtake_range)
        if not (block or overtake):
            continue
        d_i = opp_d[i]
        centre[m] = ego_s + gap
        amount = d_i * (1.0 - np.exp(-p_block * max(dv, 0.0)))
        if overlap_gap > 0.0:
            amount = amount * min(max((-gap - overlap_gap) / overlap_gap, 0.0), 1.0)
        blocking[m] = amount
        rel = ego_d - d_i
        k, u = segment(opp_s[i], length, ds, n_ref)
        room_left = _interp(w_left_ref, k, u, n_ref) - d_i
        room_right = _interp(w_right_ref, k, u, n_ref) + d_i
        roomier = 1.0 if room_left >= room_right else -1.0
        side[m] = np.sign(rel) if abs(rel) >= side_deadband else roomier
        blocks[m] = block
        offset[m] = d_i
        m += 1

    n = s_grid.size
    d_raw, d_irp = np.empty(n), np.empty(n)
    x, y, yaw = np.empty(n), np.empty(n), np.empty(n)
    kappa, heading = np.empty(n), np.empty(n)
    for j in range(n):
        s = s_grid[j]
        k, u = segment(s, length, ds, n_ref)
        w_left, w_right = _interp(w_left_ref, k, u, n_ref), _interp(w_right_ref, k, u, n_ref)
        total = 0.0
        for i in range(m):
            z = (s - centre[i]) / decay_length
            gauss = np.exp(-p_decay * z * z)
            if blocks[i]:
                amplitude = blocking[i]
            else:
                passing = p_amp * (w_left if side[i] > 0.0 else w_right)
                if clearance > 0.0:
                    passing = max(passing, side[i] * offset[i] + clearance)
                amplitude = side[i] * passing
            term = amplitude * gauss
            total = term if i == 0 else total + term
        low = min(-w_right + clip_margin, 0.0)
        high = max(w_left - clip_margin, 0.0)
        d_raw[j] = total
        d = min(max(total, low), high)
        d_irp[j] = d
        cx, cy, nx, ny = frame_at(k, u, x_ref, y_ref, nx_ref, ny_ref, seg_dx, seg_dy, seg_dnx, seg_dny)
        x[j] = cx + d * nx
        y[j] = cy + d * ny
        kappa[j] = _interp(kappa_ref, k, u, n_ref)
        heading[j] = np.arctan2(-nx, ny)

    slope = _gradient(d_irp, s_grid)
    for j in range(n):
        yaw[j] = wrap_angle(heading[j] + np.arctan2(slope[j], 1.0 - kappa[j] * d_irp[j]))
    return d_raw, d_irp, x, y, yaw


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _gradient(values, x):
    """rates.gradient_along_last_axis of one row (np.gradient's arithmetic)."""
    n = values.size
    out = np.empty(n)
    if n < 3:
        out[0] = out[n - 1] = (values[n - 1] - values[0]) / (x[1] - x[0])
        return out
    first = x[1] - x[0]
    uniform = True
    for j in range(1, n - 1):
        if x[j + 1] - x[j] != first:
            uniform = False
            break
    if uniform:
        for j in range(1, n - 1):
            out[j] = (values[j + 1] - values[j - 1]) / (2.0 * first)
        last = first
    else:
        for j in range(1, n - 1):
            dx1, dx2 = x[j] - x[j - 1], x[j + 1] - x[j]
            a = -(dx2) / (dx1 * (dx1 + dx2))
            b = (dx2 - dx1) / (dx1 * dx2)
            c = dx1 / (dx2 * (dx1 + dx2))
            out[j] = a * values[j - 1] + b * values[j] + c * values[j + 1]
        last = x[n - 1] - x[n - 2]
    out[0] = (values[1] - values[0]) / first
    out[n - 1] = (values[n - 1] - values[n - 2]) / last
    return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel on a tiny reference, so no real call pays for it."""
    tables = tuple(np.ones(10) for _ in range(11))
    opponent = np.ones(1)
    scalars = np.ones(len(SCALARS))
    irp_path(np.arange(3.0), opponent, opponent.copy(), opponent.copy(), scalars, tables)
