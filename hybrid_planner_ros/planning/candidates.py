"""Candidate trajectories of the sampling planner: Werling primitives combined, all at once with numpy.

Layout. Longitudinal profiles (index j, n_lon = n_end_speeds) are arrays (n_lon, n_t); lateral profiles
are (n_sets, n_lat, n_lon, n_t), and candidate index = (set * n_lat + lat) * n_lon + lon. Reference
quantities depend on s only, hence only on the longitudinal profile: they are looked up n_lon x n_t times,
not n_candidates x n_t times.

Sampling (from the current Frenet state x0 = (s, s_dot, s_ddot, d, d_dot, d_ddot)):
- end speeds: linspace(v_min, min(scale * max(s_dot0, v_rl), v_max), n_lon - 1) plus p_vel * v_rl, with
  v_rl the race line's speed at s0 (the p_vel-scaled target, = v_rl for the baseline);
- end offsets, per longitudinal profile j: linspace(-w_r + h, w_l - h, n_lat - 1) at s_end,j, plus 0
  (the race line), with h = half the car width + the bound margin;
- set 0 ("race-line relative"): the quintic d(t) itself; the car ends at a constant offset from the race
  line, moving parallel to it (d' = d'' = 0 at T);
- set 1 ("track relative"): the lateral motion is re-expressed relative to the track centre,
  d(t) = q(t) + phi(t) (c(s(t)) - c(s_end)), q the set-0 quintic, c(s) = (w_l - w_r)/2 the smoothed offset
  of the track centre from the race line and phi(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (tau = t / T).
  phi, phi', phi'' vanish at t = 0, so the start state is matched exactly; d(T) = q(T) = d_end, and at T the
  car moves parallel to the track centre (e.g. holds the inside of a bend where the race line crosses to
  the outside) instead of parallel to the race line. Both sets share their end points.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import lru_cache

import numpy as np
from numba import njit
from numpy.typing import NDArray

from hybrid_planner_ros.planning.config import PlannerConfig
from hybrid_planner_ros.planning.kinematics import MIN_G, MIN_V_MPS, PathKinematics, frenet_kinematics
from hybrid_planner_ros.planning.polynomials import power_basis, quartic_coefficients, quintic_coefficients
from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import VehicleParams

FloatArray = NDArray[np.float64]

# Columns of the per-sample lookup table.
COLUMNS = ("kappa", "dkappa", "w_left", "w_right", "v_ref", "centre", "dcentre", "ddcentre")
_COL = {name: i for i, name in enumerate(COLUMNS)}


@dataclass(frozen=True)
class PlannerTables:
    """Everything that does not depend on the state: time grid, polynomial bases, reference lookup table.

    t_s (n_t,) sample times dt..T [s]; basis4 (3, 5, n_t) and basis5 (3, 6, n_t) power bases (value and two
    derivatives); blend (3, n_t) phi, phi', phi''; table (n + 1, 8) per-sample reference columns COLUMNS
    (the first row repeated at the end) and its forward differences table_step; half_width_m the bound
    shrink h = width / 2 + margin. basis5_evasive (3, 6, n_t): the quintic's power basis at min(t, T_e),
    T_e = config.evasive_lateral_s, for the evasive pool (``generate_candidates``); None when that is off.
    """

    t_s: FloatArray
    basis4: FloatArray
    basis5: FloatArray
    blend: FloatArray
    table: FloatArray
    table_step: FloatArray
    length_m: float
    ds_m: float
    n_samples: int
    half_width_m: float
    basis5_evasive: FloatArray | None = None

    @classmethod
    def build(cls, ref: Reference, vehicle: VehicleParams, config: PlannerConfig) -> "PlannerTables":
        T = config.horizon_s
        t = config.dt_s * np.arange(1, config.n_steps + 1, dtype=np.float64)
        tau = t / T
        blend = np.stack(
            [
                10 * tau**3 - 15 * tau**4 + 6 * tau**5,
                (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T,
                (60 * tau - 180 * tau**2 + 120 * tau**3) / (T * T),
            ]
        )
        ds = ref.ds_m
        from scipy.ndimage import gaussian_filter1d  # here: importing scipy.ndimage costs every node 0.2 s at start-up

        def periodic_derivative(values: FloatArray) -> FloatArray:
            return (np.roll(values, -1) - np.roll(values, 1)) / (2.0 * ds)

        centre = gaussian_filter1d(0.5 * (ref.w_left_m - ref.w_right_m), config.centre_smoothing_m / ds, mode="wrap")
        dcentre = periodic_derivative(centre)
        columns = np.column_stack(
            [
                ref.kappa_1pm,
                periodic_derivative(ref.kappa_1pm),
                ref.w_left_m,
                ref.w_right_m,
                ref.v_ref_mps,
                centre,
                dcentre,
                periodic_derivative(dcentre),
            ]
        )
        table = np.vstack([columns, columns[:1]])
        return cls(
            t_s=t,
            basis4=power_basis(t, 4),
            basis5=power_basis(t, 5),
            blend=blend,
            table=table,
            table_step=np.diff(table, axis=0),
            length_m=float(ref.length_m),
            ds_m=float(ds),
            n_samples=ref.n,
            half_width_m=0.5 * vehicle.width_m + config.bound_margin_m,
            # Past T_e the basis stays at T_e: the quintic holds d(T_e) with d' = d'' = 0, its end conditions.
            basis5_evasive=power_basis(np.minimum(t, config.evasive_lateral_s), 5) if config.evasive_lateral_s > 0.0 else None,
        )

    def lookup(self, s_m: FloatArray) -> FloatArray:
        """Periodic linear interpolation of all COLUMNS at arc lengths s_m: shape s_m.shape + (8,)."""
        pos = np.mod(s_m, self.length_m) * (1.0 / self.ds_m)
        k = np.minimum(pos.astype(np.int64), self.n_samples - 1)
        u = (pos - k)[..., None]
        return self.table[k] + u * self.table_step[k]

    def lookup_grid(self, s_m: FloatArray) -> FloatArray:
        """``lookup`` of a (n_lon, n_t) grid of arc lengths in one compiled pass (the same arithmetic)."""
        return _lookup_grid(np.ascontiguousarray(s_m), self.table, self.table_step, self.length_m, 1.0 / self.ds_m, self.n_samples)


@njit(cache=True, nogil=True, error_model="numpy")
def _lookup_grid(s_m, table, table_step, length_m, inv_ds, n_samples):
    n_lon, n_t = s_m.shape
    n_col = table.shape[1]
    out = np.empty((n_lon, n_t, n_col))
    for j in range(n_lon):
        for t in range(n_t):
            pos = np.mod(s_m[j, t], length_m) * inv_ds
            k = min(int(pos), n_samples - 1)
            u = pos - k
            for c in range(n_col):
                out[j, t, c] = table[k, c] + u * table_step[k, c]
    return out


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def quintic_at(c0, c1, c2, c3, c4, c5, b0, b1, b2, t):
    """d, d', d'' of one quintic at sample t of the power basis rows b0, b1, b2 (6, n_t); the one expression of
    the lateral profiles, which the fused evaluation computes with too (so both give the same bits)."""
    value = c0 * b0[0, t] + c1 * b0[1, t] + c2 * b0[2, t] + c3 * b0[3, t] + c4 * b0[4, t] + c5 * b0[5, t]
    rate = c1 * b1[1, t] + c2 * b1[2, t] + c3 * b1[3, t] + c4 * b1[4, t] + c5 * b1[5, t]
    accel = c2 * b2[2, t] + c3 * b2[3, t] + c4 * b2[4, t] + c5 * b2[5, t]
    return value, rate, accel


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def track_relative_at(value, rate, accel, phi, dphi, ddphi, sh, sh_dot, sh_ddot):
    """Set 1's d, d', d'' from set 0's at one sample (module doc): the blended shift of the track centre added."""
    return value + phi * sh, rate + (dphi * sh + phi * sh_dot), accel + (ddphi * sh + 2.0 * dphi * sh_dot + phi * sh_ddot)


@njit(cache=True, nogil=True, error_model="numpy")
def _lateral_profiles(lat_c, basis5, blend, shift, shift_dot, shift_ddot, n_sets):
    """d, d', d'' (n_sets, n_lat, n_lon, n_t) of the quintics lat_c (n_lat, n_lon, 6) on the power basis, and of
    set 1 (the track-relative re-expression of the module doc) when n_sets is 2; one pass, no temporaries."""
    n_lat, n_lon, _ = lat_c.shape
    n_t = basis5.shape[2]
    d = np.empty((n_sets, n_lat, n_lon, n_t))
    d_dot = np.empty_like(d)
    d_ddot = np.empty_like(d)
    b0, b1, b2 = basis5[0], basis5[1], basis5[2]
    for i in range(n_lat):
        for j in range(n_lon):
            c0, c1, c2, c3, c4, c5 = lat_c[i, j, 0], lat_c[i, j, 1], lat_c[i, j, 2], lat_c[i, j, 3], lat_c[i, j, 4], lat_c[i, j, 5]
            for t in range(n_t):
                value, rate, accel = quintic_at(c0, c1, c2, c3, c4, c5, b0, b1, b2, t)
                d[0, i, j, t] = value
                d_dot[0, i, j, t] = rate
                d_ddot[0, i, j, t] = accel
                if n_sets == 2:
                    one = track_relative_at(value, rate, accel, blend[0, t], blend[1, t], blend[2, t], shift[j, t], shift_dot[j, t], shift_ddot[j, t])
                    d[1, i, j, t], d_dot[1, i, j, t], d_ddot[1, i, j, t] = one
    return d, d_dot, d_ddot


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def path_kinematics_at(sd, sdd, dd0, dd1, dd2, kr, dkr, inv_s_dot):
    """kappa, v, ax, tan theta, g of one time step (kinematics.frenet_kinematics' expressions in its order, so its
    bits), with inv_s_dot = 1 / max(s', min_s_dot); the one copy that the chosen row and the fused evaluation use."""
    g = max(1.0 - kr * dd0, MIN_G)
    d_s = dd1 * inv_s_dot
    d_ss = (dd2 - d_s * sdd) * (inv_s_dot * inv_s_dot)
    inv_g = 1.0 / g
    tan_theta = d_s * inv_g
    cos2 = 1.0 / (1.0 + tan_theta * tan_theta)
    kappa = ((d_ss + (dkr * dd0 + kr * d_s) * tan_theta) * cos2 * inv_g + kr) * np.sqrt(cos2) * inv_g
    sg = sd * g
    v = max(np.sqrt(sg * sg + dd1 * dd1), MIN_V_MPS)
    ax = (sg * (sdd * g - sd * (dkr * sd * dd0 + kr * dd1)) + dd1 * dd2) / v
    return kappa, v, ax, tan_theta, g


@njit(cache=True, nogil=True, error_model="numpy")
def _kinematics_row(s_dot, s_ddot, d, d_dot, d_ddot, kappa_ref, dkappa_ref, min_s_dot):
    """frenet_kinematics of one candidate (n_t,): rows kappa, v, ax, ay, tan theta, g of a (6, n_t) array. The
    chosen trajectory's kinematics in one call instead of some twenty numpy calls on 30 values each."""
    n_t = d.size
    out = np.empty((6, n_t))
    for t in range(n_t):
        inv_s_dot = 1.0 / max(s_dot[t], min_s_dot)
        kappa, v, ax, tan_theta, g = path_kinematics_at(s_dot[t], s_ddot[t], d[t], d_dot[t], d_ddot[t], kappa_ref[t], dkappa_ref[t], inv_s_dot)
        out[0, t] = kappa
        out[1, t] = v
        out[2, t] = ax
        out[3, t] = v * v * kappa
        out[4, t] = tan_theta
        out[5, t] = g
    return out


@dataclass(frozen=True)
class LateralSource:
    """What a pool's lateral profiles are computed from: the quintics' coefficients (n_lat, n_lon, 6), the power
    basis (3, 6, n_t), the blend phi, phi', phi'' (3, n_t), set 1's shift of the track centre and its two time
    derivatives (n_lon, n_t each) and n_sets. The fused evaluation reads these and never the (n_sets, n_lat,
    n_lon, n_t) arrays, which are only computed when something asks for them."""

    coefficients: FloatArray
    basis5: FloatArray
    blend: FloatArray
    shift: FloatArray
    shift_dot: FloatArray
    shift_ddot: FloatArray
    n_sets: int

    def profiles(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """d, d', d'' of every candidate (n_sets, n_lat, n_lon, n_t)."""
        return _lateral_profiles(self.coefficients, self.basis5, self.blend, self.shift, self.shift_dot, self.shift_ddot, self.n_sets)

    def row(self, pick: tuple[int | np.integer, int | np.integer, int | np.integer]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """d, d', d'' (n_t,) of the candidate (set, lat, lon), by the same arithmetic as ``profiles``."""
        k_set, k_lat, k_lon = (int(k) for k in pick)
        lon = slice(k_lon, k_lon + 1)
        one = _lateral_profiles(
            np.ascontiguousarray(self.coefficients[k_lat : k_lat + 1, lon]),
            self.basis5,
            self.blend,
            np.ascontiguousarray(self.shift[lon]),
            np.ascontiguousarray(self.shift_dot[lon]),
            np.ascontiguousarray(self.shift_ddot[lon]),
            self.n_sets,
        )
        d, d_dot, d_ddot = (values[k_set, 0, 0] for values in one)
        return d, d_dot, d_ddot


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the generation kernels on a tiny pool."""
    grid = np.zeros((1, 2))
    _lookup_grid(grid, np.zeros((2, 8)), np.zeros((1, 8)), 1.0, 1.0, 1)
    _lateral_profiles(np.zeros((1, 1, 6)), np.zeros((3, 6, 2)), np.zeros((3, 2)), grid, grid, grid, 2)
    row = np.ones(2)
    _kinematics_row(row, row, row, row, row, row, row, 0.5)
    _lateral_setup(np.ones((1, 2, 8)), grid, grid, _SETUP_COLUMNS, 0.5, np.array([0.0, 1.0]), np.zeros(4), np.ones(9))


@dataclass(frozen=True)
class Candidates:
    """A pool of candidate trajectories (layout in the module doc) and their path kinematics.

    The start state (t = 0) is s0_m, s_dot0_mps. Longitudinal (n_lon, n_t): s_m, s_dot_mps, s_ddot_mps2 and
    the reference at s: kappa_ref_1pm,
    w_left_m, w_right_m, v_ref_mps. Lateral (n_sets, n_lat, n_lon, n_t): d_m, d_dot_mps, d_ddot_mps2 and
    kin (PathKinematics of the same shape). end_speeds_mps (n_lon,), end_offsets_m (n_lat, n_lon).
    """

    t_s: FloatArray
    s_m: FloatArray
    s_dot_mps: FloatArray
    s_ddot_mps2: FloatArray
    kappa_ref_1pm: FloatArray
    w_left_m: FloatArray
    w_right_m: FloatArray
    v_ref_mps: FloatArray
    lateral: LateralSource | None  # None: the profiles were given (profiles)
    kin: PathKinematics | None  # None: not computed (the fused evaluation computes it on the fly)
    end_speeds_mps: FloatArray
    end_offsets_m: FloatArray
    s0_m: float = 0.0  # the start state's s (t = 0, not sampled) [m]
    s_dot0_mps: float = 0.0  # the start state's s_dot [m/s]
    dkappa_ref_1pm2: FloatArray | None = None  # d kappa_ref / ds at s (n_lon, n_t) [1/m^2]
    min_s_dot_mps: float | None = None  # the config's floor of s_dot in the kinematics [m/s]
    # d, d', d'' (n_sets, n_lat, n_lon, n_t): given, or computed from ``lateral`` when first read
    profiles: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def _profiles(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self.profiles is None:
            if self.lateral is None:
                raise ValueError("Candidates need their lateral profiles or the LateralSource to compute them")
            object.__setattr__(self, "profiles", self.lateral.profiles())
        assert self.profiles is not None
        return self.profiles

    @property
    def d_m(self) -> FloatArray:
        return self._profiles()[0]

    @property
    def d_dot_mps(self) -> FloatArray:
        return self._profiles()[1]

    @property
    def d_ddot_mps2(self) -> FloatArray:
        return self._profiles()[2]

    def lateral_of(self, pick: tuple[int | np.integer, int | np.integer, int | np.integer]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """d, d', d'' (n_t,) of one candidate, without computing the others' when they were not yet."""
        if self.profiles is None and self.lateral is not None:
            return self.lateral.row(pick)
        d, d_dot, d_ddot = self._profiles()
        return d[pick], d_dot[pick], d_ddot[pick]

    def computed_kin(self, user: str) -> PathKinematics:
        """kin, for ``user`` (a function that reads every candidate's kinematics); ValueError when it was not computed."""
        if self.kin is None:
            raise ValueError(f"{user} needs the candidates' kinematics (kin), which were not computed (fused evaluation)")
        return self.kin

    def kinematics_of(
        self, pick: tuple[int | np.integer, int | np.integer, int | np.integer], lateral: tuple[FloatArray, FloatArray, FloatArray] | None = None
    ) -> PathKinematics:
        """PathKinematics of one candidate (n_t,), from kin or computed for that row alone (from ``lateral``, its
        ``lateral_of(pick)``, where the caller has it)."""
        if self.kin is not None:
            return PathKinematics(*(getattr(self.kin, f.name)[pick] for f in fields(PathKinematics)))
        if self.dkappa_ref_1pm2 is None or self.min_s_dot_mps is None:
            raise ValueError("Candidates without kin need dkappa_ref_1pm2 and min_s_dot_mps to compute a candidate's kinematics")
        k_lon = pick[2]
        d, d_dot, d_ddot = (np.ascontiguousarray(values) for values in (lateral if lateral is not None else self.lateral_of(pick)))
        s_dot, s_ddot, kappa_ref, dkappa_ref = (
            np.ascontiguousarray(values[k_lon]) for values in (self.s_dot_mps, self.s_ddot_mps2, self.kappa_ref_1pm, self.dkappa_ref_1pm2)
        )
        rows = _kinematics_row(s_dot, s_ddot, d, d_dot, d_ddot, kappa_ref, dkappa_ref, float(self.min_s_dot_mps))
        return PathKinematics(*rows)

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """(n_sets, n_lat, n_lon)."""
        if self.profiles is None and self.lateral is not None:
            n_lat, n_lon = self.lateral.coefficients.shape[:2]
            return self.lateral.n_sets, n_lat, n_lon
        n_sets, n_lat, n_lon = self._profiles()[0].shape[:3]
        return n_sets, n_lat, n_lon

    @property
    def n_candidates(self) -> int:
        n_sets, n_lat, n_lon = self.grid_shape
        return n_sets * n_lat * n_lon

    def lon_index(self, index: int | NDArray[np.int64]) -> int | NDArray[np.int64]:
        """Longitudinal profile of candidate ``index``."""
        return index % self.grid_shape[2]

    def flat(self, values: FloatArray) -> FloatArray:
        """A longitudinal (n_lon, n_t) or lateral array as (n_candidates, n_t)."""
        n_t = self.t_s.size
        return np.broadcast_to(values, self.grid_shape + (n_t,)).reshape(-1, n_t)


def end_speeds(state: FrenetState, v_rl_mps: float, vehicle: VehicleParams, config: PlannerConfig, p_vel: float = 1.0) -> FloatArray:
    """Sampled end speeds [m/s] (n_end_speeds,): linspace(v_min, v_hi, n - 1) plus min(p_vel v_rl, v_max)."""
    v_hi = min(config.end_speed_scale * max(state.s_dot_mps, v_rl_mps), vehicle.v_max_mps)
    v_hi = max(v_hi, config.end_speed_min_mps)
    speeds = np.empty(config.n_end_speeds)
    _even_spread(config.end_speed_min_mps, v_hi, speeds[:-1])
    speeds[-1] = min(p_vel * v_rl_mps, vehicle.v_max_mps)
    return speeds


def _even_spread(start: float, stop: float, out: FloatArray) -> None:
    """np.linspace(start, stop, out.size) of two floats into ``out``, its arithmetic (k * step + start, the last
    value stop; k * delta / div where the step is 0), so the same bits, without its ~10 us of argument handling."""
    num = out.size
    div = num - 1
    delta = float(stop) - float(start)
    out[:] = np.arange(num, dtype=np.float64)
    if div > 0:
        step = delta / div
        if step == 0.0:
            out /= div
            out *= delta
        else:
            out *= step
    else:
        out *= delta
    out += start
    if num > 1:
        out[-1] = stop


@lru_cache(maxsize=16)
def _fractions(n: int) -> FloatArray:
    """np.linspace(0, 1, n) as a read-only column (n, 1), made once per n."""
    fraction = np.linspace(0.0, 1.0, n)[:, None]
    fraction.setflags(write=False)
    return fraction


@lru_cache(maxsize=16)
def _kernel_fractions(n: int) -> FloatArray:
    """np.linspace(0, 1, n) as a writable C array, made once per n, for _lateral_setup: a read-only one (``_fractions``'
    column) is another type to numba, compiled again at the first cycle. Read, never written."""
    return np.linspace(0.0, 1.0, n)


def end_offsets(w_left_m: FloatArray, w_right_m: FloatArray, half_width_m: float, n_offsets: int) -> FloatArray:
    """Sampled end offsets [m] (n_offsets, n): evenly between -w_r + h and w_l - h, plus 0 (the race line).

    Where the shrunk corridor is empty (w_l + w_r < 2 h) the spread collapses to its middle. The numpy
    formulation: a pool takes its offsets from ``lateral_setup``, the same bits.
    """
    low = -np.asarray(w_right_m) + half_width_m
    high = np.asarray(w_left_m) - half_width_m
    middle = 0.5 * (low + high)
    low, high = np.minimum(low, middle), np.maximum(high, middle)
    offsets = np.empty((n_offsets, low.size))
    np.add(low[None, :], _fractions(n_offsets - 1) * (high - low)[None, :], out=offsets[:-1])
    offsets[-1] = 0.0
    return offsets


@njit(cache=True, nogil=True, error_model="numpy")
def _lateral_setup(ref_at, s_dot, s_ddot, columns, half_width, fraction, start, scalars):
    """end_offsets, quintic_coefficients and set 1's shift (_pool's numpy formulation) in one pass, the same
    arithmetic in its order: offsets (n_offsets, n_lon), lat_c (n_offsets, n_lon, 6), shift, shift_dot,
    shift_ddot (n_lon, n_t). ref_at: lookup_grid's (n_lon, n_t, 8); columns: w_left, w_right, centre, dcentre,
    ddcentre's indices; fraction: np.linspace(0, 1, n_offsets - 1); start: d0, d0', d0''/2 and the quintics' e0
    offset d0 + d0' T + d0'' T^2 / 2; scalars: the terms of c3, c4, c5 that do not depend on the end offset
    (4 T e1, T^2 e2 / 2, T^3; 7 T e1, T^2 e2, T^4; 3 T e1, T^2 e2 / 2, T^5), computed by the caller as numpy
    computes them from Python floats."""
    n_lon, n_t, _ = ref_at.shape
    n_offsets = fraction.size + 1
    i_left, i_right, i_centre, i_dcentre, i_ddcentre = columns[0], columns[1], columns[2], columns[3], columns[4]
    offsets = np.empty((n_offsets, n_lon))
    for j in range(n_lon):
        low = -ref_at[j, n_t - 1, i_right] + half_width
        high = ref_at[j, n_t - 1, i_left] - half_width
        middle = 0.5 * (low + high)
        low = low if low < middle else middle  # np.minimum / np.maximum of finite values (the second on a tie)
        high = high if high > middle else middle
        span = high - low
        for k in range(n_offsets - 1):
            offsets[k, j] = low + fraction[k] * span
        offsets[n_offsets - 1, j] = 0.0
    d0, v0, half_a0, base = start[0], start[1], start[2], start[3]
    a3, b3, t3, a4, b4, t4, a5, b5, t5 = scalars[0], scalars[1], scalars[2], scalars[3], scalars[4], scalars[5], scalars[6], scalars[7], scalars[8]
    lat_c = np.empty((n_offsets, n_lon, 6))
    for k in range(n_offsets):
        for j in range(n_lon):
            e0 = offsets[k, j] - base
            lat_c[k, j, 0] = d0
            lat_c[k, j, 1] = v0
            lat_c[k, j, 2] = half_a0
            lat_c[k, j, 3] = (10.0 * e0 - a3 + b3) / t3
            lat_c[k, j, 4] = (-15.0 * e0 + a4 - b4) / t4
            lat_c[k, j, 5] = (6.0 * e0 - a5 + b5) / t5
    shift = np.empty((n_lon, n_t))
    shift_dot = np.empty((n_lon, n_t))
    shift_ddot = np.empty((n_lon, n_t))
    for j in range(n_lon):
        end = ref_at[j, n_t - 1, i_centre]
        for t in range(n_t):
            dcentre, sd = ref_at[j, t, i_dcentre], s_dot[j, t]
            shift[j, t] = ref_at[j, t, i_centre] - end
            shift_dot[j, t] = dcentre * sd
            shift_ddot[j, t] = ref_at[j, t, i_ddcentre] * sd * sd + dcentre * s_ddot[j, t]
    return offsets, lat_c, shift, shift_dot, shift_ddot


_SETUP_COLUMNS = np.array([_COL[name] for name in ("w_left", "w_right", "centre", "dcentre", "ddcentre")], dtype=np.int64)


def lateral_setup(
    ref_at: FloatArray, s_dot: FloatArray, s_ddot: FloatArray, half_width_m: float, n_offsets: int, state: FrenetState, lateral_T: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(offsets, lat_c, shift, shift_dot, shift_ddot) of a pool, by the compiled ``_lateral_setup``: the same bits as
    end_offsets(...), quintic_coefficients(...) and the shift's numpy expressions (test_planner_core)."""
    if not lateral_T > 0:
        raise ValueError(f"horizon_s must be > 0, got {lateral_T}")
    T = float(lateral_T)
    d0, v0, a0 = float(state.d_m), float(state.d_dot_mps), float(state.d_ddot_mps2)
    e1, e2 = -(v0 + a0 * T), -a0
    start = np.array([d0, v0, 0.5 * a0, d0 + v0 * T + 0.5 * a0 * T * T])
    scalars = np.array([4.0 * T * e1, 0.5 * T * T * e2, T**3, 7.0 * T * e1, T * T * e2, T**4, 3.0 * T * e1, 0.5 * T * T * e2, T**5])
    fraction = _kernel_fractions(n_offsets - 1)
    return _lateral_setup(ref_at, np.ascontiguousarray(s_dot), np.ascontiguousarray(s_ddot), _SETUP_COLUMNS, half_width_m, fraction, start, scalars)


def generate_candidates(
    tables: PlannerTables, vehicle: VehicleParams, config: PlannerConfig, state: FrenetState, p_vel: float = 1.0, kinematics: bool = True
) -> Candidates:
    """All candidates from ``state``: quartic s(t) x quintic d(t) (x 2 sets), with their path kinematics.

    Inputs: precomputed tables, vehicle (v_max), config (sampling), the ego Frenet state and p_vel (scales
    the race line's speed used as one end speed). Output: Candidates with n_candidates = n_sets x
    n_end_offsets x n_end_speeds, sampled at t = dt..T. Equations: polynomials.py, kinematics.py.
    ``kinematics`` False leaves ``kin`` None (the fused evaluation computes it in its own pass).
    """
    T = config.horizon_s
    s0 = float(np.mod(state.s_m, tables.length_m))
    v_rl0 = float(tables.lookup(np.array(s0))[_COL["v_ref"]])
    speeds = end_speeds(state, v_rl0, vehicle, config, p_vel)
    lon_c = quartic_coefficients(s0, state.s_dot_mps, state.s_ddot_mps2, speeds, T)
    s, s_dot, s_ddot = lon_c @ tables.basis4[0], lon_c @ tables.basis4[1], lon_c @ tables.basis4[2]
    return _pool(tables, config, state, s0, (s, s_dot, s_ddot), speeds, (T, tables.basis5, config.n_sets), kinematics)


def _pool(
    tables: PlannerTables,
    config: PlannerConfig,
    state: FrenetState,
    s0: float,
    longitudinal: tuple[FloatArray, FloatArray, FloatArray],
    speeds: FloatArray,
    lateral_timing: tuple[float, FloatArray, int],
    kinematics: bool,
) -> Candidates:
    """The pool of the longitudinal profiles (s, s_dot, s_ddot (n_lon, n_t)) and the quintics to the end offsets
    at their ends, reached at T_lat on ``basis5`` (lateral_timing = (T_lat, basis5, n_sets))."""
    s, s_dot, s_ddot = longitudinal
    lateral_T, basis5, n_sets = lateral_timing
    ref_at = tables.lookup_grid(s)
    kappa_ref = ref_at[..., _COL["kappa"]]
    w_left, w_right = ref_at[..., _COL["w_left"]], ref_at[..., _COL["w_right"]]
    # The end offsets, the quintics to them, and set 1's shift from the track centre (c(s(t)) - c(s_end) and its
    # first two time derivatives), compiled (lateral_setup).
    offsets, lat_c, shift, shift_dot, shift_ddot = lateral_setup(ref_at, s_dot, s_ddot, tables.half_width_m, config.n_end_offsets, state, lateral_T)
    lateral = LateralSource(lat_c, basis5, tables.blend, shift, shift_dot, shift_ddot, n_sets)
    dkappa = ref_at[..., _COL["dkappa"]]
    kin, profiles = None, None
    if kinematics:  # every candidate's arrays (the numpy path, inspection); the fused path reads ``lateral``
        profiles = lateral.profiles()
        kin = frenet_kinematics(s_dot, s_ddot, *profiles, kappa_ref, dkappa, config.min_s_dot_mps)
    return Candidates(
        t_s=tables.t_s,
        s_m=s,
        s_dot_mps=s_dot,
        s_ddot_mps2=s_ddot,
        kappa_ref_1pm=kappa_ref,
        w_left_m=w_left,
        w_right_m=w_right,
        v_ref_mps=ref_at[..., _COL["v_ref"]],
        lateral=lateral,
        kin=kin,
        end_speeds_mps=speeds,
        end_offsets_m=offsets,
        s0_m=s0,
        s_dot0_mps=float(state.s_dot_mps),
        dkappa_ref_1pm2=dkappa,
        min_s_dot_mps=config.min_s_dot_mps,
        profiles=profiles,
    )


# The braking pool: how fast the brake builds up from the current acceleration, and the shares of
# config.evasive_brake_decel_mps2 it brakes at. A car in a bend has less to brake with than on a straight (at
# 66 m/s in Monza's Curva Grande the gg check allows about 9 of 17 m/s^2), and the check keeps only the levels
# the bend allows: with half and all alone, the hardest braking left was often half, too little to stop behind
# the car ahead (docs/evaluation.md, "Start collisions, measured again").
BRAKE_JERK_MPS3 = 100.0
BRAKE_LEVELS = (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def braking_profiles(
    t_s: FloatArray, s0_m: float, v0_mps: float, a0_mps2: float, decel_mps2: FloatArray, hold_mps: FloatArray, jerk_mps3: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """s, s_dot, s_ddot (n, n_t) at t_s of profiles that brake at once: the acceleration falls at ``jerk_mps3``
    from a0 to -decel[k], stays there until the speed is hold[k] (or what the fall alone left, when less),
    then the speed is held. A quartic that ends its braking at the horizon sheds only 45 % of its speed change
    in the first 1.4 s, where the median start contact of the ego into a car ahead comes."""
    t = np.asarray(t_s, dtype=np.float64)[None, :]
    b = np.asarray(decel_mps2, dtype=np.float64)[:, None]
    t1 = np.maximum(a0_mps2 + b, 0.0) / jerk_mps3  # end of the fall to -b
    v1 = v0_mps + a0_mps2 * t1 - 0.5 * jerk_mps3 * t1 * t1
    s1 = s0_m + v0_mps * t1 + 0.5 * a0_mps2 * t1 * t1 - jerk_mps3 * t1**3 / 6.0
    hold = np.maximum(np.minimum(np.asarray(hold_mps, dtype=np.float64)[:, None], v1), 0.0)
    t2 = t1 + (v1 - hold) / b  # the held speed reached
    s2 = s1 + v1 * (t2 - t1) - 0.5 * b * (t2 - t1) ** 2
    falling, braking = t < t1, t < t2
    tb, th = t - t1, t - t2
    s = np.where(
        falling,
        s0_m + v0_mps * t + 0.5 * a0_mps2 * t * t - jerk_mps3 * t**3 / 6.0,
        np.where(braking, s1 + v1 * tb - 0.5 * b * tb * tb, s2 + hold * th),
    )
    shape = np.broadcast_shapes(b.shape, t.shape)
    s_dot = np.where(falling, v0_mps + a0_mps2 * t - 0.5 * jerk_mps3 * t * t, np.where(braking, v1 - b * tb, np.broadcast_to(hold, shape)))
    s_ddot = np.where(falling, a0_mps2 - jerk_mps3 * t, np.where(braking, np.broadcast_to(-b, shape), np.zeros(shape)))
    return s, s_dot, s_ddot


def braking_candidates(tables: PlannerTables, config: PlannerConfig, state: FrenetState, main: Candidates) -> Candidates | None:
    """The braking pool of ``main`` (a pool ``generate_candidates`` made from ``state``): ``braking_profiles`` at
    each of BRAKE_LEVELS of config.evasive_brake_decel_mps2 to each of main's end speeds below the current
    speed, each with the quintics to the end offsets at its end, reached at config.evasive_lateral_s (the
    horizon when that is 0), in the race-line-relative set. None when no end speed is below the current speed."""
    if config.evasive_brake_decel_mps2 <= 0.0:
        raise ValueError("the braking pool needs config.evasive_brake_decel_mps2 > 0")
    holds = main.end_speeds_mps[main.end_speeds_mps < state.s_dot_mps]
    if holds.size == 0:
        return None
    levels = np.repeat(np.asarray(BRAKE_LEVELS) * config.evasive_brake_decel_mps2, holds.size)
    speeds = np.tile(holds, len(BRAKE_LEVELS))  # level-major: profile k brakes at levels[k] to speeds[k]
    longitudinal = braking_profiles(tables.t_s, main.s0_m, state.s_dot_mps, state.s_ddot_mps2, levels, speeds, BRAKE_JERK_MPS3)
    if tables.basis5_evasive is not None:
        timing = (config.evasive_lateral_s, tables.basis5_evasive, 1)
    else:
        timing = (config.horizon_s, tables.basis5, 1)
    return _pool(tables, config, state, main.s0_m, longitudinal, speeds, timing, main.kin is not None)


def evasive_candidates(tables: PlannerTables, config: PlannerConfig, state: FrenetState, main: Candidates) -> Candidates:
    """The evasive pool of ``main`` (a pool ``generate_candidates`` made from ``state``): its longitudinal profiles
    and end offsets, in one race-line-relative set whose quintics reach those offsets at T_e =
    config.evasive_lateral_s and hold them to T. Kinematics are computed when ``main`` has them."""
    if tables.basis5_evasive is None or main.lateral is None:
        raise ValueError("the evasive pool needs config.evasive_lateral_s > 0 and a pool from generate_candidates")
    lat_c = quintic_coefficients(state.d_m, state.d_dot_mps, state.d_ddot_mps2, main.end_offsets_m, config.evasive_lateral_s)
    lateral = replace(main.lateral, coefficients=lat_c, basis5=tables.basis5_evasive, n_sets=1)
    kin, profiles = None, None
    if main.kin is not None:
        assert main.dkappa_ref_1pm2 is not None
        profiles = lateral.profiles()
        kin = frenet_kinematics(main.s_dot_mps, main.s_ddot_mps2, *profiles, main.kappa_ref_1pm, main.dkappa_ref_1pm2, config.min_s_dot_mps)
    return replace(main, lateral=lateral, kin=kin, profiles=profiles)


def braking_candidate(tables: PlannerTables, config: PlannerConfig, state: FrenetState) -> Candidates:
    """One trajectory that brakes at ``config.braking_decel_mps2`` to a stop and holds the current offset.

    s_ddot = -b until s_dot = 0 (then the car stands), so the start acceleration is not matched; d(t) is the
    quintic from the current lateral state to d0 clipped into the shrunk bounds at s0. Layout as Candidates
    with n_sets = n_lat = n_lon = 1.
    """
    t = tables.t_s
    b = config.braking_decel_mps2
    v0 = state.s_dot_mps
    t_stop = v0 / b
    moving = t < t_stop
    s0 = float(np.mod(state.s_m, tables.length_m))
    s = np.where(moving, s0 + v0 * t - 0.5 * b * t * t, s0 + 0.5 * v0 * t_stop)[None, :]
    s_dot = np.where(moving, v0 - b * t, 0.0)[None, :]
    s_ddot = np.where(moving, -b, 0.0)[None, :]
    ref_at = tables.lookup(s)
    here = tables.lookup(np.array(s0))
    hold = float(np.clip(state.d_m, -here[_COL["w_right"]] + tables.half_width_m, here[_COL["w_left"]] - tables.half_width_m))
    lat_c = quintic_coefficients(state.d_m, state.d_dot_mps, state.d_ddot_mps2, np.array([[hold]]), config.horizon_s)
    # lat_c (1, 1, 6) @ basis (6, n_t) -> (1, 1, n_t); one more leading axis gives (n_sets, n_lat, n_lon, n_t).
    d, d_dot, d_ddot = [(lat_c @ tables.basis5[r])[None] for r in range(3)]
    kappa_ref = ref_at[..., _COL["kappa"]]
    kin = frenet_kinematics(s_dot, s_ddot, d, d_dot, d_ddot, kappa_ref, ref_at[..., _COL["dkappa"]], config.min_s_dot_mps)
    return Candidates(
        t_s=t,
        s_m=s,
        s_dot_mps=s_dot,
        s_ddot_mps2=s_ddot,
        kappa_ref_1pm=kappa_ref,
        w_left_m=ref_at[..., _COL["w_left"]],
        w_right_m=ref_at[..., _COL["w_right"]],
        v_ref_mps=ref_at[..., _COL["v_ref"]],
        lateral=None,
        profiles=(d, d_dot, d_ddot),
        kin=kin,
        end_speeds_mps=np.array([0.0]),
        end_offsets_m=np.array([[hold]]),
        s0_m=s0,
        s_dot0_mps=float(v0),
    )
