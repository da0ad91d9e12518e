"""Planner settings: the frozen PlannerConfig, read from the ``planner`` section of config/sampling_planner.yaml.

That file is the one place a planner default is written (hybrid_planner_ros.settings); the fields below
carry each setting's meaning, unit and allowed range, which the sampling_planner node turns into its
parameter descriptors (``planner.<field>``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.settings import build, check_fields, load_section, setting, values_of

PLANNER_NODE = "sampling_planner"
PLANNER_SECTION = "planner"


class GGShape(str, Enum):
    """Shape of the combined-acceleration (gg) limit used by the acceleration check."""

    ELLIPSE = "ellipse"  # (ax/ax_lim)^2 + (ay/ay_lim)^2 <= 1, the shape the race line's speed profile uses
    DIAMOND = "diamond"  # |ax|/ax_lim + |ay|/ay_lim <= 1, the baseline's under-approximation


@dataclass(frozen=True)
class PlannerConfig:
    """Sampling, feasibility and cost settings of the Frenet sampling planner (units in the names)."""

    # -- sampling -------------------------------------------------------------------------------------
    horizon_s: float = setting("end time T of every polynomial; samples at t = dt .. T", "s", 0.5, 10.0)
    n_steps: int = setting("samples per trajectory (dt = horizon_s / n_steps)", "", 2, 200)
    n_end_offsets: int = setting("lateral end offsets per set (n - 1 spread over the track, plus d = 0)", "", 2, 101)
    n_end_speeds: int = setting("longitudinal end speeds (n - 1 from linspace, plus p_vel * v_raceline)", "", 2, 201)
    end_speed_min_mps: float = setting("lowest sampled end speed", "m/s", 0.01, 100.0)
    end_speed_scale: float = setting("highest end speed = min(scale * max(v0, v_raceline), v_max)", "", 1.0, 3.0)
    track_relative_set: bool = setting("add the second set: lateral motion ending parallel to the track centre")
    centre_smoothing_m: float = setting("std dev of the Gaussian smoothing of the track centre's offset", "m", 0.1, 500.0)
    min_s_dot_mps: float = setting("floor of s_dot where it divides (d' = d_dot / s_dot)", "m/s", 0.01, 10.0)
    evaluation: str = setting(
        "'fused': kinematics, checks and cost in one compiled pass (planning/fused.py); 'numpy': the array reference (same results to 1e-9)",
        choices=("fused", "numpy"),
    )
    # -- feasibility ----------------------------------------------------------------------------------
    bound_margin_m: float = setting("bounds shrunk by half the car width plus this margin", "m", 0.0, 5.0)
    gg_shape: GGShape = setting("combined acceleration limit: 'ellipse' or 'diamond' (the baseline's)", "", choices=("ellipse", "diamond"))
    gg_margin_mps2: float = setting("every acceleration limit reduced by this margin", "m/s^2", 0.0, 10.0)
    speed_tolerance_mps: float = setting("speeds above v_max + tolerance violate the acceleration check", "m/s", 0.0, 20.0)
    fallback_bounds_relief_m: float = setting(
        "with no feasible candidate: the cheapest within curvature and gg whose bounds "
        "violation is within this of the least (0: least violation only)",
        "m",
        0.0,
        5.0,
    )
    collision_horizon_s: float = setting(
        "choose among the feasible candidates that keep clear of every predicted opponent "
        "over this first part of the horizon, when there are any (0: off, the published choice)",
        "s",
        0.0,
        20.0,
    )
    collision_hold_offset_m: float = setting(
        "with collision_horizon_s: also keep clear of each opponent as if it held its place on the track where it is at "
        "least this far off the race line (a share of that below), not only of its prediction; 0 = off",
        "m",
        0.0,
        20.0,
    )
    collision_rejoin_time_s: float = setting(
        "with collision_horizon_s: also keep clear of each opponent as if it turned back to the race line from where it is "
        "at its first predicted step, its offset falling with this time constant, not only of its prediction; 0 = off",
        "s",
        0.0,
        20.0,
    )
    collision_rejoin_speed_ratio: float = setting(
        "with collision_rejoin_time_s: only opponents slower than this share of the race line's speed where they are "
        "(over their first predicted step) are checked as turning back; 0 = every opponent",
        "-",
        0.0,
        2.0,
    )
    collision_brake_decel_mps2: float = setting(
        "with collision_horizon_s: also keep clear of each opponent as if it braked this much harder than predicted from "
        "its first predicted step on (never driving backwards), not only of its prediction; 0 = off",
        "m/s^2",
        0.0,
        30.0,
    )
    collision_prediction_fallback: bool = setting(
        "with collision_hold_offset_m or collision_rejoin_time_s: when no feasible candidate is clear of every hypothesis, "
        "choose among those clear of the prediction alone (false: among all feasible candidates, as with none clear of it)"
    )
    collision_heading_footprint: bool = setting(
        "with collision_horizon_s: each opponent's footprint is its rectangle turned by its heading relative to the race "
        "line (from its predicted s, d), so a car that turns across reaches further across; false: aligned with the line"
    )
    collision_ego_heading_footprint: bool = setting(
        "with collision_horizon_s: the ego's own rectangle is turned by each candidate's heading relative to the race line "
        "(atan2(d_dot, s_dot)) across the line, so a candidate that moves over reaches further across; false: aligned"
    )
    collision_latest_contact: bool = setting(
        "with collision_horizon_s: when no feasible candidate keeps clear (nor one of the evasive pool), choose among those "
        "whose first predicted contact comes latest; false: among all feasible candidates, as if nothing were checked"
    )
    collision_closing_time_s: float = setting(
        "with collision_horizon_s: an opponent hypothesis moving across towards a candidate must be this many seconds of "
        "its lateral speed further away across (its reach grows by this times |dd/dt| on the side it moves to); 0 = off",
        "s",
        0.0,
        5.0,
    )
    collision_margin_m: float = setting(
        "a candidate keeps clear when its centre is at least a car length (along s) or a car width (across) plus this from the opponent's",
        "m",
        0.0,
        10.0,
    )
    evasive_lateral_s: float = setting(
        "with collision_horizon_s: when no feasible candidate keeps clear, also try a pool whose lateral moves end after this time "
        "(then hold their offset) instead of at the horizon, and take the cheapest of it that keeps clear; 0 = off",
        "s",
        0.0,
        10.0,
    )
    evasive_brake_decel_mps2: float = setting(
        "with collision_horizon_s: when neither the main nor the evasive pool has a feasible candidate that keeps clear, also try a "
        "pool that brakes at once, at 0.4, 0.5, ... 1.0 of this deceleration, to each lower end speed and holds it, and take the "
        "cheapest of it that keeps clear; 0 = off",
        "m/s^2",
        0.0,
        100.0,
    )
    fallback_keep_clear: bool = setting(
        "with collision_horizon_s: when no candidate is feasible and the fallback's choice meets a predicted opponent, the "
        "fallback rule is applied to the candidates that keep clear (none: whose first contact comes latest), of the main "
        "pool and, with evasive_brake_decel_mps2 > 0, of the braking pool; false: the fallback ignores the other cars"
    )
    # -- cost -----------------------------------------------------------------------------------------
    w_velocity: float = setting("w_v on int ((v - p_vel v_ref) / v_ref)^2 dt", "1/s", 0.0, 1e9)
    w_curvature: float = setting("w_k on int (kappa - kappa_ref)^2 dt", "m^2/s", 0.0, 1e9)
    w_raceline: float = setting("w_rl on int d^2 dt", "1/(m^2 s)", 0.0, 1e9)
    w_proximity: float = setting("w_pr on int exp(-a ds^2 - b dd^2) dt, per opponent", "1/s", 0.0, 1e9)
    proximity_ds_coeff_1pm2: float = setting("a: longitudinal decay of the proximity Gaussian", "1/m^2", 0.0, 100.0)
    proximity_dd_coeff_1pm2: float = setting("b: lateral decay of the proximity Gaussian", "1/m^2", 0.0, 100.0)
    w_strat: float = setting("weight of J_strat = int |d - d_IRP(s)| ds; with the schedule its peak; 0 = the baseline planner", "1/m^2", 0.0, 1e9)
    # -- safe braking ---------------------------------------------------------------------------------
    braking_decel_mps2: float = setting("deceleration of the braking trajectory (bad input)", "m/s^2", 0.1, 30.0)

    def __post_init__(self) -> None:
        check_fields(self, "planner")
        if self.evasive_lateral_s >= self.horizon_s:
            raise ConfigError(f"planner config: evasive_lateral_s ({self.evasive_lateral_s} s) must be below horizon_s ({self.horizon_s} s)")

    @property
    def dt_s(self) -> float:
        """Sample spacing in time [s]."""
        return self.horizon_s / self.n_steps

    @property
    def n_sets(self) -> int:
        return 2 if self.track_relative_set else 1

    @property
    def n_candidates(self) -> int:
        return self.n_sets * self.n_end_offsets * self.n_end_speeds

    def replace(self, **changes) -> "PlannerConfig":
        """A copy with ``changes``, checked like a file (types, ranges)."""
        return build(PlannerConfig, {**values_of(self), **changes}, "planner config")


def load_planner_config(path: str | Path | None = None) -> PlannerConfig:
    """PlannerConfig from the ``planner`` section of config/sampling_planner.yaml, with the ``planner`` keys of
    ``path`` (a sampling_planner parameter file, any subset of keys) laid over it; ConfigError naming the file."""
    return load_section(PlannerConfig, PLANNER_NODE, PLANNER_SECTION, path)
