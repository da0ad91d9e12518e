"""Driven-path curvature, speed and accelerations of Frenet trajectories (time-parameterised, Werling 2010).

With g = 1 - kappa_r d, the path derivatives d' = d_dot / s_dot and d'' = (d_ddot - d' s_ddot) / s_dot^2
(prime: d/ds), and the heading error theta = atan(d' / g):
    kappa = ((d'' + (kappa_r' d + kappa_r d') tan theta) cos^2 theta / g + kappa_r) cos theta / g
    v     = sqrt((s_dot g)^2 + d_dot^2)
    ax    = dv/dt = (s_dot s_ddot g^2 - s_dot^2 g (kappa_r' s_dot d + kappa_r d_dot) + d_dot d_ddot) / v
    ay    = v^2 kappa
kappa_r, kappa_r' are the reference curvature [1/m] and its arc-length derivative [1/m^2] at s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# Floors that keep the formulas finite: g (a point at or behind the reference's centre of curvature) and v.
MIN_G = 0.05
MIN_V_MPS = 1e-3


@dataclass(frozen=True)
class PathKinematics:
    """Per-sample quantities of Frenet trajectories; every array has the broadcast shape of the inputs."""

    kappa_1pm: FloatArray
    v_mps: FloatArray
    ax_mps2: FloatArray
    ay_mps2: FloatArray
    heading_error_tan: FloatArray  # tan(theta), theta = yaw - reference heading
    g: FloatArray  # 1 - kappa_r d


def frenet_kinematics(
    s_dot_mps: FloatArray,
    s_ddot_mps2: FloatArray,
    d_m: FloatArray,
    d_dot_mps: FloatArray,
    d_ddot_mps2: FloatArray,
    kappa_ref_1pm: FloatArray,
    dkappa_ref_1pm2: FloatArray,
    min_s_dot_mps: float = 0.5,
) -> PathKinematics:
    """Curvature [1/m], speed [m/s], tangential and lateral acceleration [m/s^2] (equations in the module doc).

    Arguments broadcast against each other (e.g. longitudinal (1, n_lon, n_t) against lateral
    (n_lat, n_lon, n_t)). s_dot is floored at ``min_s_dot_mps`` only where it divides (d' and d'').
    """
    g = np.maximum(1.0 - kappa_ref_1pm * d_m, MIN_G)
    s_dot_safe = np.maximum(s_dot_mps, min_s_dot_mps)
    inv_s_dot = 1.0 / s_dot_safe
    d_s = d_dot_mps * inv_s_dot
    d_ss = (d_ddot_mps2 - d_s * s_ddot_mps2) * (inv_s_dot * inv_s_dot)
    inv_g = 1.0 / g
    tan_theta = d_s * inv_g
    cos2 = 1.0 / (1.0 + tan_theta * tan_theta)
    cos_theta = np.sqrt(cos2)
    kappa = ((d_ss + (dkappa_ref_1pm2 * d_m + kappa_ref_1pm * d_s) * tan_theta) * cos2 * inv_g + kappa_ref_1pm) * cos_theta * inv_g
    sg = s_dot_mps * g
    v = np.maximum(np.sqrt(sg * sg + d_dot_mps * d_dot_mps), MIN_V_MPS)
    dv2_half = sg * (s_ddot_mps2 * g - s_dot_mps * (dkappa_ref_1pm2 * s_dot_mps * d_m + kappa_ref_1pm * d_dot_mps)) + d_dot_mps * d_ddot_mps2
    ax = dv2_half / v
    ay = v * v * kappa
    return PathKinematics(kappa, v, ax, ay, tan_theta, g)
