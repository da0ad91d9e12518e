"""Strategy vector theta and the interaction-aware reference path (IRP) built from it (paper, section III-C).

theta = (p_vel, p_amp, p_decay, p_block), each in its Table I range (THETA_LOW, THETA_HIGH). For every
relevant opponent i (Frenet position s_i [m], d_i [m], speed v_i [m/s]) the ego's lateral reference is shifted
off the race line (d = 0, positive left):

    G_i(s)    = exp(-p_decay * ((s - s_i) / L_s)^2)                         (L_s = decay_length_m)
    d_bl,i(s) = I_block,i * d_i * (1 - exp(-p_block * dv_i)) * G_i(s)       dv_i = v_i - v_ego
    d_ot,i(s) = I_ot,i * sigma_i * p_amp * w_side,i(s) * G_i(s)
    d_raw(s)  = sum_i (d_ot,i(s) + d_bl,i(s))
    d_IRP(s)  = clip(d_raw(s), -(w_r(s) - m), w_l(s) - m)                   (m = clip_margin_m)

* I_block,i = 1 when the opponent is behind and approaching: 0 < s_ego - s_i <= block_range_m and dv_i > 0.
* I_ot,i = 1 when the opponent is ahead: 0 < s_i - s_ego <= overtake_range_m (at equal s neither is active).
  With H = ``pass_hold_gap_m`` > 0 a pass lasts until the overtaken car is H behind: I_ot,i = 1 for
  -H < s_i - s_ego <= overtake_range_m, and I_block,i needs s_ego - s_i > H (a car beside the ego is passed,
  never blocked towards). Level noses are not the end of a pass: a car length later the two still overlap.
* sigma_i = sign(d_ego - d_i), the side the ego already is on relative to the opponent, when
  |d_ego - d_i| >= side_deadband_m; otherwise the side with more room beside the opponent at s_i
  (left if w_l(s_i) - d_i >= w_r(s_i) + d_i). w_side,i(s) is w_l(s) for sigma_i = +1, w_r(s) for -1, so
  p_amp is the fraction of the half-width on the passing side (p_amp >= 1 reaches the clipped bound).
* Gaps are wrapped to [-L/2, L/2) (L the lap length) and s_i is moved to the lap copy nearest the ego.
* L_s = 10 m by default, so p_decay in [0.01, 0.5] gives a Gaussian with sigma = L_s / sqrt(2 p_decay) of
  10 m to 71 m; decay_length_m = 1 is the paper's formula read literally with s in metres (sigma 1-7 m,
  shorter than a car). p_decay keeps its Table I range; its unit is 1 / L_s^2.
* m = half the car width + 0.2 m = 1.15 m by default (0 clips to the track edges, as the paper writes);
  where the track is narrower than 2 m the bound is 0 (the race line).

The IRP is sampled from the ego's s to s + horizon_m every spacing_m (s may exceed the lap length). With no
opponent in range it is the race line (d = 0). No I/O, no clock; the arithmetic is one compiled
call (game.irp_kernel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.planning.types import IRP
from hybrid_planner_ros.settings import check_fields, load_section, setting
from hybrid_planner_ros.laps import wrap_gap  # noqa: F401 - exported by the game package (game.__init__)
from hybrid_planner_ros.track import Reference

FloatArray = NDArray[np.float64]

THETA_NAMES: tuple[str, ...] = ("p_vel", "p_amp", "p_decay", "p_block")
THETA_LOW: FloatArray = np.array([0.85, 0.1, 0.01, 0.0])
THETA_HIGH: FloatArray = np.array([1.1, 1.2, 0.5, 1.0])
THETA_RANGE: FloatArray = THETA_HIGH - THETA_LOW
for _array in (THETA_LOW, THETA_HIGH, THETA_RANGE):
    _array.setflags(write=False)

# Slack on the range check of Theta, for values that went through float32 or a round trip through [0, 1].
_RANGE_SLACK = 1e-6
_LOW, _HIGH = tuple(THETA_LOW.tolist()), tuple(THETA_HIGH.tolist())


def _number(owner: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(f"{owner}.{name} must be finite, got {value}") from None
    if not math.isfinite(number):  # math's: numpy's isfinite costs a microsecond per call on a Python float
        raise ValueError(f"{owner}.{name} must be finite, got {value}")
    return number


@dataclass(frozen=True)
class Theta:
    """One agent's strategy parameters, each within its Table I range (ValueError otherwise).

    p_vel [-]: scale of the race line's target speed, [0.85, 1.1]; p_amp [-]: overtaking amplitude as a
    fraction of the half-width on the passing side, [0.1, 1.2]; p_decay [1/L_s^2]: spatial decay of a
    shift, [0.01, 0.5]; p_block [s/m]: blocking aggressiveness per m/s of closing speed, [0, 1].
    """

    p_vel: float
    p_amp: float
    p_decay: float
    p_block: float

    def __post_init__(self) -> None:
        for name, low, high in zip(THETA_NAMES, _LOW, _HIGH):
            value = _number("Theta", name, getattr(self, name))
            if not low - _RANGE_SLACK <= value <= high + _RANGE_SLACK:
                raise ValueError(f"Theta.{name} must be in [{low}, {high}], got {value}")
            object.__setattr__(self, name, min(max(value, low), high))

    def as_array(self) -> FloatArray:
        """(4,) array in THETA_NAMES order."""
        return np.array([self.p_vel, self.p_amp, self.p_decay, self.p_block])

    def normalised(self) -> FloatArray:
        """(4,) array u in [0, 1]^4 with theta = THETA_LOW + u * (THETA_HIGH - THETA_LOW)."""
        return (self.as_array() - THETA_LOW) / THETA_RANGE

    @classmethod
    def of_clipped(cls, values: Sequence[float]) -> "Theta":
        """A Theta of four Python floats already clipped onto the ranges (the ascent's result), without the checks:
        they would change nothing."""
        theta = object.__new__(cls)
        for name, value in zip(THETA_NAMES, values):
            object.__setattr__(theta, name, value)
        return theta

    @classmethod
    def from_array(cls, values: Sequence[float] | FloatArray, clip: bool = False) -> "Theta":
        """Theta from 4 values in THETA_NAMES order; ``clip`` projects them onto the ranges first."""
        array = np.asarray(values, dtype=np.float64)
        if array.shape != (4,):
            raise ValueError(f"theta needs 4 values {THETA_NAMES}, got shape {array.shape}")
        if clip:
            array = np.clip(array, THETA_LOW, THETA_HIGH)
        return cls(*(float(v) for v in array))

    @classmethod
    def from_normalised(cls, u: Sequence[float] | FloatArray) -> "Theta":
        """Theta from u in [0, 1]^4 (clipped onto the cube): theta = THETA_LOW + u * THETA_RANGE."""
        array = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
        if array.shape != (4,):
            raise ValueError(f"normalised theta needs 4 values, got shape {array.shape}")
        return cls.from_array(THETA_LOW + array * THETA_RANGE, clip=True)

    @classmethod
    def middle(cls) -> "Theta":
        """The centre of the ranges (u = 0.5 everywhere), a neutral start for the ascent."""
        return cls.from_normalised(np.full(4, 0.5))


@dataclass(frozen=True)
class AgentState:
    """An agent in the race-line Frenet frame: s [m] (any lap), d [m] left of the race line, speed v [m/s]
    (>= 0) and heading error [rad] relative to the race line's heading (positive: turned left)."""

    s_m: float
    d_m: float
    v_mps: float
    heading_err_rad: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _number("AgentState", f.name, getattr(self, f.name)))
        if self.v_mps < 0.0:
            raise ValueError(f"AgentState.v_mps must be >= 0, got {self.v_mps}")


@dataclass(frozen=True)
class IRPConfig:
    """Settings of the IRP construction (module doc); values in config/irp_inference.yaml (``irp``)."""

    horizon_m: float = setting("length of the IRP ahead of the car", "m", 1.0, 2000.0)
    spacing_m: float = setting("spacing of the IRP samples along s", "m", 0.1, 50.0)
    block_range_m: float = setting("a car behind within this gap can be blocked", "m", 0.0, 1000.0)
    overtake_range_m: float = setting("a car ahead within this gap is overtaken", "m", 0.0, 1000.0)
    decay_length_m: float = setting("L_s: length unit of p_decay in the shift's Gaussian", "m", 0.1, 1000.0)
    clip_margin_m: float = setting("the IRP stays this far inside the track edges", "m", 0.0, 10.0)
    side_deadband_m: float = setting("lateral offsets closer than this pass on the roomier side", "m", 0.0, 10.0)
    block_overlap_gap_m: float = setting("G: no blocking shift while the car behind is within G along s, full at 2 G; 0 = off", "m", 0.0, 100.0)
    pass_clearance_m: float = setting("C: a passing shift keeps at least C beside the opponent's offset; 0 = off", "m", 0.0, 20.0)
    pass_hold_gap_m: float = setting(
        "H: a pass lasts until the overtaken car is H behind the ego along s; 0 = off (ends at level noses)", "m", 0.0, 100.0
    )

    def __post_init__(self) -> None:
        check_fields(self, "IRPConfig")
        if self.spacing_m > self.horizon_m:
            raise ValueError(f"IRPConfig.spacing_m ({self.spacing_m}) must not exceed horizon_m ({self.horizon_m})")


def warm_up() -> None:
    """Compile or load the IRP's kernel now (numba's disk cache), not in the first build_irp."""
    from hybrid_planner_ros.game import irp_kernel

    irp_kernel.warm_up()


def load_irp_config(path=None) -> IRPConfig:
    """IRPConfig from config/irp_inference.yaml (``irp``), ``path``'s keys laid over it."""
    return load_section(IRPConfig, "irp_inference", "irp", path)


@dataclass(frozen=True)
class IRPPath:
    """The IRP for the planner and its poses for a nav_msgs/Path: arrays of shape (n,).

    irp: IRP(s_m, d_m) in the race-line Frenet frame; x_m, y_m [m] and yaw_rad [rad] in the map frame, yaw
    = heading(s) + atan2(d'(s), 1 - kappa(s) d(s)); d_raw_m: the shift before clipping.
    """

    irp: IRP
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    d_raw_m: FloatArray


def lateral_shift(
    ref: Reference,
    s_grid_m: FloatArray,
    ego: AgentState,
    opponents: Sequence[AgentState],
    theta: Theta,
    config: IRPConfig | None = None,
) -> tuple[FloatArray, FloatArray]:
    """d_raw(s) and d_IRP(s) [m] on ``s_grid_m`` (module doc equations), one term per opponent summed.

    s_grid_m: (n,) arc lengths on the ego's lap copy (s_ego .. s_ego + horizon), increasing; opponents: 0 or more.
    Returns (d_raw, d_irp), both (n,).
    """
    config = config if config is not None else load_irp_config()
    d_raw, d_irp, _, _, _ = _irp_path(ref, np.asarray(s_grid_m, dtype=np.float64), ego, opponents, theta, config)
    return d_raw, d_irp


# The reference's arrays game.irp_kernel.irp_path reads, in its order.
_KERNEL_TABLES = ("x_m", "y_m", "_nx", "_ny", "_seg_dx", "_seg_dy", "_seg_dnx", "_seg_dny", "kappa_1pm", "w_left_m", "w_right_m")


def _irp_path(
    ref: Reference, s_grid: FloatArray, ego: AgentState, opponents: Sequence[AgentState], theta: Theta, config: IRPConfig
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(d_raw, d_irp, x, y, yaw) on ``s_grid`` by the compiled kernel (game.irp_kernel)."""
    from hybrid_planner_ros.game import irp_kernel  # here: importing the game package never loads numba

    if s_grid.ndim != 1 or s_grid.size < 2 or not np.isfinite(s_grid).all():
        raise ValueError(f"the IRP's grid must be 1-D, finite, with at least 2 arc lengths, got shape {s_grid.shape}")
    opp = np.array([[o.s_m, o.d_m, o.v_mps] for o in opponents], dtype=np.float64).reshape(-1, 3).T.copy()
    values = {
        "ego_s": ego.s_m,
        "ego_d": ego.d_m,
        "ego_v": ego.v_mps,
        "p_amp": theta.p_amp,
        "p_decay": theta.p_decay,
        "p_block": theta.p_block,
        "block_range": config.block_range_m,
        "overtake_range": config.overtake_range_m,
        "decay_length": config.decay_length_m,
        "clip_margin": config.clip_margin_m,
        "side_deadband": config.side_deadband_m,
        "block_overlap_gap": config.block_overlap_gap_m,
        "pass_clearance": config.pass_clearance_m,
        "pass_hold_gap": config.pass_hold_gap_m,
        "length": ref.length_m,
        "ds": ref.ds_m,
    }
    scalars = np.array([values[name] for name in irp_kernel.SCALARS])
    grid = s_grid if s_grid.flags.c_contiguous and s_grid.flags.writeable else s_grid.copy()
    return irp_kernel.irp_path(grid, opp[0], opp[1], opp[2], scalars, ref.kernel_tables(_KERNEL_TABLES))


def clip_bounds(ref: Reference, s_m: FloatArray, margin_m: float) -> tuple[FloatArray, FloatArray]:
    """Lower and upper clip bounds [m] at ``s_m``: -(w_r - margin) and w_l - margin, never past 0."""
    return _bounds(ref.interp(ref.w_left_m, s_m), ref.interp(ref.w_right_m, s_m), margin_m)


def _bounds(w_left: FloatArray, w_right: FloatArray, margin_m: float) -> tuple[FloatArray, FloatArray]:
    return np.minimum(-w_right + margin_m, 0.0), np.maximum(w_left - margin_m, 0.0)


def irp_grid(ego_s_m: float, config: IRPConfig | None = None) -> FloatArray:
    """Arc lengths s_ego + k * spacing, k = 0 .. floor(horizon / spacing) [m]."""
    config = config if config is not None else load_irp_config()
    n = int(np.floor(config.horizon_m / config.spacing_m + 1e-9)) + 1
    return ego_s_m + config.spacing_m * np.arange(n, dtype=np.float64)


def build_irp(
    ref: Reference,
    ego: AgentState,
    opponents: Sequence[AgentState],
    theta: Theta,
    config: IRPConfig | None = None,
) -> IRPPath:
    """The IRP over the planning horizon for the ego's theta and its map-frame poses.

    ref: the race-line reference; ego, opponents: current Frenet states (any lap; opponents may be empty);
    theta: the ego's strategy. Returns an IRPPath (irp: IRP with s from s_ego to s_ego + horizon_m every
    spacing_m, d = d_IRP(s); x, y, yaw for a nav_msgs/Path; d_raw before clipping).
    """
    if not isinstance(theta, Theta):
        raise ValueError(f"theta must be a Theta, got {type(theta).__name__}")
    config = config if config is not None else load_irp_config()
    s_grid = irp_grid(ego.s_m, config)
    d_raw, d_irp, x, y, yaw = _irp_path(ref, s_grid, ego, opponents, theta, config)
    return IRPPath(IRP(s_grid, d_irp), x, y, yaw, d_raw)
