"""A minimum-curvature race line with a safety margin, as a box-constrained QP over lateral shifts."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.track.bounds import centre_reference, edge_distances
from hybrid_planner_ros.track.io import Centerline
from hybrid_planner_ros.track.reference import resample_closed_curve

if TYPE_CHECKING:
    import scipy.sparse as sp

FloatArray = NDArray[np.float64]

# Clearance of our safe race line beyond half the car's width [m] (hybrid-track raceline, the cached lines).
SAFE_CLEARANCE_M = 0.5
# Weight of |alpha|^2 [1/m^2 relative to the squared second differences]; see _solve_box_least_squares.
SHIFT_REGULARISATION = 1e-4


def min_curvature_raceline(centerline: Centerline, margin_m: float, ds_m: float = 2.0, iterations: int = 4) -> FloatArray:
    """Race line as an (n, 2) array that minimises curvature while keeping ``margin_m`` from both edges.

    Around a base line B with left normals N the line is P_i = B_i + alpha_i N_i, with alpha bounded by the
    edge distances along N less the margin. On a uniformly sampled closed curve the curvature at i is about
    |P_i+1 - 2 P_i + P_i-1| / ds^2, so minimising sum_i |P_i+1 - 2 P_i + P_i-1|^2 = |A alpha - b|^2 is a
    convex QP in alpha with box bounds, solved by OSQP as min 1/2 alpha' (2 A'A) alpha - (2 A'b)' alpha.
    The first base is the centre line; each further iteration re-linearises around the previous solution,
    resampled uniformly (linearly, so no spline overshoot pushes it towards an edge), with its own normals
    and edge distances (as TUM iterate their QP).
    """
    import scipy.sparse as sp  # here: only a race-line build needs it (every node imports the track package)

    if margin_m < 0:
        raise ValueError(f"margin_m must be >= 0, got {margin_m}")
    centre = centre_reference(centerline)
    base_x, base_y, _, _, _ = resample_closed_curve(centre.x_m, centre.y_m, ds_m)
    for _ in range(iterations):
        n = base_x.size
        base_yaw = np.arctan2(np.roll(base_y, -1) - np.roll(base_y, 1), np.roll(base_x, -1) - np.roll(base_x, 1))
        nx, ny = -np.sin(base_yaw), np.cos(base_yaw)
        w_left, w_right = edge_distances(centre, base_x, base_y, base_yaw)
        lower, upper = -(w_right - margin_m), w_left - margin_m
        if np.any(lower >= upper):
            raise ValueError(f"track is narrower than twice the margin ({margin_m} m) somewhere")
        second_diff = sp.diags([np.ones(n - 1), -2.0 * np.ones(n), np.ones(n - 1)], [-1, 0, 1], format="lil")
        second_diff[0, n - 1] = 1.0
        second_diff[n - 1, 0] = 1.0
        second_diff = second_diff.tocsr()
        a_matrix = sp.vstack([second_diff @ sp.diags(nx), second_diff @ sp.diags(ny)]).tocsr()
        rhs = -np.concatenate([second_diff @ base_x, second_diff @ base_y])
        alpha = _solve_box_least_squares(a_matrix, rhs, lower, upper)
        line_x, line_y = base_x + alpha * nx, base_y + alpha * ny
        base_x, base_y = _resample_polyline(line_x, line_y, ds_m)
    return np.column_stack([line_x, line_y])


def _solve_box_least_squares(a_matrix: sp.csr_matrix, rhs: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """argmin |A x - b|^2 + SHIFT_REGULARISATION |x|^2 subject to lower <= x <= upper (OSQP).

    A'A of second differences is nearly singular (a uniform shift barely changes curvature); the small
    penalty on the shift makes the QP well conditioned and acts as a trust region around the base line.
    """
    import osqp
    import scipy.sparse as sp

    n = lower.size
    hessian = sp.triu(2.0 * (a_matrix.T @ a_matrix) + 2.0 * SHIFT_REGULARISATION * sp.identity(n)).tocsc()
    gradient = -2.0 * (a_matrix.T @ rhs)
    solver = osqp.OSQP()
    solver.setup(
        P=hessian,
        q=gradient,
        A=sp.identity(n, format="csc"),
        l=lower,
        u=upper,
        eps_abs=1e-6,
        eps_rel=1e-6,
        max_iter=100000,
        polishing=True,
        verbose=False,
    )
    result = solver.solve()
    if result.info.status_val not in (1, 2):  # solved, solved inaccurate
        raise RuntimeError(f"race line QP failed: {result.info.status}")
    return np.clip(result.x, lower, upper)


def _resample_polyline(x_m: FloatArray, y_m: FloatArray, ds_m: float) -> tuple[FloatArray, FloatArray]:
    """Closed polyline resampled at uniform arc length by linear interpolation."""
    px, py = np.append(x_m, x_m[0]), np.append(y_m, y_m[0])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
    n = max(10, int(round(arc[-1] / ds_m)))
    s = np.arange(n) * (arc[-1] / n)
    return np.interp(s, arc, px), np.interp(s, arc, py)


def safe_raceline(centerline: Centerline, vehicle_width_m: float, clearance_m: float = SAFE_CLEARANCE_M, max_tries: int = 6):
    """Minimum-curvature line whose built reference keeps width/2 + clearance from both edges.

    The QP constrains its nodes only; the smooth reference between them can cut an inside edge a little
    (most at sharp kinks of the centre-line data), so the QP margin grows by the measured shortfall until
    the built reference (1 m samples, edge distances along its own normals) meets the requirement.
    Returns (line (n, 2), qp_margin_m, achieved_min_margin_m). Raises RuntimeError if it never does.
    """
    from hybrid_planner_ros.track.builder import build_reference
    from hybrid_planner_ros.vehicle import VehicleParams

    required = 0.5 * vehicle_width_m + clearance_m
    margin = required + 0.1
    probe_vehicle = VehicleParams()
    for _ in range(max_tries):
        line = min_curvature_raceline(centerline, margin)
        ref = build_reference("probe", centerline, line, probe_vehicle)
        achieved = float(min(ref.w_left_m.min(), ref.w_right_m.min()))
        if achieved >= required:
            return line, margin, achieved
        margin += (required - achieved) + 0.05
    raise RuntimeError(f"no race line keeps {required:.2f} m from the edges (best {achieved:.2f} m)")
