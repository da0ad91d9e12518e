"""Ego collisions on the first N episodes of the randomized set, all cars on the baseline planner, per
opponent-prediction speed model (docs/simulator.md, "Why raceline is the default").

    .venv/bin/python scripts/compare_prediction.py --episodes 24
"""

import argparse
import json
import time
from dataclasses import replace

from hybrid_planner_ros.sim import (
    BaselinePolicyFactory,
    RandomSettings,
    cached_reference,
    cached_vehicle,
    load_sim_config,
    randomized_scenarios,
    run_episodes,
    summarize,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    ref, vehicle = cached_reference("YasMarina"), cached_vehicle()
    scenarios = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=200, n_opponents=2, duration_s=30.0, seed=0))[: args.episodes]
    base = load_sim_config(None)
    for model in ("constant", "raceline"):
        config = replace(base, prediction=replace(base.prediction, speed_model=model))
        start = time.perf_counter()
        results = run_episodes(scenarios, BaselinePolicyFactory(), config, workers=args.workers, seed=args.seed)
        summary = summarize([r.metrics for r in results])
        print(
            json.dumps(
                {
                    "speed_model": model,
                    "episodes": args.episodes,
                    "collisions": summary["collisions"],
                    "mean_dP": summary["mean_dP"],
                    "wall_s": round(time.perf_counter() - start, 1),
                }
            )
        )


if __name__ == "__main__":
    main()
