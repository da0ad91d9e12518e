"""Tracking controller: pure pursuit on the planned path, speed feed-forward plus P-control, vectorised.

Steering (rear-axle pure pursuit): project the rear axle r onto the planned polyline (the nearest point of
the nearest segment, arc position sigma_p), take the target point P at arc position sigma_p + L_d with
    L_d = clip(t_la v, L_min, L_max)
(extrapolated along the last segment beyond the end), and steer onto the circle through r tangent to the
heading and through P:
    alpha = atan2(P_y - r_y, P_x - r_x) - psi,   delta_cmd = atan(2 L sin(alpha) / |P - r|).
Speed: a_cmd = a_plan(t + dt/2) + k_v (v_plan(t + dt) - v), t the time since the agent's plan; the
acceleration held over the step is the plan's at mid-step, so that v(t + dt) = v_plan(t + dt) when on plan.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.sim import kernels
from hybrid_planner_ros.sim.config import ControllerConfig
from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.sim.dynamics import AgentStates, BicycleParams, rear_axle
from hybrid_planner_ros.sim.trajectory import Trajectory, TrajectoryBatch

FloatArray = NDArray[np.float64]


def lookahead_points(px_m: FloatArray, py_m: FloatArray, x_m: FloatArray, y_m: FloatArray, lookahead_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Target points (n,) at arc distance ``lookahead_m`` (n,) past each point's projection on its polyline.

    px, py: polylines (n, m) [m]; x, y: query points (n,) [m].
    """
    n, m = px_m.shape
    sx, sy = np.diff(px_m, axis=1), np.diff(py_m, axis=1)  # (n, m-1) segment vectors
    seg_len = np.hypot(sx, sy)
    rx, ry = x_m[:, None] - px_m[:, :-1], y_m[:, None] - py_m[:, :-1]
    u = np.clip((rx * sx + ry * sy) / np.maximum(seg_len * seg_len, 1e-12), 0.0, 1.0)
    dist2 = (rx - u * sx) ** 2 + (ry - u * sy) ** 2
    rows = np.arange(n)
    k = np.argmin(dist2, axis=1)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(seg_len, axis=1)], axis=1)  # (n, m)
    target = cum[rows, k] + u[rows, k] * seg_len[rows, k] + lookahead_m
    j = np.clip(np.sum(cum <= target[:, None], axis=1) - 1, 0, m - 2)  # segment holding the target (or the last)
    frac = (target - cum[rows, j]) / np.maximum(seg_len[rows, j], 1e-12)  # > 1 beyond the end: extrapolate
    return px_m[rows, j] + frac * sx[rows, j], py_m[rows, j] + frac * sy[rows, j]


def tracking_commands(
    states: AgentStates,
    batch: TrajectoryBatch,
    elapsed_s: FloatArray,
    params: BicycleParams,
    config: ControllerConfig,
    dt_s: float,
    compiled: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Steering and acceleration commands (n,) [rad], [m/s^2] following each agent's planned trajectory.

    elapsed_s (n,): time since each agent's plan started [s]. See the module docstring for the laws.
    ``compiled``: by sim.kernels.tracking, the same bits (its doc); False: the numpy formulation below, the
    reference.
    """
    if compiled:
        return kernels.tracking(
            states.x_m,
            states.y_m,
            states.yaw_rad,
            states.v_mps,
            batch.t_s,
            batch.map_values,
            np.asarray(elapsed_s, dtype=np.float64),
            params.wheelbase_m,
            params.rear_axle_to_centre_m,
            config.lookahead_time_s,
            config.lookahead_min_m,
            config.lookahead_max_m,
            config.speed_gain_1ps,
            dt_s,
        )
    lookahead = np.clip(config.lookahead_time_s * states.v_mps, config.lookahead_min_m, config.lookahead_max_m)
    rx, ry = rear_axle(states, params)
    px, py = batch.map_values[0], batch.map_values[1]
    tx, ty = lookahead_points(px, py, rx, ry, lookahead)
    alpha = wrap_angle(np.arctan2(ty - ry, tx - rx) - states.yaw_rad)
    distance = np.maximum(np.hypot(tx - rx, ty - ry), 1e-3)
    steer = np.arctan(2.0 * params.wheelbase_m * np.sin(alpha) / distance)
    v_plan = batch.sample_map(elapsed_s + dt_s)[3]
    a_plan = batch.sample_map(elapsed_s + 0.5 * dt_s)[4]
    accel = a_plan + config.speed_gain_1ps * (v_plan - states.v_mps)
    return steer, accel


def track_one(
    trajectory: Trajectory,
    x_m: float,
    y_m: float,
    yaw_rad: float,
    v_mps: float,
    elapsed_s: float,
    params: BicycleParams,
    config: ControllerConfig,
    dt_s: float,
) -> tuple[float, float, float]:
    """One car following ``trajectory`` (``elapsed_s`` after its t = 0) from the pose x, y, yaw at speed v:
    (steering angle [rad], acceleration [m/s^2], the plan's speed at elapsed + dt [m/s]), by the same law as
    ``tracking_commands`` (a batch of one), so a controller outside the simulator commands what it would."""
    state = AgentStates(
        x_m=np.array([x_m]), y_m=np.array([y_m]), yaw_rad=np.array([yaw_rad]), v_mps=np.array([v_mps]), a_mps2=np.zeros(1), steer_rad=np.zeros(1)
    )
    batch = TrajectoryBatch.stack([trajectory])
    elapsed = np.array([elapsed_s])
    steer, accel = tracking_commands(state, batch, elapsed, params, config, dt_s)
    return float(steer[0]), float(accel[0]), float(batch.sample_map(elapsed + dt_s)[3][0])
