"""The planning cycle of this checkout against another one's candidate generation and fused evaluation, in one
process, alternating blocks (the host's speed drifts by up to 60 % between runs, so separate runs cannot
show a 15 % change).

    .venv/bin/python scripts/compare_cycle.py OTHER_CHECKOUT [TRACK] [--blocks 8] [--repeat 150]

OTHER_CHECKOUT is a checkout of this project (e.g. `git worktree add /tmp/old <commit>`): its
planning/candidates.py and planning/fused.py are loaded under other names and swapped into this checkout's
planner; everything else (input checks, selection, the chosen trajectory's pose) is this checkout's. Prints
the choice and cost of both, then the median of each block and the ratio this / other per block.
"""

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

from hybrid_planner_ros.planning import planner
from hybrid_planner_ros.tools.bench_planner import planner_scenario
from hybrid_planner_ros.tools.timing import time_it


def load_module(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        sys.exit(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", type=Path)
    parser.add_argument("track", nargs="?", default="YasMarina")
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=150)
    args = parser.parse_args()
    source = args.other / "hybrid_planner_ros" / "planning"
    other_candidates = load_module("other_candidates", source / "candidates.py")
    other_fused = load_module("other_fused", source / "fused.py")
    other_fused.warm_up()
    variants = {
        "other": (other_candidates.generate_candidates, other_fused.fused_evaluation),
        "this": (planner.generate_candidates, planner.fused_evaluation),
    }
    scenario = planner_scenario(args.track, 0)
    for name, (generate, evaluate) in variants.items():
        planner.generate_candidates, planner.fused_evaluation = generate, evaluate
        result = scenario.cycle()
        print(f"{name}: chosen {result.index}, cost {result.cost:.12g}, feasible {result.counts.feasible}")
    blocks: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.blocks):
        for name, (generate, evaluate) in variants.items():
            planner.generate_candidates, planner.fused_evaluation = generate, evaluate
            blocks[name].append(time_it(scenario.cycle, args.repeat, 20)["median_ms"])
    for name, values in blocks.items():
        print(f"{name}: block medians {np.round(values, 3).tolist()} ms, median {np.median(values):.3f} ms")
    print("this / other per block:", np.round(np.array(blocks["this"]) / np.array(blocks["other"]), 3).tolist())


if __name__ == "__main__":
    main()
