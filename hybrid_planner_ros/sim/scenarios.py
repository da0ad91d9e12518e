"""Race scenarios as data: the agents' ids and initial Frenet states (ego first), found from the track itself.

- ``t1_defence``: the straight-line defence on the longest low-curvature stretch of the track (on Yas Marina
  the straight into the corner the scenario is named after in the paper): the ego 40 m ahead on the race
  line at 45 m/s, the opponent behind at 50 m/s; the ego runs at p_vel = 0.9 so the opponent closes in.
- ``t5_defence``: the hairpin defence: the corner of highest |kappa| after a straight; the ego on the race
  line ~25 m before the braking point, the opponent behind, faster, offset to the inside of the corner.
- ``randomized_scenarios``: n seeded episodes with 2 opponents at random places, speeds 0.6-1.0 v_ref,
  15-40 m apart with lateral offsets, the ego 1st, 2nd or 3rd on the grid (balanced over the set).

Every setting is a field of a frozen dataclass (``T1Settings``, ``T5Settings``, ``RandomSettings``); the
defaults can be overridden from config/scenarios.yaml (``load_scenario_settings``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.settings import read_yaml
from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import ConfigError, VehicleParams

DEFAULT_SCENARIO_FILE = "scenarios.yaml"

RANDOM_P_VEL = 1.0  # every car of the randomized set drives at the race line's speed profile


@dataclass(frozen=True)
class Scenario:
    """Initial condition of one episode: agent ids and Frenet states (index 0 is the ego), duration [s],
    per-agent speed scale p_vel for the baseline policies, the track and the seed it was drawn with.
    ``track_name`` is what ``cached_reference`` resolves: the reference's spec (a vendored name or a CSV
    path), or its name when it has none."""

    name: str
    track_name: str
    agent_ids: tuple[str, ...]
    initial_states: tuple[FrenetState, ...]
    duration_s: float
    p_vel: tuple[float, ...]
    seed: int = 0

    def __post_init__(self) -> None:
        n = len(self.agent_ids)
        if n < 1 or len(self.initial_states) != n or len(self.p_vel) != n:
            raise ValueError(f"scenario {self.name}: agent_ids, initial_states and p_vel must have one entry per agent (>= 1)")
        if len(set(self.agent_ids)) != n:
            raise ValueError(f"scenario {self.name}: agent ids must be unique, got {self.agent_ids}")
        if not all(isinstance(s, FrenetState) for s in self.initial_states):
            raise ValueError(f"scenario {self.name}: initial_states must be FrenetState")
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"scenario {self.name}: duration_s must be > 0, got {self.duration_s}")
        if not all(np.isfinite(p) and p > 0 for p in self.p_vel):
            raise ValueError(f"scenario {self.name}: p_vel must be > 0, got {self.p_vel}")

    @property
    def n_agents(self) -> int:
        return len(self.agent_ids)


# -- where things are on the track ------------------------------------------------------------------------


def low_curvature_stretches(ref: Reference, kappa_max_1pm: float) -> list[tuple[float, float]]:
    """Maximal runs (start s [m], length [m]) of |kappa| < kappa_max on the closed track, longest first."""
    low = np.abs(ref.kappa_1pm) < kappa_max_1pm
    if low.all():
        return [(0.0, ref.length_m)]
    if not low.any():
        return []
    start = int(np.argmin(low))  # a high sample: runs do not wrap when read from here
    rolled = np.roll(low, -start)
    edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    runs = [(float(np.mod((b + start) * ref.ds_m, ref.length_m)), float((e - b) * ref.ds_m)) for b, e in zip(begins, ends)]
    return sorted(runs, key=lambda run: -run[1])


def find_main_straight(ref: Reference, kappa_max_1pm: float = 0.004) -> tuple[float, float]:
    """(start s, length) [m] of the longest stretch with |kappa| < kappa_max; ValueError if there is none."""
    runs = low_curvature_stretches(ref, kappa_max_1pm)
    if not runs:
        raise ValueError(f"{ref.name}: no stretch with |kappa| < {kappa_max_1pm} 1/m")
    return runs[0]


@dataclass(frozen=True)
class Hairpin:
    """A tight corner after a straight: the straight's end, the apex (peak |kappa|), the braking point
    (the v_ref maximum between the straight's start and the apex) [m], and the turn direction (+1 left)."""

    straight_end_m: float
    apex_m: float
    braking_m: float
    peak_kappa_1pm: float
    direction: int


def find_hairpin(ref: Reference, min_straight_m: float = 150.0, kappa_max_1pm: float = 0.004, search_m: float = 300.0) -> Hairpin:
    """The corner with the highest |kappa| within ``search_m`` after a straight of at least ``min_straight_m``."""
    best: Hairpin | None = None
    for start, length in low_curvature_stretches(ref, kappa_max_1pm):
        if length < min_straight_m:
            continue
        end = start + length
        window = end + np.arange(0.0, search_m, ref.ds_m)
        kappa = ref.interp(ref.kappa_1pm, window)
        k = int(np.argmax(np.abs(kappa)))
        apex = float(window[k])
        before = np.arange(start, apex, ref.ds_m)
        speed = ref.interp(ref.v_ref_mps, before)
        # the last point at top speed: where v_ref is capped at v_max (Monza) the first one is far up the straight
        braking = float(before[len(speed) - 1 - int(np.argmax(speed[::-1]))])
        candidate = Hairpin(
            float(np.mod(end, ref.length_m)),
            float(np.mod(apex, ref.length_m)),
            float(np.mod(braking, ref.length_m)),
            float(abs(kappa[k])),
            int(np.sign(kappa[k])) or 1,
        )
        if best is None or candidate.peak_kappa_1pm > best.peak_kappa_1pm:
            best = candidate
    if best is None:
        raise ValueError(f"{ref.name}: no straight of at least {min_straight_m} m")
    return best


def _lateral_room(ref: Reference, s_m: float, vehicle: VehicleParams, margin_m: float) -> tuple[float, float]:
    """Largest right (negative) and left offsets [m] keeping the whole car ``margin_m`` inside the edges."""
    s = np.array([s_m])
    half = 0.5 * vehicle.width_m + margin_m
    return -float(ref.interp(ref.w_right_m, s)[0]) + half, float(ref.interp(ref.w_left_m, s)[0]) - half


# -- settings ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class T1Settings:
    """T1 straight-line defence (units in the names)."""

    ego_speed_mps: float = 45.0
    opponent_speed_mps: float = 50.0
    gap_m: float = 40.0  # ego centre ahead of the opponent's
    entry_m: float = 60.0  # opponent's start after the straight's beginning
    opponent_offset_m: float = 0.0  # opponent's d (0: on the race line)
    ego_p_vel: float = 0.9
    opponent_p_vel: float = 1.0
    kappa_straight_max_1pm: float = 0.004
    duration_s: float = 20.0


@dataclass(frozen=True)
class T5Settings:
    """T5 hairpin defence (units in the names)."""

    ego_before_braking_m: float = 25.0  # ego's start before the braking point
    gap_m: float = 12.0  # ego centre ahead of the opponent's
    ego_speed_ratio: float = 1.0  # ego speed = ratio * v_ref at its start
    opponent_speed_advantage_mps: float = 3.0
    inside_offset_m: float = 2.5  # opponent's offset towards the inside (capped by the track room)
    ego_p_vel: float = 1.0
    opponent_p_vel: float = 1.0
    min_straight_m: float = 150.0
    kappa_straight_max_1pm: float = 0.004
    duration_s: float = 20.0


@dataclass(frozen=True)
class RandomSettings:
    """Randomized 3-car set (units in the names)."""

    n_episodes: int = 200
    n_opponents: int = 2
    speed_ratio_min: float = 0.6
    speed_ratio_max: float = 1.0
    spacing_min_m: float = 15.0
    spacing_max_m: float = 40.0
    max_offset_m: float = 3.0  # |d| <= this, and inside the track by edge_margin_m
    edge_margin_m: float = 0.5
    duration_s: float = 30.0
    seed: int = 0


@dataclass(frozen=True)
class ScenarioSettings:
    t1: T1Settings = field(default_factory=T1Settings)
    t5: T5Settings = field(default_factory=T5Settings)
    random: RandomSettings = field(default_factory=RandomSettings)


def load_scenario_settings(path: str | Path | None = None) -> ScenarioSettings:
    """Read config/scenarios.yaml (or ``path``): top-level ``scenarios:`` with optional t1, t5, random maps."""
    file = Path(path) if path is not None else config_dir() / DEFAULT_SCENARIO_FILE
    document = read_yaml(file, "scenario")
    if not isinstance(document, dict) or set(document) != {"scenarios"} or not isinstance(document["scenarios"] or {}, dict):
        raise ConfigError(f"{file}: expected one top-level 'scenarios:' mapping")
    body = document["scenarios"] or {}
    parts: dict[str, Any] = {}
    for key, cls in (("t1", T1Settings), ("t5", T5Settings), ("random", RandomSettings)):
        values = body.pop(key, None) or {}
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ConfigError(f"{file}: unknown scenarios.{key} keys {unknown}")
        # Any: each field's own type (int or float), which one dict type cannot say.
        typed: dict[str, Any] = {k: (int(v) if known[k].type in ("int", int) else float(v)) for k, v in values.items()}
        parts[key] = cls(**typed)
    if body:
        raise ConfigError(f"{file}: unknown scenario groups {sorted(body)}")
    return ScenarioSettings(**parts)


# -- builders ---------------------------------------------------------------------------------------------


def _state(s_m: float, v_mps: float, d_m: float, length_m: float) -> FrenetState:
    return FrenetState(float(np.mod(s_m, length_m)), float(v_mps), 0.0, float(d_m), 0.0, 0.0)


def t1_defence(ref: Reference, settings: T1Settings | None = None) -> Scenario:
    """The T1 straight-line defence on ``ref`` (see the module docstring)."""
    cfg = settings if settings is not None else T1Settings()
    start, length = find_main_straight(ref, cfg.kappa_straight_max_1pm)
    if cfg.entry_m + cfg.gap_m >= length:
        raise ValueError(f"{ref.name}: the straight ({length:.0f} m) is shorter than entry + gap")
    s_opp = start + cfg.entry_m
    states = (
        _state(s_opp + cfg.gap_m, cfg.ego_speed_mps, 0.0, ref.length_m),
        _state(s_opp, cfg.opponent_speed_mps, cfg.opponent_offset_m, ref.length_m),
    )
    return Scenario("t1_defence", ref.spec or ref.name, ("ego", "opponent_1"), states, cfg.duration_s, (cfg.ego_p_vel, cfg.opponent_p_vel))


def t5_defence(ref: Reference, vehicle: VehicleParams, settings: T5Settings | None = None) -> Scenario:
    """The T5 hairpin defence on ``ref`` (see the module docstring)."""
    cfg = settings if settings is not None else T5Settings()
    hairpin = find_hairpin(ref, cfg.min_straight_m, cfg.kappa_straight_max_1pm)
    s_ego = hairpin.braking_m - cfg.ego_before_braking_m
    s_opp = s_ego - cfg.gap_m
    v_ego = cfg.ego_speed_ratio * float(ref.interp(ref.v_ref_mps, np.array([s_ego]))[0])
    right, left = _lateral_room(ref, s_opp, vehicle, 0.3)
    d_opp = float(np.clip(hairpin.direction * cfg.inside_offset_m, right, left))
    states = (_state(s_ego, v_ego, 0.0, ref.length_m), _state(s_opp, v_ego + cfg.opponent_speed_advantage_mps, d_opp, ref.length_m))
    return Scenario("t5_defence", ref.spec or ref.name, ("ego", "opponent_1"), states, cfg.duration_s, (cfg.ego_p_vel, cfg.opponent_p_vel))


def balanced_grid_positions(n_episodes: int, n_agents: int, rng: np.random.Generator) -> np.ndarray:
    """The ego's grid position (0 = first) per episode: each of 0..n_agents-1 equally often (+-1), shuffled."""
    positions = np.tile(np.arange(n_agents), -(-n_episodes // n_agents))[:n_episodes]
    return rng.permutation(positions)


def randomized_scenarios(ref: Reference, vehicle: VehicleParams, settings: RandomSettings | None = None) -> list[Scenario]:
    """``settings.n_episodes`` seeded random scenarios (see the module docstring); same seed, same list.

    Per episode: the leader's s uniform on the lap; the following cars spaced U(spacing_min, spacing_max)
    behind one another; each car's speed U(ratio_min, ratio_max) v_ref(s); d uniform within +-max_offset and
    inside the track by half the car width + edge_margin. The ego (index 0) takes the grid position drawn
    by ``balanced_grid_positions``; the opponents fill the other slots in order.
    """
    cfg = settings if settings is not None else RandomSettings()
    if cfg.n_episodes < 1 or cfg.n_opponents < 1:
        raise ValueError("n_episodes and n_opponents must be >= 1")
    if not (0 < cfg.speed_ratio_min <= cfg.speed_ratio_max and vehicle.length_m < cfg.spacing_min_m <= cfg.spacing_max_m):
        raise ValueError(f"random scenario ranges out of order or spacing below the car length: {cfg}")
    rng = np.random.default_rng(cfg.seed)
    n_agents = cfg.n_opponents + 1
    grid = balanced_grid_positions(cfg.n_episodes, n_agents, rng)
    ids = ("ego",) + tuple(f"opponent_{k + 1}" for k in range(cfg.n_opponents))
    scenarios = []
    for episode in range(cfg.n_episodes):
        s_lead = rng.uniform(0.0, ref.length_m)
        s_slots = s_lead - np.concatenate([[0.0], np.cumsum(rng.uniform(cfg.spacing_min_m, cfg.spacing_max_m, n_agents - 1))])
        ratio = rng.uniform(cfg.speed_ratio_min, cfg.speed_ratio_max, n_agents)
        unit = rng.uniform(0.0, 1.0, n_agents)
        order = [int(grid[episode])] + [slot for slot in range(n_agents) if slot != grid[episode]]  # slot of agent k
        states = []
        for agent, slot in enumerate(order):
            s = float(np.mod(s_slots[slot], ref.length_m))
            right, left = _lateral_room(ref, s, vehicle, cfg.edge_margin_m)
            low, high = max(right, -cfg.max_offset_m), min(left, cfg.max_offset_m)
            d = low + unit[slot] * (high - low) if high > low else 0.5 * (low + high)
            v = ratio[slot] * float(ref.interp(ref.v_ref_mps, np.array([s]))[0])
            states.append(_state(s, v, d, ref.length_m))
        scenarios.append(
            Scenario(
                f"random_{episode:03d}",
                ref.spec or ref.name,
                ids,
                tuple(states),
                cfg.duration_s,
                (RANDOM_P_VEL,) * n_agents,
                seed=int(rng.integers(0, 2**31 - 1)),
            )
        )
    return scenarios
