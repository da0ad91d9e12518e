"""hybrid-bench graph: a hybrid-race over the real nodes (separate processes, DDS on loopback), timed.

Runs `hybrid-race --duration D --no-record` (the shipped default: hybrid with the schedule, T1) in a domain
of its own and reports the start-up time (from launching hybrid-race to the simulator's first step, which
needs every node up, the track served and the model loaded), the episode's sim seconds per wall second
after that, the trajectory and strategy timeouts (which must be 0) and where a step's wall time goes (the
simulator's ``step_wall_ms``: publishing the states, planning the other cars while the graph plans the ego,
waiting for what is left of the state's answer, i.e. every hop and node behind it, and the core step; the
answer is the ego's trajectory at replanning steps and the IRP node's StrategyParams between them, key
``wait_for_trajectory``). For each node's CPU by function, run a race with
HYBRID_PROFILE_DIR set (docs/benchmarks.md, "graph").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def bench_graph(args: argparse.Namespace) -> dict:
    duration = float(getattr(args, "duration", 60.0) or 60.0)
    exe = Path(sys.executable).parent / "hybrid-race"
    with tempfile.TemporaryDirectory() as out:
        domain = str(100 + os.getpid() % 100)
        start = time.time()
        result = subprocess.run(
            [
                str(exe),
                "--duration",
                str(duration),
                "--no-record",
                "--out",
                out,
                "--domain-id",
                domain,
                "--seed",
                str(getattr(args, "seed", 0) or 0),
                "--track",
                getattr(args, "track", "YasMarina"),
            ],
            capture_output=True,
            text=True,
            timeout=duration * 10 + 300,
        )
        total = time.time() - start
        if result.returncode != 0:
            raise RuntimeError(f"hybrid-race failed: {result.stderr.strip()[-500:]}")
        summary = json.loads(next(Path(out).glob("race_*/summary.json")).read_text())
    episode_wall = float(summary["wall_s"])
    return {
        "name": "graph",
        "duration_s": duration,
        "startup_s": round(summary["first_step_unix_s"] - start, 2),
        # When the simulator reached each milestone of its start-up, from the launch: its process up (imports,
        # track, scenario), the managed nodes activated, every track built, the planner and the topics there,
        # every subscription matched; the first step follows after settle_s.
        "startup_milestones_s": {name: round(t - start, 2) for name, t in summary.get("startup_marks_unix_s", {}).items()},
        "episode_wall_s": episode_wall,
        "sim_s_per_wall_s": round(duration / episode_wall, 3),
        "total_wall_s": round(total, 1),
        "trajectory_timeouts": summary["trajectory_timeouts"],
        "strategy_timeouts": summary.get("strategy_timeouts", 0),
        "step_wall_ms": summary.get("step_wall_ms"),
        "planner": summary["race"]["guidance"],
        "scenario": summary["scenario"],
    }
