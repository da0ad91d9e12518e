"""Many episodes, optionally over several processes, with deterministic per-episode seeds.

Episode k of a set run with ``seed`` uses the k-th child of ``numpy.random.SeedSequence(seed)``, so the
result of an episode does not depend on the number of workers or which worker ran it. Policies are built
inside each worker by a picklable ``policy_factory(scenario) -> list[Policy]``; ``BaselinePolicyFactory``
builds sampling-planner policies (one planner per process, cached).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from hybrid_planner_ros.assets import cached_reference, cached_vehicle
from hybrid_planner_ros.batch import check_workers, run_jobs
from hybrid_planner_ros.planning.config import PlannerConfig, load_planner_config
from hybrid_planner_ros.planning.planner import SamplingPlanner
from hybrid_planner_ros.sim.config import DEFAULT_OPPONENT_PLANNER, SimConfig, with_planner_overrides
from hybrid_planner_ros.sim.policies import IRPProvider, Policy, SamplingPolicy
from hybrid_planner_ros.sim.scenarios import Scenario
from hybrid_planner_ros.sim.simulator import EpisodeResult, Simulator


@lru_cache(maxsize=4)
def cached_planner(track_name: str, config: PlannerConfig) -> SamplingPlanner:
    """A SamplingPlanner for the cached track, default vehicle and ``config``, built once per process."""
    return SamplingPlanner.create(cached_reference(track_name), cached_vehicle(), config)


@dataclass(frozen=True)
class BaselinePolicyFactory:
    """Sampling-planner policies for a scenario: agent k drives with p_vel = scenario.p_vel[k]; the ego
    (``ego_index``) with weight ``ego_w_strat`` and ``ego_irp_provider`` (must be picklable for workers > 1);
    the others with w_strat = 0. Every car drives the baseline planner: ``planner_config_path`` (None:
    config/sampling_planner.yaml's ``planner`` section) with ``opponent_planner`` laid over it (sim.config)."""

    ego_w_strat: float = 0.0
    ego_index: int = 0
    ego_irp_provider: IRPProvider | None = None
    planner_config_path: str | None = None
    opponent_planner: tuple[tuple[str, Any], ...] = DEFAULT_OPPONENT_PLANNER

    def planner_config(self) -> PlannerConfig:
        base = load_planner_config(Path(self.planner_config_path) if self.planner_config_path else None)
        return with_planner_overrides(base, self.opponent_planner)

    def __call__(self, scenario: Scenario) -> list[Policy]:
        planner = cached_planner(scenario.track_name, self.planner_config())
        return [
            SamplingPolicy(
                planner,
                w_strat=self.ego_w_strat if k == self.ego_index else 0.0,
                p_vel=scenario.p_vel[k],
                irp_provider=self.ego_irp_provider if k == self.ego_index else None,
            )
            for k in range(scenario.n_agents)
        ]


def episode_seeds(n_episodes: int, seed: int) -> list[int]:
    """Deterministic per-episode seeds: the first word of each child of SeedSequence(seed)."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(n_episodes)]


def _run_one(job: tuple[Scenario, Callable[[Scenario], Sequence[Policy]], SimConfig, int]) -> EpisodeResult:
    scenario, factory, config, seed = job
    policies = factory(scenario)
    return Simulator(cached_reference(scenario.track_name), cached_vehicle(), scenario, policies, config, seed).run()


def _run_one_timed(job) -> tuple[EpisodeResult, float]:
    start = time.perf_counter()
    result = _run_one(job)
    return result, (time.perf_counter() - start) * 1e3


def run_timed_episodes(
    scenarios: Sequence[Scenario],
    policy_factory: Callable[[Scenario], Sequence[Policy]],
    config: SimConfig | None = None,
    workers: int = 2,
    seed: int = 0,
    ray_address: str | None = None,
) -> list[tuple[EpisodeResult, float]]:
    """``run_episodes`` with each episode's own wall time in its worker [ms] (the results are the same)."""
    check_workers(workers)
    config = config if config is not None else SimConfig()
    jobs = [(sc, policy_factory, config, s) for sc, s in zip(scenarios, episode_seeds(len(scenarios), seed))]
    return list(run_jobs(_run_one_timed, jobs, workers, ray_address, ordered=True))


def run_episodes(
    scenarios: Sequence[Scenario],
    policy_factory: Callable[[Scenario], Sequence[Policy]],
    config: SimConfig | None = None,
    workers: int = 2,
    seed: int = 0,
    ray_address: str | None = None,
) -> list[EpisodeResult]:
    """Run every scenario (in order of the input) over ``workers`` processes (1: in this process) or on the
    Ray cluster at ``ray_address`` (hybrid_planner_ros.batch).

    Results are the same for any number of workers and either backend.
    """
    return [result for result, _ in run_timed_episodes(scenarios, policy_factory, config, workers, seed, ray_address)]
