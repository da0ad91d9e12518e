"""Kinematic single-track (bicycle) model of n agents, referenced at the car's centre.

State per agent: centre (x, y) [m], yaw psi [rad], speed v [m/s], acceleration a [m/s^2], steering angle
delta [rad]. With wheelbase L and l_r the distance from the rear axle to the centre:
    beta = atan(l_r tan(delta) / L)                      (slip angle at the centre)
    x_dot = v cos(psi + beta),  y_dot = v sin(psi + beta),  psi_dot = v cos(beta) tan(delta) / L.
The rear axle follows a circle of radius R = L / tan(delta), the centre one of radius sqrt(R^2 + l_r^2).

One step of dt (``step_bicycle``):
1. delta <- clip(delta + clip(delta_cmd - delta, -rate dt, rate dt), -delta_max, delta_max)  (held over the step);
2. a = clip(a_cmd, ax_min, ax_max), v' = clip(v + a dt, 0, v_max), travelled distance s = (v + v') dt / 2;
3. the centre moves along the arc of curvature k = cos(beta) tan(delta) / L: dpsi = k s and
   (dx, dy) = s sinc(dpsi / 2) (cos(chi + dpsi/2), sin(chi + dpsi/2)), chi = psi + beta,
which is exact for a steering angle held over the step (whatever the speed profile within it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.sim import kernels
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BicycleParams:
    """Geometry and limits of the kinematic single-track model (SI units as named)."""

    wheelbase_m: float
    rear_axle_to_centre_m: float
    max_steer_rad: float
    max_steer_rate_radps: float
    ax_max_mps2: float
    ax_min_mps2: float
    v_max_mps: float

    def __post_init__(self) -> None:
        if not (self.wheelbase_m > 0 and 0 <= self.rear_axle_to_centre_m and self.max_steer_rad > 0 and self.max_steer_rate_radps > 0):
            raise ValueError(f"bicycle geometry/steering limits out of range: {self}")
        if not (self.ax_max_mps2 > 0 and self.ax_min_mps2 < 0 and self.v_max_mps > 0):
            raise ValueError(f"bicycle acceleration/speed limits out of range: {self}")

    @classmethod
    def from_vehicle(cls, vehicle: VehicleParams, rear_axle_to_centre_m: float | None = None) -> "BicycleParams":
        """Take the limits of ``vehicle``; the centre sits wheelbase / 2 ahead of the rear axle unless given."""
        lr = 0.5 * vehicle.wheelbase_m if rear_axle_to_centre_m is None else float(rear_axle_to_centre_m)
        return cls(
            vehicle.wheelbase_m, lr, vehicle.max_steer_rad, vehicle.max_steer_rate_radps, vehicle.ax_max_mps2, vehicle.ax_min_mps2, vehicle.v_max_mps
        )


@dataclass(frozen=True)
class AgentStates:
    """Cartesian states of n agents, each array (n_agents,)."""

    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    v_mps: FloatArray
    a_mps2: FloatArray
    steer_rad: FloatArray

    def __post_init__(self) -> None:
        arrays = [np.atleast_1d(np.asarray(getattr(self, n), dtype=np.float64)) for n in ("x_m", "y_m", "yaw_rad", "v_mps", "a_mps2", "steer_rad")]
        shape = arrays[0].shape
        if len(shape) != 1 or any(a.shape != shape for a in arrays):
            raise ValueError(f"AgentStates arrays must all be 1-D of one length, got {[a.shape for a in arrays]}")
        if not np.isfinite(np.concatenate(arrays)).all():  # one test for all six: a state is built at every step
            raise ValueError("AgentStates must be finite")
        for name, array in zip(("x_m", "y_m", "yaw_rad", "v_mps", "a_mps2", "steer_rad"), arrays):
            object.__setattr__(self, name, array)

    @property
    def n_agents(self) -> int:
        return int(self.x_m.size)

    def with_values(self, **changes: FloatArray) -> "AgentStates":
        """A copy with some arrays replaced."""
        return replace(self, **changes)


def slip_angle(steer_rad: FloatArray, params: BicycleParams) -> FloatArray:
    """Slip angle beta = atan(l_r tan(delta) / L) [rad] at the centre: its velocity points along psi + beta."""
    return np.arctan(params.rear_axle_to_centre_m * np.tan(steer_rad) / params.wheelbase_m)


def rear_axle(states: AgentStates, params: BicycleParams) -> tuple[FloatArray, FloatArray]:
    """Rear axle positions (n,) [m]: centre - l_r (cos psi, sin psi)."""
    lr = params.rear_axle_to_centre_m
    return states.x_m - lr * np.cos(states.yaw_rad), states.y_m - lr * np.sin(states.yaw_rad)


def step_bicycle(
    states: AgentStates, steer_cmd_rad: FloatArray, accel_cmd_mps2: FloatArray, params: BicycleParams, dt_s: float, compiled: bool = True
) -> AgentStates:
    """Advance every agent by ``dt_s`` under the commands (n,) (see the module docstring); returns new states.

    The returned a_mps2 is the acceleration actually applied, (v' - v) / dt, after the limits. ``compiled``: by
    sim.kernels.bicycle, the same bits (its doc); False: the numpy formulation below, the reference.
    """
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    steer_cmd = np.broadcast_to(np.asarray(steer_cmd_rad, dtype=np.float64), states.x_m.shape)
    accel_cmd = np.broadcast_to(np.asarray(accel_cmd_mps2, dtype=np.float64), states.x_m.shape)
    if not (np.isfinite(steer_cmd).all() and np.isfinite(accel_cmd).all()):
        raise ValueError("steering and acceleration commands must be finite")
    if compiled:
        x, y, yaw, v, a, steer = kernels.bicycle(
            states.x_m,
            states.y_m,
            states.yaw_rad,
            states.v_mps,
            states.steer_rad,
            steer_cmd.copy(),  # broadcast_to's views are read-only: one compiled signature for every caller
            accel_cmd.copy(),
            params.wheelbase_m,
            params.rear_axle_to_centre_m,
            params.max_steer_rad,
            params.max_steer_rate_radps,
            params.ax_min_mps2,
            params.ax_max_mps2,
            params.v_max_mps,
            dt_s,
        )
        return AgentStates(x_m=x, y_m=y, yaw_rad=yaw, v_mps=v, a_mps2=a, steer_rad=steer)
    max_delta_step = params.max_steer_rate_radps * dt_s
    steer = states.steer_rad + np.clip(steer_cmd - states.steer_rad, -max_delta_step, max_delta_step)
    steer = np.clip(steer, -params.max_steer_rad, params.max_steer_rad)
    accel = np.clip(accel_cmd, params.ax_min_mps2, params.ax_max_mps2)
    v_next = np.clip(states.v_mps + accel * dt_s, 0.0, params.v_max_mps)
    distance = 0.5 * (states.v_mps + v_next) * dt_s
    tan_delta = np.tan(steer)
    beta = slip_angle(steer, params)
    curvature = np.cos(beta) * tan_delta / params.wheelbase_m
    dpsi = curvature * distance
    chi_mid = states.yaw_rad + beta + 0.5 * dpsi
    chord = distance * np.sinc(dpsi / (2.0 * np.pi))  # sinc(x) = sin(pi x) / (pi x): sin(dpsi/2) / (dpsi/2)
    return AgentStates(
        x_m=states.x_m + chord * np.cos(chi_mid),
        y_m=states.y_m + chord * np.sin(chi_mid),
        yaw_rad=wrap_angle(states.yaw_rad + dpsi),
        v_mps=v_next,
        a_mps2=(v_next - states.v_mps) / dt_s,
        steer_rad=steer,
    )
