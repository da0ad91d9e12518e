"""hybrid-bench <name>: micro-benchmarks, one JSON object on stdout per run.

Every entry warms up, then times ``--repeat`` runs on one thread (torch and BLAS pinned to one thread
unless --threads is given) and reports name, n, median_ms, p95_ms, p99_ms and its workload size.
``graph`` instead times one hybrid-race over the real nodes (start-up, sim seconds per wall second).
Every entry also reports ``host_probe_ms``: two fixed workloads timed before and after it (tools/timing.host_probe),
which tell a slow phase of a shared host from a slower code.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from hybrid_planner_ros.threads import pin_threads
from hybrid_planner_ros.tools.timing import host_probe, time_it


def bench_track(args: argparse.Namespace) -> dict:
    """Cartesian -> Frenet of ``--points`` points spread over the whole track, inside the bounds."""
    from hybrid_planner_ros.track import load_track

    ref = load_track(args.track)
    rng = np.random.default_rng(args.seed)
    s = rng.uniform(0.0, ref.length_m, args.points)
    left = rng.uniform(size=args.points) < 0.5
    d = np.where(left, ref.interp(ref.w_left_m, s), -ref.interp(ref.w_right_m, s)) * rng.uniform(0.0, 1.0, args.points)
    x, y = ref.to_cartesian(s, d)
    hint = s + rng.uniform(-5.0, 5.0, args.points)
    result = {"name": "track", "track": args.track, "points": args.points, "mode": "with_hint" if args.hint else "no_hint"}
    result.update(time_it(lambda: ref.to_frenet(x, y, s_hint_m=hint if args.hint else None), args.repeat, args.warmup))
    s2, d2 = ref.to_frenet(x, y, s_hint_m=hint if args.hint else None)
    xr, yr = ref.to_cartesian(s2, d2)
    result["max_roundtrip_error_m"] = float(np.max(np.hypot(xr - x, yr - y)))
    return result


def bench_planner(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.tools.bench_planner import bench_planner as run

    return run(args)


def bench_sim(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.tools.bench_sim import bench_sim as run

    return run(args)


def bench_irp(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.tools.bench_irp import bench_irp as run

    return run(args)


def bench_graph(args: argparse.Namespace) -> dict:
    from hybrid_planner_ros.tools.bench_graph import bench_graph as run

    return run(args)


BENCHES = {"track": bench_track, "planner": bench_planner, "sim": bench_sim, "irp": bench_irp, "graph": bench_graph}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hybrid-bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", choices=sorted(BENCHES), help="benchmark to run")
    parser.add_argument("--repeat", type=int, default=50, help="timed repetitions")
    parser.add_argument("--warmup", type=int, default=5, help="untimed repetitions first")
    parser.add_argument("--threads", type=int, default=1, help="threads for numpy/torch")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--track", default="YasMarina")
    parser.add_argument("--points", type=int, default=100_000, help="track: points converted per run")
    parser.add_argument("--hint", action="store_true", help="track: pass a hint s within 5 m of the truth")
    parser.add_argument("--episodes", type=int, default=3, help="sim: episodes to run")
    parser.add_argument("--duration", type=float, default=10.0, help="sim, graph: episode length [s]")
    parser.add_argument("--workers", type=int, default=1, help="sim: parallel processes")
    parser.add_argument("--ray", metavar="ADDRESS", default=None, help="sim: run the episodes on the Ray cluster at ADDRESS instead")
    parser.add_argument(
        "--irp-backend",
        choices=("compiled", "numpy", "torch"),
        default=None,
        help="irp: the ascent's backend (default: config/irp_inference.yaml's ascent.backend)",
    )
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.warmup < 0:
        parser.error("--repeat must be >= 1 and --warmup >= 0")
    pin_threads(args.threads, override=True)
    probe_before = host_probe()
    result = BENCHES[args.name](args)
    result["threads"] = args.threads
    # The host's speed around the run: on a shared host the same code can run 1.5-2x slower for minutes.
    result["host_probe_ms"] = {"before": probe_before, "after": host_probe()}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
