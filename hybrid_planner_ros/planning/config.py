"""Planner settings: the frozen PlannerConfig and its YAML loader (config/planner.yaml).

The file holds either a top-level ``planner:`` mapping of settings or a ROS 2 parameter file
``<node>: ros__parameters: {...}``; every key is optional (the dataclass defaults are the published
baseline's values) and unknown keys raise ConfigError naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum
from pathlib import Path
from typing import Any, Mapping

import yaml

from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.vehicle import ConfigError

DEFAULT_PLANNER_FILE = "planner.yaml"


class GGShape(str, Enum):
    """Shape of the combined-acceleration (gg) limit used by the acceleration check."""

    ELLIPSE = "ellipse"  # (ax/ax_lim)^2 + (ay/ay_lim)^2 <= 1, the shape the race line's speed profile uses
    DIAMOND = "diamond"  # |ax|/ax_lim + |ay|/ay_lim <= 1, the baseline's under-approximation


@dataclass(frozen=True)
class PlannerConfig:
    """Sampling, feasibility and cost settings of the Frenet sampling planner (units in the names)."""

    # -- sampling -------------------------------------------------------------------------------------
    horizon_s: float = 3.0               # end time T of every polynomial; samples at t = dt, 2 dt, ..., T
    n_steps: int = 30                    # samples per trajectory (dt = horizon / n_steps)
    n_end_offsets: int = 15              # lateral end offsets per set (n - 1 spread over the track, plus d = 0)
    n_end_speeds: int = 40               # longitudinal end speeds (n - 1 from linspace, plus the race line's)
    end_speed_min_mps: float = 1.0       # lowest sampled end speed
    end_speed_scale: float = 1.2         # highest end speed = min(scale * max(v0, v_rl), v_max)
    track_relative_set: bool = True      # add the second set (lateral motion ending parallel to the track centre)
    centre_smoothing_m: float = 15.0     # std dev of the Gaussian smoothing of the track centre's offset
    min_s_dot_mps: float = 0.5           # floor of s_dot when dividing by it (path derivatives d' = d_dot / s_dot)
    # -- feasibility ----------------------------------------------------------------------------------
    bound_margin_m: float = 0.2          # bounds shrunk by half the car width plus this margin
    gg_shape: GGShape = GGShape.ELLIPSE  # combined acceleration limit shape
    gg_margin_mps2: float = 0.8          # each acceleration limit is reduced by this margin
    speed_tolerance_mps: float = 0.5     # speeds above v_max + tolerance count as acceleration violations
    # -- cost -----------------------------------------------------------------------------------------
    w_velocity: float = 100.0            # w_dv on int ((v - p_vel v_ref) / v_ref)^2 dt      [1/s]
    w_curvature: float = 1000.0          # w_dk on int (kappa - kappa_ref)^2 dt             [m^2/s]
    w_raceline: float = 0.1              # w_drl on int d^2 dt                               [1/(m^2 s)]
    w_proximity: float = 5000.0          # w_pr on int exp(-a ds^2 - b dd^2) dt per opponent [1/s]
    proximity_ds_coeff_1pm2: float = 0.015  # a in the proximity Gaussian
    proximity_dd_coeff_1pm2: float = 0.5    # b in the proximity Gaussian
    w_strat: float = 0.0                 # weight of J_strat = int |d - d_IRP(s)| ds (0: the baseline planner) [1/m^2]
    # -- safe braking ---------------------------------------------------------------------------------
    braking_decel_mps2: float = 8.0      # deceleration of braking_trajectory (positive number)

    def __post_init__(self) -> None:
        if isinstance(self.gg_shape, str) and not isinstance(self.gg_shape, GGShape):
            try:
                object.__setattr__(self, "gg_shape", GGShape(self.gg_shape))
            except ValueError:
                raise ConfigError(f"planner gg_shape must be one of {[g.value for g in GGShape]}, got {self.gg_shape!r}") from None
        positive = ("horizon_s", "end_speed_min_mps", "end_speed_scale", "min_s_dot_mps", "braking_decel_mps2", "centre_smoothing_m")
        non_negative = (
            "bound_margin_m", "gg_margin_mps2", "speed_tolerance_mps", "w_velocity", "w_curvature", "w_raceline",
            "w_proximity", "proximity_ds_coeff_1pm2", "proximity_dd_coeff_1pm2", "w_strat",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0 and value == value and value != float("inf")):
                raise ConfigError(f"planner parameter {name} must be a finite number > 0, got {value!r}")
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value >= 0 and value != float("inf")):
                raise ConfigError(f"planner parameter {name} must be a finite number >= 0, got {value!r}")
        for name, low in (("n_steps", 2), ("n_end_offsets", 2), ("n_end_speeds", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ConfigError(f"planner parameter {name} must be an integer >= {low}, got {value!r}")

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

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "planner config") -> "PlannerConfig":
        """Build from a mapping of setting names to values; ConfigError (naming ``source``) on bad input.

        Integers are accepted for float settings; booleans only for ``track_relative_set``.
        """
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ConfigError(f"{source}: unknown planner keys {unknown}")
        parsed: dict[str, Any] = {}
        for key, value in values.items():
            default = known[key].default
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ConfigError(f"{source}: planner.{key} must be true or false, got {value!r}")
            elif isinstance(default, GGShape):
                value = str(value)
            elif isinstance(default, int):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ConfigError(f"{source}: planner.{key} must be an integer, got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{source}: planner.{key} must be a number, got {value!r}")
            else:
                value = float(value)
            parsed[key] = value
        try:
            return cls(**parsed)
        except ConfigError as err:
            raise ConfigError(f"{source}: {err}") from None


def load_planner_config(path: str | Path | None = None) -> PlannerConfig:
    """Load PlannerConfig from YAML (``path`` None: config/planner.yaml); missing keys keep their defaults."""
    file = Path(path) if path is not None else config_dir() / DEFAULT_PLANNER_FILE
    try:
        document = yaml.safe_load(file.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{file}: planner file not found") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{file}: not valid YAML: {err}") from None
    if not isinstance(document, dict) or len(document) != 1:
        raise ConfigError(f"{file}: expected one top-level mapping ('planner:' or '<node>: ros__parameters:')")
    (body,) = document.values()
    if isinstance(body, dict) and set(body) == {"ros__parameters"}:
        body = body["ros__parameters"]
    if body is None:
        body = {}
    if not isinstance(body, dict):
        raise ConfigError(f"{file}: the planner settings must be a mapping")
    return PlannerConfig.from_mapping(body, source=str(file))
