"""The planning cycle of this checkout against another checkout's, in alternating blocks (the host's speed
drifts by up to 60 % between runs, so separate runs cannot show a 15 % change).

    .venv/bin/python scripts/compare_cycle.py OTHER_CHECKOUT [TRACK] [--blocks 8] [--repeat 150]

OTHER_CHECKOUT is a checkout of this project (e.g. `git worktree add /tmp/old <commit>`). Two worker
processes, one importing each checkout (PYTHONPATH), build `hybrid-bench planner`'s scenario and wait; the
parent then has them time one block of --repeat cycles each in turn (never both at once), so the two see
the same phases of the host. Prints the choice and cost of both, then the median of each block and the
ratio this / other per block.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

WORKER = """
import json, sys
from hybrid_planner_ros.tools.bench_planner import planner_scenario
from hybrid_planner_ros.tools.timing import time_it
scenario = planner_scenario(sys.argv[1], 0)
result = scenario.cycle()
print(json.dumps({"index": int(result.index), "cost": float(result.cost), "feasible": int(result.counts.feasible)}), flush=True)
for line in sys.stdin:
    print(json.dumps(time_it(scenario.cycle, int(line), 20)["median_ms"]), flush=True)
"""


def start(checkout: Path, track: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    return subprocess.Popen([sys.executable, "-c", WORKER, track], cwd=checkout, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def ask(worker: subprocess.Popen, line: str | None = None):
    assert worker.stdin is not None and worker.stdout is not None
    if line is not None:
        worker.stdin.write(line + "\n")
        worker.stdin.flush()
    return json.loads(worker.stdout.readline())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", type=Path)
    parser.add_argument("track", nargs="?", default="YasMarina")
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=150)
    args = parser.parse_args()
    workers = {"other": start(args.other.resolve(), args.track), "this": start(Path(__file__).resolve().parents[1], args.track)}
    try:
        for name, worker in workers.items():
            print(f"{name}: {ask(worker)}")
        blocks: dict[str, list[float]] = {name: [] for name in workers}
        for _ in range(args.blocks):
            for name, worker in workers.items():
                blocks[name].append(ask(worker, str(args.repeat)))
    finally:
        for worker in workers.values():
            if worker.stdin is not None:
                worker.stdin.close()
            worker.wait()
    for name, values in blocks.items():
        print(f"{name}: block medians {np.round(values, 3).tolist()} ms, median {np.median(values):.3f} ms")
    print("this / other per block:", np.round(np.array(blocks["this"]) / np.array(blocks["other"]), 3).tolist())


if __name__ == "__main__":
    main()
