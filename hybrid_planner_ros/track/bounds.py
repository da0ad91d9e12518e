"""Track edges: the centre line with its widths as a reference, and edge distances along any line's normals."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.track.io import Centerline
from hybrid_planner_ros.track.reference import Reference, resample_closed_curve

FloatArray = NDArray[np.float64]

# How far along a ray an edge is looked for [m]; wider than any track in the database.
MAX_EDGE_DISTANCE_M = 60.0


def centre_reference(centerline: Centerline, ds_m: float = 1.0) -> Reference:
    """The centre line as a Reference whose w_left / w_right are the track widths (v_ref unused, zero)."""
    cx, cy, yaw, kappa, length = resample_closed_curve(centerline.x_m, centerline.y_m, ds_m)
    n = cx.size
    s = np.arange(n, dtype=np.float64) * (length / n)
    zeros = np.zeros(n)
    plain = Reference("centre", s, cx, cy, yaw, kappa, zeros, zeros, zeros, length)
    # Widths are given at the data points: place them at their arc length and interpolate periodically.
    s_data, _ = plain.to_frenet(centerline.x_m, centerline.y_m)
    order = np.argsort(s_data)
    s_sorted = s_data[order]
    period_s = np.concatenate([s_sorted - length, s_sorted, s_sorted + length])

    def periodic(values: FloatArray) -> FloatArray:
        v = values[order]
        return np.interp(s, period_s, np.concatenate([v, v, v]))

    return Reference("centre", s, cx, cy, yaw, kappa, periodic(centerline.w_left_m), periodic(centerline.w_right_m), zeros, length)


def edge_polylines(centre: Reference) -> tuple[FloatArray, FloatArray]:
    """Left and right edges as closed (n, 2) polylines sampled like ``centre``."""
    left = np.column_stack(centre.to_cartesian(centre.s_m, centre.w_left_m))
    right = np.column_stack(centre.to_cartesian(centre.s_m, -centre.w_right_m))
    return left, right


def edge_distances(centre: Reference, x_m: FloatArray, y_m: FloatArray, yaw_rad: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distances [m] from points (x, y) with heading yaw to the left and right edge, along the left normal.

    Each ray p + t n (t > 0 to the left, t < 0 to the right) is intersected with the edge polyline segments
    near the point (a window around its centre-line arc length); the nearest hit counts. A ray that finds
    no edge in the window falls back to the perpendicular estimate from the centre-line offset.
    """
    x_m, y_m, yaw_rad = (np.asarray(a, dtype=np.float64) for a in (x_m, y_m, yaw_rad))
    s_c, d_c = centre.to_frenet(x_m, y_m)
    nx, ny = -np.sin(yaw_rad), np.cos(yaw_rad)
    left_poly, right_poly = edge_polylines(centre)
    half = int(np.ceil(MAX_EDGE_DISTANCE_M / centre.ds_m))
    window = (np.rint(s_c / centre.ds_m).astype(np.int64)[:, None] + np.arange(-half, half + 1)[None, :]) % centre.n
    results = []
    for poly, sign, fallback in (
        (left_poly, 1.0, centre.interp(centre.w_left_m, s_c) - d_c),
        (right_poly, -1.0, centre.interp(centre.w_right_m, s_c) + d_c),
    ):
        a = poly[window]
        b = poly[(window + 1) % centre.n]
        ex, ey = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
        rx, ry = sign * nx[:, None], sign * ny[:, None]
        qx, qy = a[..., 0] - x_m[:, None], a[..., 1] - y_m[:, None]
        # Solve p + t r = a + v e: t = cross(q, e) / cross(r, e), v = cross(q, r) / cross(r, e).
        denom = rx * ey - ry * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qx * ey - qy * ex) / denom
            v = (qx * ry - qy * rx) / denom
        hit = (np.abs(denom) > 1e-12) & (v >= 0.0) & (v <= 1.0) & (t > 0.0) & (t < MAX_EDGE_DISTANCE_M)
        t = np.where(hit, t, np.inf).min(axis=1)
        results.append(np.where(np.isfinite(t), t, fallback))
    return results[0], results[1]
