"""Oriented-rectangle geometry of the cars: corners, separating-axis overlap, exact clearance.

A car is the rectangle centred at (x, y), rotated by yaw, of length L (along yaw) and width W. For two
rectangles A, B and a unit axis u, the projections overlap by
    o(u) = r_A(u) + r_B(u) - |u . (c_B - c_A)|,   r(u) = (L/2) |u . e_x| + (W/2) |u . e_y|,
with e_x, e_y the rectangle's own axes. By the separating axis theorem the rectangles intersect iff
o(u) > 0 on all four edge normals (two per rectangle), and then min_u o(u) is the penetration depth
(the shortest translation separating them). Touching (o = 0 on some axis) is not an intersection.
Every function is vectorised over pairs: inputs broadcast to (n_pairs,).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def rectangle_corners(x_m: FloatArray, y_m: FloatArray, yaw_rad: FloatArray, length_m: float | FloatArray, width_m: float | FloatArray) -> FloatArray:
    """Corners (n, 4, 2) [m], counter-clockwise from front-left: FL, RL, RR, FR."""
    x, y, yaw, length, width = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (x_m, y_m, yaw_rad, length_m, width_m)))
    c, s = np.cos(yaw), np.sin(yaw)
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])  # (4, 2) in units of (hl, hw)
    lx = local[None, :, 0] * hl[:, None]
    ly = local[None, :, 1] * hw[:, None]
    cx = x[:, None] + c[:, None] * lx - s[:, None] * ly
    cy = y[:, None] + s[:, None] * lx + c[:, None] * ly
    return np.stack([cx, cy], axis=-1)


def separating_axis_overlap(
    xa_m: FloatArray,
    ya_m: FloatArray,
    yawa_rad: FloatArray,
    xb_m: FloatArray,
    yb_m: FloatArray,
    yawb_rad: FloatArray,
    length_m: float | FloatArray,
    width_m: float | FloatArray,
) -> FloatArray:
    """min over the four edge normals of o(u) [m], shape (n_pairs,) (see the module docstring).

    > 0: the rectangles intersect and the value is the penetration depth; <= 0: they are apart (or touch
    at 0) and -value is a lower bound on their distance. Both cars share ``length_m`` and ``width_m``
    (scalars or per-pair arrays).
    """
    xa, ya, ta, xb, yb, tb, length, width = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (xa_m, ya_m, yawa_rad, xb_m, yb_m, yawb_rad, length_m, width_m))
    )
    hl, hw = 0.5 * length, 0.5 * width
    ca, sa, cb, sb = np.cos(ta), np.sin(ta), np.cos(tb), np.sin(tb)
    dx, dy = xb - xa, yb - ya
    # Axes: A's x and y, B's x and y; stacked (4, n).
    ux = np.stack([ca, -sa, cb, -sb])
    uy = np.stack([sa, ca, sb, cb])
    r_a = hl * np.abs(ux * ca + uy * sa) + hw * np.abs(-ux * sa + uy * ca)
    r_b = hl * np.abs(ux * cb + uy * sb) + hw * np.abs(-ux * sb + uy * cb)
    overlap = r_a + r_b - np.abs(ux * dx + uy * dy)
    return overlap.min(axis=0)


def screened_overlap(
    xa_m: FloatArray,
    ya_m: FloatArray,
    yawa_rad: FloatArray,
    xb_m: FloatArray,
    yb_m: FloatArray,
    yawb_rad: FloatArray,
    length_m: float,
    width_m: float,
) -> FloatArray:
    """``separating_axis_overlap`` for the pairs whose centres are closer than the diagonal sqrt(L^2 + W^2) (only
    those can intersect); for the others diagonal - centre distance, which is < 0 and whose negative is a lower
    bound on their distance, as the overlap's is. The same contacts and depths at a fraction of the work when
    the cars are apart, which they are on almost every step."""
    xa, ya, ta, xb, yb, tb = (np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (xa_m, ya_m, yawa_rad, xb_m, yb_m, yawb_rad))
    out = np.hypot(length_m, width_m) - np.hypot(xb - xa, yb - ya)
    near = out > 0.0
    if near.any():
        out[near] = separating_axis_overlap(xa[near], ya[near], ta[near], xb[near], yb[near], tb[near], length_m, width_m)
    return out


def penetration_depth(
    xa_m: FloatArray,
    ya_m: FloatArray,
    yawa_rad: FloatArray,
    xb_m: FloatArray,
    yb_m: FloatArray,
    yawb_rad: FloatArray,
    length_m: float | FloatArray,
    width_m: float | FloatArray,
) -> FloatArray:
    """Penetration depth c >= 0 [m] per pair: max(separating_axis_overlap, 0)."""
    return np.maximum(separating_axis_overlap(xa_m, ya_m, yawa_rad, xb_m, yb_m, yawb_rad, length_m, width_m), 0.0)


def _point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance of points p (..., 2) to segments a-b (..., 2), broadcasting."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-18), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.hypot(*np.moveaxis(p - closest, -1, 0))


def rectangle_clearance(
    xa_m: FloatArray,
    ya_m: FloatArray,
    yawa_rad: FloatArray,
    xb_m: FloatArray,
    yb_m: FloatArray,
    yawb_rad: FloatArray,
    length_m: float | FloatArray,
    width_m: float | FloatArray,
) -> FloatArray:
    """Exact Euclidean distance [m] between the two rectangles per pair, 0 where they intersect.

    For disjoint convex polygons the distance is attained between a corner of one and an edge of the
    other: min over the 4 x 4 corner-edge distances in both directions.
    """
    corners_a = rectangle_corners(xa_m, ya_m, yawa_rad, length_m, width_m)
    corners_b = rectangle_corners(xb_m, yb_m, yawb_rad, length_m, width_m)
    corners_a, corners_b = np.broadcast_arrays(corners_a, corners_b)
    edges_a = (corners_a, np.roll(corners_a, -1, axis=1))
    edges_b = (corners_b, np.roll(corners_b, -1, axis=1))
    # (n, 4 corners, 4 edges)
    d_ab = _point_segment_distance(corners_a[:, :, None, :], edges_b[0][:, None, :, :], edges_b[1][:, None, :, :])
    d_ba = _point_segment_distance(corners_b[:, :, None, :], edges_a[0][:, None, :, :], edges_a[1][:, None, :, :])
    distance = np.minimum(d_ab.min(axis=(1, 2)), d_ba.min(axis=(1, 2)))
    overlap = separating_axis_overlap(xa_m, ya_m, yawa_rad, xb_m, yb_m, yawb_rad, length_m, width_m)
    return np.where(overlap > 0.0, 0.0, distance)


def pair_indices(n_agents: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """All unordered pairs (i < j) of n_agents, as two index arrays of length n (n - 1) / 2."""
    if n_agents < 0:
        raise ValueError(f"n_agents must be >= 0, got {n_agents}")
    i, j = np.triu_indices(n_agents, k=1)
    return i.astype(np.int64), j.astype(np.int64)
