"""hybrid-bench sim: episodes per minute of the core simulator, an ego and 2 opponents on the sampling planner.

Workload (fixed by --seed): the first ``--episodes`` scenarios of the randomized set (RandomSettings with
that seed and ``--duration`` seconds per episode), KINEMATIC tracking, EVALUATION collisions, every agent
replanning at 10 Hz with the sampling planner, the ego too with w_strat = 0 (the game step's own cost is hybrid-bench irp's).
The track and planner tables are built before timing. The episodes run as ``run_episodes`` runs them (same
seeds and results) over --workers processes, or on a Ray cluster with --ray ADDRESS (hybrid_planner_ros.batch):
episodes per minute is of the wall time of the whole set, and median / p95 / p99 are of each episode's own
wall time in its worker.
"""

from __future__ import annotations

import argparse
import time

from hybrid_planner_ros.tools.timing import summarize_ms


def bench_sim(args: argparse.Namespace) -> dict:
    """Time whole episodes; args (all optional): episodes (3), duration (10 s), workers (1), seed (0), track."""
    from hybrid_planner_ros.sim import (
        BaselinePolicyFactory,
        RandomSettings,
        SimConfig,
        cached_planner,
        cached_reference,
        cached_vehicle,
        randomized_scenarios,
        summarize,
    )
    from hybrid_planner_ros.sim.runner import run_timed_episodes

    episodes = int(getattr(args, "episodes", 3) or 3)
    duration = float(getattr(args, "duration", 10.0) or 10.0)
    workers = int(getattr(args, "workers", 1) or 1)
    seed = int(getattr(args, "seed", 0) or 0)
    track = getattr(args, "track", "YasMarina") or "YasMarina"
    ray_address = getattr(args, "ray", None)
    if episodes < 1 or duration <= 0.0 or workers < 1:
        raise ValueError(f"episodes and workers must be >= 1 and duration > 0, got {episodes}, {workers}, {duration}")

    ref, vehicle = cached_reference(track), cached_vehicle()
    factory = BaselinePolicyFactory()
    cached_planner(track, factory.planner_config())
    scenarios = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=episodes, duration_s=duration, seed=seed))
    config = SimConfig()
    n_agents = scenarios[0].n_agents
    out = {
        "name": "sim",
        "track": track,
        "episodes": episodes,
        "agents": n_agents,
        "duration_s": duration,
        "workers": workers,
        "backend": "ray" if ray_address else "local",
        "dt_s": config.dt_s,
        "replan_period_s": config.replan_period_s,
        "tracking": config.tracking.value,
    }
    start = time.perf_counter()
    timed = run_timed_episodes(scenarios, factory, config, workers=workers, seed=seed, ray_address=ray_address)
    wall_ms = (time.perf_counter() - start) * 1e3
    results = [r for r, _ in timed]
    out.update(summarize_ms([ms for _, ms in timed]))
    out.update({"wall_ms": round(wall_ms, 1), "per_episode_ms": round(wall_ms / episodes, 1)})
    episodes_per_minute = round(60_000.0 * episodes / wall_ms, 2)
    out["episodes_per_minute"] = episodes_per_minute
    planner_calls = episodes * n_agents * int(round(duration / config.replan_period_s))
    out["planner_calls"] = planner_calls
    out["sim_s_per_wall_s"] = round(episodes_per_minute * duration / 60.0, 2)
    out["metrics"] = summarize([r.metrics for r in results])
    return out
