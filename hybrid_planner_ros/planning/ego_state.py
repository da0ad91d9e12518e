"""Map-frame vehicle pose and speed -> the planner's Frenet state on the race line."""

from __future__ import annotations

import math

import numpy as np

from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.track import Reference


def frenet_state_from_pose(
    ref: Reference, x_m: float, y_m: float, yaw_rad: float, v_mps: float, a_mps2: float = 0.0, s_hint_m: float | None = None
) -> FrenetState:
    """Frenet state of a car at (x, y) heading yaw with speed v and longitudinal acceleration a.

    With the reference heading psi(s), curvature kappa(s) and heading error dpsi = yaw - psi:
        s_dot = v cos(dpsi) / (1 - kappa d),  d_dot = v sin(dpsi),
        s_ddot = a cos(dpsi) / (1 - kappa d), d_ddot = a sin(dpsi)   (curvature-rate terms neglected).
    Raises ValueError for non-finite inputs; s_dot is floored at 0 (the planner does not reverse).
    """
    values = (x_m, y_m, yaw_rad, v_mps, a_mps2)
    if not all(math.isfinite(float(v)) for v in values):
        raise ValueError(f"vehicle state must be finite, got x={x_m}, y={y_m}, yaw={yaw_rad}, v={v_mps}, a={a_mps2}")
    s_arr, d_arr = ref.to_frenet(np.array([x_m]), np.array([y_m]), s_hint_m=None if s_hint_m is None else np.array([s_hint_m]))
    s, d = float(s_arr[0]), float(d_arr[0])
    dpsi = yaw_rad - float(ref.heading(np.array([s]))[0])
    scale = 1.0 - float(ref.interp(ref.kappa_1pm, np.array([s]))[0]) * d
    scale = max(scale, 0.1)  # inside of a bend beyond the centre of curvature: keep finite
    return FrenetState(
        s_m=s,
        s_dot_mps=max(v_mps * math.cos(dpsi) / scale, 0.0),
        s_ddot_mps2=a_mps2 * math.cos(dpsi) / scale,
        d_m=d,
        d_dot_mps=v_mps * math.sin(dpsi),
        d_ddot_mps2=a_mps2 * math.sin(dpsi),
    )


def is_off_track(ref: Reference, state: FrenetState, tolerance_m: float) -> bool:
    """True when the car's centre is more than ``tolerance_m`` beyond the left or right edge."""
    s = np.array([state.s_m])
    return bool(state.d_m > float(ref.interp(ref.w_left_m, s)[0]) + tolerance_m or -state.d_m > float(ref.interp(ref.w_right_m, s)[0]) + tolerance_m)
