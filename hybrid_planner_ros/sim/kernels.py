"""The simulator's per-step tracking and bicycle update, and a plan's trajectory rows, in compiled loops (numba),
the simulator's hot path.

``tracking_commands`` (controller.py), ``step_bicycle`` (dynamics.py) and ``Trajectory.from_plan``
(trajectory.py) keep the numpy formulation as the reference (``compiled=False``). These loops repeat its
expressions in their order, with numpy's semantics where they differ from the plain operator (np.clip as max then
min, each keeping the bound on a tie; np.sinc's zero; np.unwrap's boundary rule), so the results are the same bits
on a host where numpy's float64 sin, cos, tan, arctan, arctan2 and hypot are libm's (any x86 host without
AVX-512; test/test_sim_core.py compares them on random states). With three cars, each numpy call works on three
values, and the two steps were some sixty calls, a tenth of an episode's time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hybrid_planner_ros.track.frenet_kernel import wrap_angle


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _clip(x, low, high):
    """np.clip of finite values: max then min, each keeping the bound on a tie (as numpy's loop does: x > low ? x :
    low), which decides the sign of a zero."""
    raised = x if x > low else low
    return raised if raised < high else high


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interp_row(t_query, t_row, values_row):
    """interp_rows for one agent: the end values held outside the row's times."""
    m = t_row.size
    count = 0
    for k in range(m):
        if t_row[k] <= t_query:
            count += 1
    idx = min(max(count - 1, 0), m - 2)
    t0, t1 = t_row[idx], t_row[idx + 1]
    u = _clip((t_query - t0) / (t1 - t0), 0.0, 1.0)
    v0, v1 = values_row[idx], values_row[idx + 1]
    return v0 + u * (v1 - v0)


@njit(cache=True, nogil=True, error_model="numpy")
def tracking(x, y, yaw, v, t, map_values, elapsed, wheelbase, rear_to_centre, lookahead_time, lookahead_min, lookahead_max, speed_gain, dt):
    """controller.tracking_commands: (steer, accel) (n,) from the states (n,), the batch's times t (n, m) and
    map values (5, n, m), and each agent's time since its plan."""
    n, m = t.shape
    steer = np.empty(n)
    accel = np.empty(n)
    seg_x = np.empty(m - 1)
    seg_y = np.empty(m - 1)
    seg_len = np.empty(m - 1)
    cum = np.empty(m)
    for i in range(n):
        lookahead = _clip(lookahead_time * v[i], lookahead_min, lookahead_max)
        rx = x[i] - rear_to_centre * math.cos(yaw[i])
        ry = y[i] - rear_to_centre * math.sin(yaw[i])
        px, py = map_values[0, i], map_values[1, i]
        # lookahead_points: the nearest point of the nearest segment, then the point lookahead further on.
        best, best_u = 0, 0.0
        best_dist2 = np.inf
        cum[0] = 0.0
        for k in range(m - 1):
            sx, sy = px[k + 1] - px[k], py[k + 1] - py[k]
            length = math.hypot(sx, sy)
            seg_x[k], seg_y[k], seg_len[k] = sx, sy, length
            cum[k + 1] = cum[k] + length
            ox, oy = rx - px[k], ry - py[k]
            u = _clip((ox * sx + oy * sy) / max(length * length, 1e-12), 0.0, 1.0)
            ex, ey = ox - u * sx, oy - u * sy
            dist2 = ex * ex + ey * ey
            if dist2 < best_dist2:  # the first of equal distances, as np.argmin
                best, best_u, best_dist2 = k, u, dist2
        target = cum[best] + best_u * seg_len[best] + lookahead
        count = 0
        for k in range(m):
            if cum[k] <= target:
                count += 1
        j = min(max(count - 1, 0), m - 2)
        frac = (target - cum[j]) / max(seg_len[j], 1e-12)
        tx = px[j] + frac * seg_x[j]
        ty = py[j] + frac * seg_y[j]
        alpha = wrap_angle(math.atan2(ty - ry, tx - rx) - yaw[i])
        distance = max(math.hypot(tx - rx, ty - ry), 1e-3)
        steer[i] = math.atan(2.0 * wheelbase * math.sin(alpha) / distance)
        v_plan = _interp_row(elapsed[i] + dt, t[i], map_values[3, i])
        a_plan = _interp_row(elapsed[i] + 0.5 * dt, t[i], map_values[4, i])
        accel[i] = a_plan + speed_gain * (v_plan - v[i])
    return steer, accel


@njit(cache=True, nogil=True, error_model="numpy")
def bicycle(x, y, yaw, v, steer_now, steer_cmd, accel_cmd, wheelbase, rear_to_centre, max_steer, max_steer_rate, ax_min, ax_max, v_max, dt):
    """dynamics.step_bicycle: the new (x, y, yaw, v, a, steer) (6, n) after dt under the commands (n,)."""
    n = x.size
    out = np.empty((6, n))
    max_delta_step = max_steer_rate * dt
    for i in range(n):
        steer = steer_now[i] + _clip(steer_cmd[i] - steer_now[i], -max_delta_step, max_delta_step)
        steer = _clip(steer, -max_steer, max_steer)
        accel = _clip(accel_cmd[i], ax_min, ax_max)
        v_next = _clip(v[i] + accel * dt, 0.0, v_max)
        distance = 0.5 * (v[i] + v_next) * dt
        tan_delta = math.tan(steer)
        beta = math.atan(rear_to_centre * math.tan(steer) / wheelbase)
        curvature = math.cos(beta) * tan_delta / wheelbase
        dpsi = curvature * distance
        chi_mid = yaw[i] + beta + 0.5 * dpsi
        # np.sinc(dpsi / 2 pi) = sin(y) / y with y = pi (dpsi / 2 pi), machine epsilon where y is 0
        half = np.pi * (dpsi / (2.0 * np.pi))
        if half == 0.0:
            half = 2.220446049250313e-16
        chord = distance * (math.sin(half) / half)
        out[0, i] = x[i] + chord * math.cos(chi_mid)
        out[1, i] = y[i] + chord * math.sin(chi_mid)
        out[2, i] = wrap_angle(yaw[i] + dpsi)
        out[3, i] = v_next
        out[4, i] = (v_next - v[i]) / dt
        out[5, i] = steer
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def trajectory_rows(start, t, x, y, yaw, v, a, s, s_dot, s_ddot, d, d_dot, d_ddot, lap_length):
    """Trajectory.from_plan's (12, n + 1) rows: the start (12,) prepended to the plan's arrays (n,) in the rows'
    order, s unwrapped from the start's (s0 + cumsum(wrap_gap(diff(s)))), yaw by np.unwrap's arithmetic (its
    boundary rule, its corrections summed as cumsum does, from the first one)."""
    n = t.size + 1
    rows = np.empty((12, n))
    for r in range(12):
        rows[r, 0] = start[r]
    for k in range(n - 1):
        rows[0, k + 1], rows[1, k + 1], rows[2, k + 1], rows[3, k + 1] = t[k], x[k], y[k], yaw[k]
        rows[4, k + 1], rows[5, k + 1], rows[6, k + 1], rows[7, k + 1] = v[k], a[k], s[k], s_dot[k]
        rows[8, k + 1], rows[9, k + 1], rows[10, k + 1], rows[11, k + 1] = s_ddot[k], d[k], d_dot[k], d_ddot[k]
    half = 0.5 * lap_length
    s_start = rows[6, 0]
    s_prev, s_sum = s_start, 0.0
    yaw_prev, yaw_sum = rows[3, 0], 0.0
    for k in range(1, n):
        s_raw = rows[6, k]
        gap = (s_raw - s_prev + half) % lap_length - half  # laps.wrap_gap
        s_sum = gap if k == 1 else s_sum + gap
        rows[6, k] = s_start + s_sum
        s_prev = s_raw
        yaw_raw = rows[3, k]
        dd = yaw_raw - yaw_prev
        dd_mod = (dd + np.pi) % (2.0 * np.pi) - np.pi
        if dd_mod == -np.pi and dd > 0.0:
            dd_mod = np.pi
        correction = 0.0 if abs(dd) < np.pi else dd_mod - dd
        yaw_sum = correction if k == 1 else yaw_sum + correction
        rows[3, k] = yaw_raw + yaw_sum
        yaw_prev = yaw_raw
    return rows


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on a tiny case, so no episode's first step pays for it."""
    one = np.ones(1)
    tracking(one, one, one, one, np.array([[0.0, 1.0]]), np.ones((5, 1, 2)), one, 1.0, 0.5, 1.0, 1.0, 2.0, 1.0, 0.05)
    bicycle(one, one, one, one, one, one, one, 1.0, 0.5, 0.3, 1.0, -5.0, 5.0, 50.0, 0.05)
    trajectory_rows(np.zeros(12), one, one, one, one, one, one, one, one, one, one, one, one, 100.0)
