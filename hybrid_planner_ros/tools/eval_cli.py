"""hybrid-eval: reproduce the paper's evaluation (T1/T5 defences, Table II ablation, runtime) and the w_strat schedule.

    hybrid-eval scenarios   T1 and T5: baseline vs hybrid (and hybrid with the scenario's p_vel); Fig. 4-like PNGs
    hybrid-eval random      the randomized set: baseline vs hybrid (collisions, avg dP)
    hybrid-eval ablation    w_strat in {0, 1e2, 1e4, 1e6, 1e8} and {1, 10}, the schedule (and --extras); bootstrap CIs; runtime;
                            the scale of the cost terms
    hybrid-eval runtime     the runtime tables and histograms of the cached runs (runs what is missing)
    hybrid-eval contacts    who hit whom: every ego contact of the cached randomized-set runs by kind, fault and lap zone
    hybrid-eval study       the pre-registered comparison: baseline vs the shipped default, paired decision, who hit whom
                            (docs/evaluation.md; run it with --episodes 1000)
    hybrid-eval all         scenarios + ablation + contacts (everything above)
    hybrid-eval estimate    time a few episodes and project the wall time of `all`

Episodes run over --workers processes; every configuration's episodes are cached in
runs/eval/<track>-<set>/<config>.json and skipped when the settings match (see hybrid_planner_ros/eval/runner.py).
Outputs go to --out (docs/results; other tracks: docs/results/<track>), with the command and seed in
every file. See docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from hybrid_planner_ros.eval.commands import COMMANDS, DEFAULT_MODEL, Session, StudyError, say
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.threads import pin_threads


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybrid-eval", description=__doc__.split("\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n", 2)[2]
    )
    parser.add_argument("command", choices=sorted(COMMANDS))
    parser.add_argument("--track", default="YasMarina", help="vendored track name or centre-line CSV path (default YasMarina)")
    parser.add_argument("--seed", type=int, default=0, help="episode seeds (SeedSequence children) and bootstrap seed (default 0)")
    parser.add_argument(
        "--episodes",
        type=int,
        default=200,
        help="first N episodes of the randomized set; beyond its size in config/scenarios.yaml, a set of N (default 200)",
    )
    parser.add_argument("--duration", type=float, default=0.0, help="override every episode's duration [s] (0: the scenario's)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the episodes on the Ray cluster at ADDRESS (e.g. 10.0.0.5:6379 or auto) instead of local workers",
    )
    parser.add_argument(
        "--guidance",
        choices=("game", "fixed"),
        default="game",
        help="game: GameIRP with --model; fixed: FixedThetaIRP with --fixed-theta (preliminary)",
    )
    parser.add_argument("--model", default=DEFAULT_MODEL, help=f"game model file (default {DEFAULT_MODEL})")
    parser.add_argument(
        "--fixed-theta",
        type=float,
        nargs=4,
        default=[0.975, 0.65, 0.255, 0.5],
        metavar=("P_VEL", "P_AMP", "P_DECAY", "P_BLOCK"),
        help="theta of --guidance fixed (default: the middle of the Table I ranges)",
    )
    parser.add_argument(
        "--w-default",
        type=float,
        default=load_planner_config().w_strat,
        help="w_strat of the hybrid (T1/T5, random) and w_max of the schedule (default: planner.w_strat of config/sampling_planner.yaml)",
    )
    parser.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples (default 2000)")
    parser.add_argument(
        "--extras", action="store_true", help="also run the extra ablation rows (without it they are reported only when already cached)"
    )
    parser.add_argument("--only", default="", help="ablation/random: run only these comma-separated configurations, no report")
    parser.add_argument("--estimate-episodes", type=int, default=4, help="episodes per configuration timed by `estimate` (default 4)")
    parser.add_argument("--cache", default="runs/eval", help="cache folder (default runs/eval)")
    parser.add_argument("--out", default="docs/results", help="results folder (default docs/results; other tracks: <out>/<track>)")
    parser.add_argument("--force", action="store_true", help="rerun configurations even when cached")
    parser.add_argument(
        "--cached",
        action="store_true",
        help="ablation/random/study: run nothing, report the configurations whose cache is complete (the rest as not run)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    pin_threads(1)
    try:
        session = Session(args, argv)
        start = time.perf_counter()
        result = COMMANDS[args.command](session)
        say(f"{args.command}: done in {time.perf_counter() - start:.1f} s; results in {session.out}")
        print(json.dumps(result, default=str)[:4000])
    except (StudyError, FileNotFoundError) as err:
        print(f"hybrid-eval: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
