"""Simulator settings: the frozen SimConfig, its Enums and the YAML loader (config/sim.yaml).

The file holds a top-level ``simulator:`` mapping; every key is optional (the dataclass defaults apply) and
unknown keys raise ConfigError naming the file. The opponent prediction is the opponent_prediction node's
(config/opponent_prediction.yaml, one source for graph and core); ``prediction_*`` keys override it.
``opponents_prediction_*`` keys give the simulated opponents a prediction of their own (the shared one with
DEFAULT_OPPONENTS_PREDICTION and these keys laid over it), while the ego keeps the shared one; where the two come out
equal, every car predicts alike (``opponents_prediction`` None). ``as_published_planner`` gives every car the
opponents' prediction, for the cars the simulator plans itself.
``opponent_planner_*`` keys are planner settings (config/sampling_planner.yaml's ``planner`` section) laid
over it for every car the simulator plans itself: the opponents, every car of data generation and the
studies' baseline row. They drive the published planner, so the ego's own options are off for them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from enum import Enum
from pathlib import Path
from typing import Any, Mapping, Sequence


from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.planning.config import PlannerConfig
from hybrid_planner_ros.settings import read_yaml, values_of
from hybrid_planner_ros.prediction import PredictionConfig, SpeedModel, load_prediction_config
from hybrid_planner_ros.vehicle import ConfigError

DEFAULT_SIM_FILE = "sim.yaml"
OPPONENT_PLANNER_PREFIX = "opponent_planner_"
OPPONENTS_PREDICTION_PREFIX = "opponents_prediction_"
# The ego's contact check is ours, not the published planner's: the cars the simulator plans itself go without it.
DEFAULT_OPPONENT_PLANNER: tuple[tuple[str, Any], ...] = (
    ("collision_horizon_s", 0.0),
    ("collision_hold_offset_m", 0.0),
    ("collision_rejoin_time_s", 0.0),
    ("collision_brake_decel_mps2", 0.0),
    ("evasive_lateral_s", 0.0),
    ("collision_heading_footprint", False),
    ("collision_ego_heading_footprint", False),
    ("collision_closing_time_s", 0.0),
    ("collision_latest_contact", False),
    ("evasive_brake_decel_mps2", 0.0),
    ("fallback_keep_clear", False),
)
# The prediction's parts that are the ego's own: the opponents (and the studies' baseline row) predict without them.
DEFAULT_OPPONENTS_PREDICTION: tuple[tuple[str, Any], ...] = (("brake_hold_s", 0.0),)


def _default_opponents_prediction() -> PredictionConfig:
    """The shipped prediction with DEFAULT_OPPONENTS_PREDICTION laid over it (SimConfig drops it where equal)."""
    return replace(load_prediction_config(), **dict(DEFAULT_OPPONENTS_PREDICTION))


class TrackingMode(str, Enum):
    """How a car follows its planned trajectory."""

    KINEMATIC = "kinematic"  # pure pursuit + speed control driving the kinematic single-track model
    IDEAL = "ideal"  # the car is placed on its planned trajectory, interpolated at the step time


class CollisionMode(str, Enum):
    """What a collision does."""

    EVALUATION = "evaluation"  # record collision events (the ego's per episode); cars keep going
    DATA_GENERATION = "data_generation"  # scale speeds by exp(-k c) per step of overlap c: rear k = 20, front k = 5


class StartAcceleration(str, Enum):
    """Where a replanning agent's start accelerations (s_ddot, d_ddot) come from in KINEMATIC mode."""

    PLANNED = "planned"  # its current plan at the current time (position, speed and course are measured)
    MEASURED = "measured"  # the car's applied acceleration over the last step (lags; feeds back into braking)


@dataclass(frozen=True)
class ControllerConfig:
    """Pure pursuit on the planned path plus speed feed-forward and P-control.

    Look-ahead L_d = clip(lookahead_time_s * v, lookahead_min_m, lookahead_max_m) from the rear axle;
    steer = atan(2 L sin(alpha) / L_d); a_cmd = a_plan(t + dt/2) + speed_gain_1ps (v_plan(t + dt) - v).
    """

    lookahead_time_s: float = 0.3
    lookahead_min_m: float = 4.0
    lookahead_max_m: float = 30.0
    speed_gain_1ps: float = 2.0


@dataclass(frozen=True)
class SimConfig:
    """Step, replanning, tracking, collision and off-track settings of the simulator (units in the names)."""

    dt_s: float = 0.05  # integration step
    replan_period_s: float = 0.1  # every agent replans this often (a multiple of dt_s)
    tracking: TrackingMode = TrackingMode.KINEMATIC
    collision_mode: CollisionMode = CollisionMode.EVALUATION
    start_acceleration: StartAcceleration = StartAcceleration.PLANNED
    ego_index: int = 0  # agent whose collisions, gaps and position change are the metrics
    rear_penalty_1pm: float = 20.0  # DATA_GENERATION: rear car's speed *= exp(-rear_penalty * c)
    front_penalty_1pm: float = 5.0  # DATA_GENERATION: front car's speed *= exp(-front_penalty * c)
    offtrack_speed_factor: float = 0.97  # speed *= this per step while a car's centre is clamped at an edge
    rear_axle_to_centre_m: float | None = None  # None: wheelbase / 2
    trajectory_points: int = 31  # trajectories of another length are resampled to this many points
    record_log: bool = False  # keep (n_steps, n_agents) arrays of the states in the result
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    prediction: PredictionConfig = field(default_factory=load_prediction_config)  # config/opponent_prediction.yaml
    # The prediction the simulated opponents' planners plan against; None: the ego's (``prediction``). Opponents
    # are other teams' cars: how they predict the ego is not ours to choose, and a gain that needs them to
    # mispredict it is worth checking with another model of them.
    opponents_prediction: PredictionConfig | None = field(default_factory=_default_opponents_prediction)
    # (planner key, value) pairs laid over the ego's planner settings for every car the simulator plans
    # itself (module doc); sorted by key, so that equal settings compare and hash equal.
    opponent_planner: tuple[tuple[str, Any], ...] = DEFAULT_OPPONENT_PLANNER

    def __post_init__(self) -> None:
        planner_keys = {f.name for f in fields(PlannerConfig)}
        pairs = tuple(sorted(dict(self.opponent_planner).items()))
        unknown = sorted(k for k, _ in pairs if k not in planner_keys)
        if unknown:
            raise ConfigError(f"simulator opponent_planner: unknown planner keys {unknown}")
        object.__setattr__(self, "opponent_planner", pairs)
        if self.opponents_prediction == self.prediction:  # one prediction for all, as the observation takes it
            object.__setattr__(self, "opponents_prediction", None)
        for name, enum in (("tracking", TrackingMode), ("collision_mode", CollisionMode), ("start_acceleration", StartAcceleration)):
            value = getattr(self, name)
            if not isinstance(value, enum):
                try:
                    object.__setattr__(self, name, enum(value))
                except ValueError:
                    raise ConfigError(f"simulator {name} must be one of {[m.value for m in enum]}, got {value!r}") from None
        for name in ("dt_s", "replan_period_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 < value < float("inf")):
                raise ConfigError(f"simulator {name} must be a finite number > 0, got {value!r}")
        ratio = self.replan_period_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(f"simulator replan_period_s ({self.replan_period_s}) must be a multiple of dt_s ({self.dt_s})")
        for name in ("rear_penalty_1pm", "front_penalty_1pm"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"simulator {name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 < self.offtrack_speed_factor <= 1.0:
            raise ConfigError(f"simulator offtrack_speed_factor must be in (0, 1], got {self.offtrack_speed_factor}")
        if isinstance(self.ego_index, bool) or not isinstance(self.ego_index, int) or self.ego_index < 0:
            raise ConfigError(f"simulator ego_index must be an integer >= 0, got {self.ego_index!r}")
        if isinstance(self.trajectory_points, bool) or not isinstance(self.trajectory_points, int) or self.trajectory_points < 2:
            raise ConfigError(f"simulator trajectory_points must be an integer >= 2, got {self.trajectory_points!r}")
        c = self.controller
        if not (c.lookahead_time_s >= 0.0 and 0.0 < c.lookahead_min_m <= c.lookahead_max_m and c.speed_gain_1ps >= 0.0):
            raise ConfigError(f"simulator controller settings out of range: {c}")
        if self.rear_axle_to_centre_m is not None and not self.rear_axle_to_centre_m >= 0.0:
            raise ConfigError(f"simulator rear_axle_to_centre_m must be >= 0 or null, got {self.rear_axle_to_centre_m}")

    @property
    def replan_steps(self) -> int:
        """Steps between two replans of an agent."""
        return int(round(self.replan_period_s / self.dt_s))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "simulator config") -> "SimConfig":
        """Build from a flat mapping; ``controller_*`` and ``prediction_*`` keys go to the nested configs,
        ``opponent_planner_*`` keys are laid over DEFAULT_OPPONENT_PLANNER, ``opponents_prediction_*`` keys over
        the prediction for the opponents' own (module doc)."""
        top = {f.name for f in fields(cls)} - {"controller", "prediction", "opponents_prediction", "opponent_planner"}
        planner_names = {f.name for f in fields(PlannerConfig)}
        opponent_vals: dict[str, Any] = dict(DEFAULT_OPPONENT_PLANNER)
        ctrl_names = {f.name for f in fields(ControllerConfig)}
        pred_names = {f.name for f in fields(PredictionConfig)}
        top_vals: dict[str, Any] = {}
        ctrl_vals: dict[str, Any] = {}
        pred_vals: dict[str, Any] = {}
        opponents_pred_vals: dict[str, Any] = dict(DEFAULT_OPPONENTS_PREDICTION)
        unknown = []
        for key, value in values.items():
            if key in top:
                top_vals[key] = value
            elif key.startswith("controller_") and key[len("controller_") :] in ctrl_names:
                ctrl_vals[key[len("controller_") :]] = float(value)
            elif key.startswith("prediction_") and key[len("prediction_") :] in pred_names:
                pred_vals[key[len("prediction_") :]] = value
            elif key.startswith(OPPONENTS_PREDICTION_PREFIX) and key[len(OPPONENTS_PREDICTION_PREFIX) :] in pred_names:
                opponents_pred_vals[key[len(OPPONENTS_PREDICTION_PREFIX) :]] = value
            elif key.startswith(OPPONENT_PLANNER_PREFIX) and key[len(OPPONENT_PLANNER_PREFIX) :] in planner_names:
                opponent_vals[key[len(OPPONENT_PLANNER_PREFIX) :]] = value
            else:
                unknown.append(key)
        if unknown:
            raise ConfigError(f"{source}: unknown simulator keys {sorted(unknown)}")
        try:
            for values in (pred_vals, opponents_pred_vals):
                if "speed_model" in values:
                    values["speed_model"] = SpeedModel(str(values["speed_model"]))
            prediction = replace(load_prediction_config(), **pred_vals)
            return cls(
                **top_vals,
                controller=ControllerConfig(**ctrl_vals),
                prediction=prediction,
                opponents_prediction=replace(prediction, **opponents_pred_vals),
                opponent_planner=tuple(opponent_vals.items()),
            )
        except (ConfigError, ValueError, TypeError) as err:
            raise ConfigError(f"{source}: {err}") from None


def as_published_planner(config: SimConfig) -> SimConfig:
    """``config`` with every car predicting as the simulated opponents do: for the cars the simulator plans
    itself with the published planner (every car of data generation, the studies' baseline row)."""
    if config.opponents_prediction is None:
        return config
    return replace(config, prediction=config.opponents_prediction, opponents_prediction=None)


def opponents_prediction_overrides(config: SimConfig) -> dict[str, Any]:
    """The prediction settings in which the opponents' prediction differs from the shared one, by name (enums as
    their values): what a node that predicts as the opponents do takes over config/opponent_prediction.yaml."""
    if config.opponents_prediction is None:
        return {}
    ours = values_of(config.prediction)
    return {name: value for name, value in values_of(config.opponents_prediction).items() if value != ours[name]}


def load_sim_config(path: str | Path | None = None) -> SimConfig:
    """Load SimConfig from YAML (``path`` None: config/sim.yaml); missing keys keep their defaults."""
    file = Path(path) if path is not None else config_dir() / DEFAULT_SIM_FILE
    document = read_yaml(file, "simulator")
    if not isinstance(document, dict) or set(document) != {"simulator"}:
        raise ConfigError(f"{file}: expected one top-level 'simulator:' mapping")
    body = document["simulator"] or {}
    if not isinstance(body, dict):
        raise ConfigError(f"{file}: the simulator settings must be a mapping")
    return SimConfig.from_mapping(body, source=str(file))


def with_planner_overrides(planner: PlannerConfig, overrides: Sequence[tuple[str, Any]]) -> PlannerConfig:
    """``planner`` with the (key, value) pairs laid over it; ConfigError on a value out of range."""
    if not overrides:
        return planner
    try:
        return replace(planner, **dict(overrides))
    except (ConfigError, ValueError, TypeError) as err:
        raise ConfigError(f"simulator opponent_planner: {err}") from None


def opponent_planner_config(planner: PlannerConfig, sim: SimConfig) -> PlannerConfig:
    """The planner settings of every car the simulator plans itself: ``planner`` (the ego's) with
    ``sim.opponent_planner`` laid over it (module doc)."""
    return with_planner_overrides(planner, sim.opponent_planner)
