"""The race-line reference of a closed track and its Frenet frame (d = 0 on the race line, positive left).

Between two samples k and k+1 the reference is the chord P(u) = P_k + u (P_k+1 - P_k), u in [0, 1], with
the normal blended linearly, N(u) = (1 - u) N_k + u N_k+1. A point is p = P(u) + d N(u) / |N(u)|. Because
the normals are blended there are no gaps or overlaps between segments on the outside or inside of a bend
(as a per-segment normal would have), and both directions of the conversion use the same formula, so a
Cartesian -> Frenet -> Cartesian round trip is exact up to rounding.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.track.cache import keep_in_cache, track_cache_dir

FloatArray = NDArray[np.float64]

# Lookup grid for Cartesian -> Frenet without a hint: cell size and padding around the reference [m].
GRID_CELL_M = 2.0
GRID_PAD_M = 60.0


@dataclass(frozen=True)
class Reference:
    """Uniformly sampled closed reference. Arrays have shape (n,); sample k is at s = k * ds_m.

    ``spec`` is the track spec it was resolved from (``track.resolve_track``: a vendored name or a centre-line
    CSV path), so another process can rebuild it from one string; '' when it cannot (an explicit race line,
    a message, a probe).
    """

    name: str
    s_m: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    kappa_1pm: FloatArray
    w_left_m: FloatArray
    w_right_m: FloatArray
    v_ref_mps: FloatArray
    length_m: float
    _tree: Any = field(init=False, repr=False, compare=False, default=None)  # scipy's cKDTree, built when first needed
    # Per-segment constants of the Frenet map, set by __post_init__.
    _nx: FloatArray = field(init=False, repr=False, compare=False)
    _ny: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dx: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dy: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dnx: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dny: FloatArray = field(init=False, repr=False, compare=False)
    _seg_a2: FloatArray = field(init=False, repr=False, compare=False)
    _seg_cross_dn0: FloatArray = field(init=False, repr=False, compare=False)
    _grid: tuple[float, float, NDArray[np.int32]] | None = field(init=False, repr=False, compare=False, default=None)
    _tables: dict[tuple[str, ...], tuple[FloatArray, ...]] = field(init=False, repr=False, compare=False, default_factory=dict)  # kernel_tables
    spec: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        n = self.s_m.size
        for name in ("x_m", "y_m", "yaw_rad", "kappa_1pm", "w_left_m", "w_right_m", "v_ref_mps"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"Reference.{name} must have shape ({n},), got {getattr(self, name).shape}")
        if n < 10 or not np.allclose(np.diff(self.s_m), self.ds_m, rtol=1e-6, atol=1e-9) or self.s_m[0] != 0.0:
            raise ValueError("Reference.s_m must start at 0 and be uniformly spaced with at least 10 samples")
        # Per-segment constants of the Frenet map (segment k runs from sample k to k+1).
        nx, ny = -np.sin(self.yaw_rad), np.cos(self.yaw_rad)
        derived = {
            "_nx": nx,
            "_ny": ny,
            "_seg_dx": np.roll(self.x_m, -1) - self.x_m,
            "_seg_dy": np.roll(self.y_m, -1) - self.y_m,
            "_seg_dnx": np.roll(nx, -1) - nx,
            "_seg_dny": np.roll(ny, -1) - ny,
        }
        derived["_seg_a2"] = -(derived["_seg_dx"] * derived["_seg_dny"] - derived["_seg_dy"] * derived["_seg_dnx"])
        derived["_seg_cross_dn0"] = derived["_seg_dx"] * ny - derived["_seg_dy"] * nx
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    def _kd_tree(self) -> Any:
        """The samples' KD-tree, built on first use: a node that only reads the cached projection grid never
        needs it, and importing scipy.spatial cost every node about 0.3 s of CPU at start-up."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            object.__setattr__(self, "_tree", cKDTree(np.column_stack([self.x_m, self.y_m])))
        return self._tree

    @property
    def n(self) -> int:
        return int(self.s_m.size)

    @property
    def ds_m(self) -> float:
        return self.length_m / self.s_m.size

    # -- interpolation along s -------------------------------------------------------------------------
    def _segment(self, s_m: FloatArray) -> tuple[NDArray[np.int64], FloatArray]:
        """Segment index k and fraction u in [0, 1) of arc lengths (wrapped onto one lap)."""
        pos = np.mod(np.asarray(s_m, dtype=np.float64), self.length_m) / self.ds_m
        k = np.minimum(np.floor(pos).astype(np.int64), self.n - 1)
        return k, pos - k

    def interp(self, values: FloatArray, s_m: FloatArray) -> FloatArray:
        """Periodic linear interpolation of per-sample ``values`` at arc lengths ``s_m``."""
        return self._interp_at(values, *self._segment(s_m))

    def _interp_at(self, values: FloatArray, k: NDArray[np.int64], u: FloatArray) -> FloatArray:
        return values[k] * (1.0 - u) + values[(k + 1) % self.n] * u

    def centre_offset(self, s_m: FloatArray) -> FloatArray:
        """c(s) = (w_l - w_r) / 2 [m]: where the track's centre line is, left of the race line. Its change
        along s is how fast the race line sweeps across the track (a car holding its place on the track
        moves by that much relative to the race line)."""
        return self.at(s_m).centre_offset()  # one lookup for both widths

    def at(self, s_m: FloatArray) -> "ReferenceAt":
        """The reference at fixed arc lengths: interp, heading and to_cartesian there with the segment lookup
        done once (the same helpers as the methods here, so the same values)."""
        return ReferenceAt(self, *self._segment(s_m))

    def heading(self, s_m: FloatArray) -> FloatArray:
        """Reference heading at ``s_m`` (blended normal direction, consistent with the Frenet frame)."""
        nx, ny = self._normal(*self._segment(s_m))
        return np.arctan2(-nx, ny)

    def _normal(self, k: NDArray[np.int64], u: FloatArray) -> tuple[FloatArray, FloatArray]:
        nx = self._nx[k] + u * self._seg_dnx[k]
        ny = self._ny[k] + u * self._seg_dny[k]
        norm = np.hypot(nx, ny)
        return nx / norm, ny / norm

    # -- Frenet -> Cartesian ---------------------------------------------------------------------------
    def to_cartesian(self, s_m: FloatArray, d_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Map frame (x, y) of Frenet points (s, d); any matching shapes, s wraps at the lap length."""
        s_m, d_m = np.broadcast_arrays(np.asarray(s_m, dtype=np.float64), np.asarray(d_m, dtype=np.float64))
        k, u = self._segment(s_m)
        return self._cartesian_at(k, u, d_m, self._normal(k, u))

    def _cartesian_at(
        self, k: NDArray[np.int64], u: FloatArray, d_m: FloatArray, normal: tuple[FloatArray, FloatArray]
    ) -> tuple[FloatArray, FloatArray]:
        nx, ny = normal
        return self.x_m[k] + u * self._seg_dx[k] + d_m * nx, self.y_m[k] + u * self._seg_dy[k] + d_m * ny

    # -- Cartesian -> Frenet ---------------------------------------------------------------------------
    def to_frenet(self, x_m: FloatArray, y_m: FloatArray, s_hint_m: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Frenet (s, d) of map points; s in [0, length).

        Without ``s_hint_m`` each point starts from the reference sample nearest to its cell of a 2 m grid
        over the track (built once, on first use, by a KD-tree), refined by two Newton steps. With a hint
        (same shape, or a scalar) it starts from the hint and slides along the reference by Newton steps
        on the along-track error, so a point near a hairpin or a crossing stays on the intended branch;
        hints within a few tens of metres of the truth converge.
        """
        from hybrid_planner_ros.track import frenet_kernel  # here: a process that never projects never loads numba

        x_m, y_m = np.broadcast_arrays(np.asarray(x_m, dtype=np.float64), np.asarray(y_m, dtype=np.float64))
        shape = x_m.shape
        px, py = _kernel_array(x_m.ravel()), _kernel_array(y_m.ravel())
        if not (np.isfinite(px).all() and np.isfinite(py).all()):
            raise ValueError("to_frenet: a point is not finite")
        if s_hint_m is None:
            s_start, steps = _kernel_array(self._coarse_s(px, py)), 2
        else:
            s_start, steps = _kernel_array(np.broadcast_to(np.asarray(s_hint_m, dtype=np.float64), shape).ravel()), 4
            if not np.isfinite(s_start).all():
                raise ValueError("to_frenet: a hint is not finite")
        s, d = frenet_kernel.project(px, py, s_start, steps, self._frenet_tables(), self.length_m, self.ds_m)
        return s.reshape(shape), d.reshape(shape)

    def poses(self, s_m: FloatArray, d_m: FloatArray, heading_tan: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """x, y and yaw (n,) of a path at Frenet (s, d) (n,) whose heading makes the angle arctan(heading_tan) with
        the reference's: ``at(s).to_cartesian(d)`` and ``at(s).heading() + arctan(heading_tan)`` wrapped to
        [-pi, pi), the same bits, in one compiled pass (a planned trajectory's pose, every cycle)."""
        from hybrid_planner_ros.track import frenet_kernel

        tables = self.kernel_tables(("x_m", "y_m", "_nx", "_ny", "_seg_dx", "_seg_dy", "_seg_dnx", "_seg_dny"))
        s, d, tan = (_kernel_array(np.asarray(values, dtype=np.float64)) for values in (s_m, d_m, heading_tan))
        return frenet_kernel.poses(s, d, tan, tables, self.length_m, self.ds_m)

    def _frenet_tables(self) -> tuple[FloatArray, ...]:
        """The per-sample arrays frenet_kernel.project reads, in its order."""
        return self.kernel_tables(
            ("x_m", "y_m", "_nx", "_ny", "_seg_dx", "_seg_dy", "_seg_dnx", "_seg_dny", "_seg_a2", "_seg_cross_dn0", "kappa_1pm", "s_m")
        )

    def kernel_tables(self, names: tuple[str, ...]) -> tuple[FloatArray, ...]:
        """The per-sample arrays ``names`` (fields, or the segment constants such as ``_nx``) as writable C arrays,
        made once per tuple of names: the one type a compiled kernel is built for (a read-only array, as np.load
        or a message buffer gives, is another type to numba, and would compile again in the middle of a race)."""
        tables = self._tables.get(names)
        if tables is None:
            tables = tuple(_kernel_array(getattr(self, name)) for name in names)
            self._tables[names] = tables
        return tables

    def _coarse_s(self, px: FloatArray, py: FloatArray) -> FloatArray:
        """Arc length of the sample nearest to each point's grid cell (points off the grid: KD-tree)."""
        lookup = self._grid
        if lookup is None:
            lookup = self._lookup_grid()
            object.__setattr__(self, "_grid", lookup)
        x0, y0, grid = lookup
        ix = np.floor((px - x0) / GRID_CELL_M).astype(np.int64)
        iy = np.floor((py - y0) / GRID_CELL_M).astype(np.int64)
        inside = (ix >= 0) & (ix < grid.shape[0]) & (iy >= 0) & (iy < grid.shape[1])
        idx = np.empty(px.size, dtype=np.int64)
        idx[inside] = grid[ix[inside], iy[inside]]
        if not np.all(inside):
            idx[~inside] = self._kd_tree().query(np.column_stack([px[~inside], py[~inside]]), k=1)[1]
        return self.s_m[idx]

    def _lookup_grid(self) -> tuple[float, float, NDArray[np.int32]]:
        """The nearest-sample grid of _coarse_s: loaded from the track cache (track_cache_dir()/frenet_grids,
        keyed by the reference's samples), else built by the KD-tree (about 0.4 s for Yas Marina, in every node
        that projects poses, at every start) and stored there."""
        x0, y0 = self.x_m.min() - GRID_PAD_M, self.y_m.min() - GRID_PAD_M
        nx = int(np.ceil((self.x_m.max() + GRID_PAD_M - x0) / GRID_CELL_M))
        ny = int(np.ceil((self.y_m.max() + GRID_PAD_M - y0) / GRID_CELL_M))
        digest = hashlib.sha256(np.array([GRID_CELL_M, GRID_PAD_M, nx, ny]).tobytes() + self.x_m.tobytes() + self.y_m.tobytes()).hexdigest()
        path = track_cache_dir() / "frenet_grids" / f"{digest[:24]}.npy"
        try:
            grid = np.load(path)
            if grid.shape == (nx, ny) and grid.dtype == np.int32:
                return x0, y0, grid
        except (OSError, ValueError):
            pass
        cx, cy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * GRID_CELL_M, y0 + (np.arange(ny) + 0.5) * GRID_CELL_M, indexing="ij")
        _, idx = self._kd_tree().query(np.column_stack([cx.ravel(), cy.ravel()]), k=1)
        grid = np.asarray(idx, dtype=np.int32).reshape(nx, ny)
        keep_in_cache(path, lambda f: np.save(f, grid))
        return x0, y0, grid


def _kernel_array(values: FloatArray) -> FloatArray:
    """``values`` as a writable C-contiguous float64 array, the one type the compiled kernels are built for."""
    if values.dtype == np.float64 and values.flags.c_contiguous and values.flags.writeable:
        return values
    return np.array(values, dtype=np.float64, order="C")


def resample_closed_curve(x_m: FloatArray, y_m: FloatArray, ds_target_m: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]:
    """Fit a periodic cubic spline through a closed polyline and resample it at uniform arc length.

    Returns (x, y, yaw, kappa, length) at n = round(length / ds_target) samples. Curvature is positive for a
    left (counter-clockwise) turn: kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^1.5.
    """
    from scipy.interpolate import CubicSpline  # here, not at the top: only a track build needs it, not each node

    if ds_target_m <= 0:
        raise ValueError(f"ds_target_m must be > 0, got {ds_target_m}")
    pts = np.column_stack([x_m, y_m])
    if np.hypot(*(pts[0] - pts[-1])) < 1e-6:
        pts = pts[:-1]
    closed = np.vstack([pts, pts[:1]])
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    if np.any(np.diff(chord) <= 1e-9):
        raise ValueError("closed curve has repeated consecutive points")
    # Two passes: the second parameterises the spline by its own arc length, so resampling is uniform in s.
    for _ in range(2):
        spline = CubicSpline(chord, closed, bc_type="periodic")
        fine = np.linspace(0.0, chord[-1], 20 * closed.shape[0] + 1)
        speed = np.hypot(*spline(fine, 1).T)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
        length = float(arc[-1])
        n = max(10, int(round(length / ds_target_m)))
        s_uniform = np.arange(n) * (length / n)
        param = np.interp(s_uniform, arc, fine)
        closed = np.vstack([spline(param), spline(param[:1])])
        chord = np.concatenate([s_uniform, [length]])
    spline = CubicSpline(chord, closed, bc_type="periodic")
    p, d1, d2 = spline(chord[:-1]), spline(chord[:-1], 1), spline(chord[:-1], 2)
    yaw = np.arctan2(d1[:, 1], d1[:, 0])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(d1[:, 0], d1[:, 1]) ** 3
    return p[:, 0].copy(), p[:, 1].copy(), yaw, kappa, length


class ReferenceAt:
    """Reference.at's result: the segment (k, u) of a set of arc lengths, for several lookups there."""

    def __init__(self, ref: Reference, k: NDArray[np.int64], u: FloatArray) -> None:
        self.ref, self.k, self.u = ref, k, u
        self._nxy: tuple[FloatArray, FloatArray] | None = None

    def interp(self, values: FloatArray) -> FloatArray:
        return self.ref._interp_at(values, self.k, self.u)

    def centre_offset(self) -> FloatArray:
        """Reference.centre_offset here."""
        return 0.5 * (self.interp(self.ref.w_left_m) - self.interp(self.ref.w_right_m))

    def _normal(self) -> tuple[FloatArray, FloatArray]:
        if self._nxy is None:
            self._nxy = self.ref._normal(self.k, self.u)
        return self._nxy

    def heading(self) -> FloatArray:
        nx, ny = self._normal()
        return np.arctan2(-nx, ny)

    def to_cartesian(self, d_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self.ref._cartesian_at(self.k, self.u, d_m, self._normal())
