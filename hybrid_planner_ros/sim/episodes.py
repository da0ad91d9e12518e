"""Scenario lookup by name and the policies of a graph episode (ego planned outside the simulator)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.planning.types import PlanResult
from hybrid_planner_ros.sim.config import DEFAULT_OPPONENT_PLANNER, with_planner_overrides
from hybrid_planner_ros.sim.policies import Observation, Policy, SamplingPolicy
from hybrid_planner_ros.sim.runner import cached_planner
from hybrid_planner_ros.sim.scenarios import RANDOM_P_VEL, Scenario, load_scenario_settings, randomized_scenarios, t1_defence, t5_defence
from hybrid_planner_ros.track import Reference
from hybrid_planner_ros.vehicle import VehicleParams

SCENARIO_NAMES = ("T1", "T5", "random")


def build_scenario(name: str, ref: Reference, vehicle: VehicleParams, episode_index: int = 0, duration_s: float = 0.0) -> Scenario:
    """'T1', 'T5', or 'random' (episode ``episode_index`` of the randomized set), settings from
    config/scenarios.yaml; ``duration_s`` > 0 overrides the scenario's length. ValueError for unknown names."""
    settings = load_scenario_settings()
    if name == "T1":
        scenario = t1_defence(ref, settings.t1)
    elif name == "T5":
        scenario = t5_defence(ref, vehicle, settings.t5)
    elif name == "random":
        scenarios = randomized_scenarios(ref, vehicle, settings.random)
        if not 0 <= episode_index < len(scenarios):
            raise ValueError(f"episode_index must be in [0, {len(scenarios)}), got {episode_index}")
        scenario = scenarios[episode_index]
    else:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIO_NAMES)}")
    return replace(scenario, duration_s=float(duration_s)) if duration_s > 0 else scenario


def scenario_ego_p_vel(name: str) -> float:
    """The ego's p_vel in scenario ``name`` from config/scenarios.yaml alone (no track needed), as
    ``build_scenario(name, ...).p_vel[0]`` gives it."""
    settings = load_scenario_settings()
    if name == "T1":
        return float(settings.t1.ego_p_vel)
    if name == "T5":
        return float(settings.t5.ego_p_vel)
    if name == "random":
        return RANDOM_P_VEL
    raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIO_NAMES)}")


class ExternalPolicy:
    """The policy of a car planned outside the simulator: returns the plan handed in with ``set_plan``."""

    def __init__(self) -> None:
        self._plan: PlanResult | None = None

    def set_plan(self, plan: PlanResult) -> None:
        self._plan = plan

    def has_plan(self) -> bool:
        return self._plan is not None

    def __call__(self, agent_index: int, observation: Observation) -> PlanResult:
        if self._plan is None:
            raise RuntimeError(f"agent {agent_index}: no external plan has arrived")
        return self._plan


def scenario_policies(
    scenario: Scenario,
    ego_policy: Policy,
    ego_index: int = 0,
    planner_config_path: str | None = None,
    opponent_planner: Sequence[tuple[str, Any]] = DEFAULT_OPPONENT_PLANNER,
) -> list[Policy]:
    """``ego_policy`` for the ego; the baseline planner (w_strat = 0, the scenario's p_vel) for every other car,
    with the opponents' planner settings (``planner_config_path``'s with ``opponent_planner`` laid over them)."""
    base = load_planner_config(Path(planner_config_path) if planner_config_path else None)
    planner = cached_planner(scenario.track_name, with_planner_overrides(base, opponent_planner))
    return [ego_policy if k == ego_index else SamplingPolicy(planner, w_strat=0.0, p_vel=scenario.p_vel[k]) for k in range(scenario.n_agents)]
