"""How much batching the three cars' plans into one call could save at most (the speed issue's item "plan all
cars of a simulated episode in one batched call"): per plan call, the CPU inside the compiled kernels against
the whole call, on `hybrid-bench sim`'s workload (the first 4 episodes of 30 s, every car on the published
planner), one process and one worker, in thread CPU time. Batching leaves the kernels' work as it is; what it
could remove is at most the Python around them in two of the three calls, printed as a share of the episode.

    .venv/bin/python scripts/batch_ceiling.py [TRACK]
"""

import sys
import time

from hybrid_planner_ros.planning import candidates, fused, planner
from hybrid_planner_ros.sim import (
    BaselinePolicyFactory,
    RandomSettings,
    SimConfig,
    cached_planner,
    cached_reference,
    cached_vehicle,
    randomized_scenarios,
)
from hybrid_planner_ros.sim.runner import run_timed_episodes

# The compiled calls of a planning cycle, by module (generation, proximity factors, evaluation, contact check).
KERNELS = (
    (candidates, "_lookup_grid"),
    (candidates, "_lateral_profiles"),
    (fused, "evaluate_pool"),
    (fused, "proximity_factors"),
    (fused, "contact_pool"),
)
cpu_s = {"kernels": 0.0, "plans": 0.0}
plan_calls = [0]


def timed(function, bucket: str):
    def call(*args, **kwargs):
        start = time.thread_time()
        result = function(*args, **kwargs)
        cpu_s[bucket] += time.thread_time() - start
        return result

    return call


def main() -> None:
    for module, name in KERNELS:
        setattr(module, name, timed(getattr(module, name), "kernels"))
    plan = timed(planner.SamplingPlanner.plan, "plans")

    def counted_plan(*args, **kwargs):
        plan_calls[0] += 1
        return plan(*args, **kwargs)

    planner.SamplingPlanner.plan = counted_plan  # type: ignore[method-assign]
    track = sys.argv[1] if len(sys.argv) > 1 else "YasMarina"
    ref, vehicle = cached_reference(track), cached_vehicle()
    factory = BaselinePolicyFactory()
    cached_planner(track, factory.planner_config())
    scenarios = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=4, duration_s=30.0, seed=0))
    run_timed_episodes(scenarios[:1], factory, SimConfig(), workers=1, seed=0)  # compiled and cached before the timing
    cpu_s.update(kernels=0.0, plans=0.0)
    plan_calls[0] = 0
    start = time.thread_time()
    run_timed_episodes(scenarios, factory, SimConfig(), workers=1, seed=0)
    episodes_cpu = time.thread_time() - start
    n = plan_calls[0]
    outside = cpu_s["plans"] - cpu_s["kernels"]
    print(
        f"4 episodes: {episodes_cpu:.2f} s CPU; {n} plan calls, {cpu_s['plans'] / n * 1e3:.3f} ms each, "
        f"{cpu_s['kernels'] / n * 1e3:.3f} ms in kernels"
    )
    print(f"planning {cpu_s['plans'] / episodes_cpu:.3f} of the episodes' CPU, outside the kernels {outside / cpu_s['plans']:.3f} of it")
    print(f"at most saved by one call for three cars (two calls' Python gone): {2 / 3 * outside / episodes_cpu:.3f} of the episodes' CPU")


if __name__ == "__main__":
    main()
