"""Where the planner's cycle goes (docs/planner.md, section 6): the medians of the whole cycle and of its parts
on `hybrid-bench planner`'s scenario (seed 0), then each part's shares by function (cProfile).

    .venv/bin/python scripts/planner_breakdown.py
"""

import cProfile
import pstats

from hybrid_planner_ros.planning.candidates import generate_candidates
from hybrid_planner_ros.planning.fused import fused_evaluation
from hybrid_planner_ros.tools.timing import time_it
from hybrid_planner_ros.tools.bench_planner import planner_scenario


def median_ms(func, n=400):
    return time_it(func, n, 30)["median_ms"]


def shares(func, title, n=500, top=8):
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(n):
        func()
    profile.disable()
    stats = pstats.Stats(profile)
    rows = sorted(((v[2], k) for k, v in stats.stats.items()), reverse=True)[:top]
    print(f"{title} (shares of its own time by function, cProfile):")
    for seconds, (file, line, name) in rows:
        print(f"  {100.0 * seconds / stats.total_tt:5.1f} %  {name} ({file.split('/')[-1]}:{line})")


scenario = planner_scenario("YasMarina", 0)
planner = scenario.planner


def generate():
    return generate_candidates(planner.tables, planner.vehicle, planner.config, scenario.state, 1.0, kinematics=False)


candidates = generate()


def evaluate():  # as the planner asks first: the costs of the candidates that pass the checks only
    config = planner.config
    return fused_evaluation(
        candidates, planner.vehicle, config, planner.tables.length_m, scenario.predictions, scenario.irp, 1.0, 100.0, all_costs=False
    )


total, gen, ev = median_ms(scenario.cycle), median_ms(generate), median_ms(evaluate)
print(
    f"cycle {total:.3f} ms; generate {gen:.3f}; fused_evaluation {ev:.3f}; the rest (input checks, selection, the chosen "
    f"trajectory's pose) {total - gen - ev:.3f}"
)
shares(evaluate, "fused_evaluation")
shares(generate, "generate")
