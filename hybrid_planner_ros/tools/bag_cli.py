"""hybrid-bag: look into, export, plot and repair recorded races.

hybrid-bag info BAG                 topics, types, counts, duration, rates
hybrid-bag export BAG OUT_DIR       one CSV per topic (flattened fields)
hybrid-bag plot BAG OUT.png         driven paths with the race line, bounds and IRP
hybrid-bag repair BAG_OR_MCAP OUT   rewrite a killed recording (no summary/metadata) as a finished bag
hybrid-bag replan BAG               replan the recorded race with fresh nodes; compare with the recorded plans
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hybrid_planner_ros.bag.inspect import bag_info, export_csv
from hybrid_planner_ros.bag.reading import BagError, UndecodableMessage, repair_mcap
from hybrid_planner_ros.tools.race_plot import plot_race


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hybrid-bag", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="topics, types, counts, duration, rates (JSON)")
    p.add_argument("bag")
    p = sub.add_parser("export", help="one CSV per topic")
    p.add_argument("bag")
    p.add_argument("out_dir")
    p = sub.add_parser("plot", help="PNG of the driven paths")
    p.add_argument("bag")
    p.add_argument("out_png")
    p = sub.add_parser("repair", help="finish a killed recording")
    p.add_argument("source", help="bag folder or .mcap file without summary")
    p.add_argument("output", help="new bag folder")
    p = sub.add_parser("replan", help="replan a recorded race and compare the trajectories")
    p.add_argument("bag")
    p.add_argument("--settings", help="race summary.json with the planner settings (default: summary.json next to the bag, else <bag>.summary.json)")
    p.add_argument("--model", help="game model for the IRP (default: the race's)")
    p.add_argument("--tolerance", type=float, default=1e-6, help="largest position difference counted as equal [m]")
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            print(json.dumps(bag_info(args.bag), indent=2))
        elif args.command == "export":
            counts, skipped = export_csv(args.bag, args.out_dir)
            print(json.dumps({"out_dir": args.out_dir, "rows": counts, "skipped": skipped}, indent=2))
            if skipped:
                lost = ", ".join(f"{topic} ({v['messages']}: {v['reason']})" for topic, v in skipped.items())
                print(f"hybrid-bag: error: {args.bag}: not exported: {lost}", file=sys.stderr)
                return 1
        elif args.command == "plot":
            print(plot_race(args.bag, args.out_png))
        elif args.command == "repair":
            repaired = repair_mcap(args.source, args.output)
            print(
                json.dumps(
                    {
                        "source": str(repaired.source),
                        "output": str(repaired.output),
                        "messages": repaired.messages,
                        "topics": repaired.topics,
                        "stopped_early": repaired.stopped_early,
                        "skipped_topics": repaired.skipped_topics,
                    },
                    indent=2,
                )
            )
            if repaired.skipped_topics:
                print(f"hybrid-bag: warning: topics not recovered: {repaired.skipped_topics}", file=sys.stderr)
        elif args.command == "replan":
            from hybrid_planner_ros.tools.replan import race_settings, replan_bag

            planner_params, irp_params = race_settings(Path(args.bag), args.settings, args.model)
            report = replan_bag(args.bag, planner_params, irp_params, args.tolerance)
            print(json.dumps({**report, "planner": planner_params, "irp": irp_params}, indent=2))
            return 0 if report["identical_within_tolerance"] else 1
    except (BagError, FileExistsError, UndecodableMessage) as err:
        print(f"hybrid-bag: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
