"""hybrid-race: a race over the real node graph, every node its own process, on loopback with a domain of its own.

Starts track_server, recorder, opponent_prediction, irp_inference, sampling_planner (the ego), with --controller tracking_controller, and the
simulator (which owns /clock and drives the opponents with the baseline planner), waits for the episode,
stops everything with SIGINT, and prints a summary: positions, collisions, the IRP rate and the planner's
latency, both read back from the recorded bag. Writes under --out/race_<scenario>_<planner>_<time>/: the
bag (bag/), summary.json, race.png (driven paths, race line, IRP) and the node logs (logs/).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from hybrid_planner_ros.tools.graph import FLAG_CHOICES, RACE_OPTIONS, race_graph
from hybrid_planner_ros.tools.launcher import FIRST_DOMAIN_ID, LAST_DOMAIN_ID, DomainLease, ProcessGroup

# Options of the graph description that hybrid-race fills itself (the run folder decides where they go).
_RUN_FOLDER_OPTIONS = ("bag", "summary_file")


def bag_figures(bag: Path) -> dict:
    """IRP rate and planner latency from the recorded bag (sim time), and how many steps have a trajectory."""
    from hybrid_planner_ros.bag.reading import deserialize, read_messages

    clock, irp_stamps, traj_stamps, plan_ms, state_stamps, prediction_stamps = [], [], [], [], [], []
    topics_seen = set()
    for topic, msgtype, timestamp, raw in read_messages(bag):
        topics_seen.add(topic)
        if topic == "/clock":
            msg = deserialize(raw, msgtype)
            clock.append(msg.clock.sec + 1e-9 * msg.clock.nanosec)
        elif topic == "/irp":
            msg = deserialize(raw, msgtype)
            irp_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        elif topic == "/ego/trajectory":
            msg = deserialize(raw, msgtype)
            traj_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
            plan_ms.append(msg.planning_time_ms)
        elif topic == "/ego/state":
            msg = deserialize(raw, msgtype)
            state_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        elif topic == "/predictions":
            msg = deserialize(raw, msgtype)
            prediction_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    sim_span = (max(clock) - min(clock)) if len(clock) > 1 else 0.0
    irp = np.unique(np.round(irp_stamps, 6))
    states = np.unique(np.round(state_stamps, 6))
    with_traj = np.isin(states, np.unique(np.round(traj_stamps, 6)))
    planned = states[with_traj] if traj_stamps else states
    return {
        "sim_time_s": round(sim_span, 3),
        "irp_messages": len(irp_stamps),
        "irp_rate_hz": round((irp.size - 1) / (irp[-1] - irp[0]), 3) if irp.size > 1 else 0.0,
        "steps": int(states.size),
        "steps_with_trajectory": int(with_traj.sum()),
        "planner_ms_median": round(float(np.median(plan_ms)), 3) if plan_ms else None,
        "planner_ms_p95": round(float(np.percentile(plan_ms, 95)), 3) if plan_ms else None,
        # The planner answers each state within the same sim instant (lockstep): its latency in sim time is 0.
        "planner_latency_sim_s": 0.0 if plan_ms else None,
        # Lockstep inputs: every planned state should have the predictions and the IRP of its own instant; one
        # without them was planned on older ones or without them (degraded). None: the topic was not recorded.
        # (A planner with plan_period_s plans the replanning instants only; the states between are not counted.)
        "steps_without_predictions": _missing(planned, prediction_stamps) if "/predictions" in topics_seen else None,
        "steps_without_irp": _missing(planned, irp_stamps) if "/irp" in topics_seen else None,
    }


def _missing(states: np.ndarray, stamps: list[float]) -> int:
    """How many of the state stamps have no message of their own instant among ``stamps``."""
    return int((~np.isin(states, np.unique(np.round(stamps, 6)))).sum())


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """The graph description's options (tools/graph.py) as --options, plus what only a command line has."""
    parser = argparse.ArgumentParser(prog="hybrid-race", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for option in RACE_OPTIONS:
        if option.name in _RUN_FOLDER_OPTIONS:
            continue
        flag = "--" + option.name.replace("_", "-")
        if option.choices == FLAG_CHOICES:
            continue  # booleans below, as flags
        parser.add_argument(flag, default=option.default, choices=option.choices or None, help=option.help)
    parser.add_argument("--raceline-irp", action="store_true", help="hybrid ego with the race line as IRP (no model)")
    parser.add_argument(
        "--controller", action="store_true", help="drive the ego through the tracking_controller node (AckermannDriveStamped on ego/drive)"
    )
    parser.add_argument("--no-record", dest="record", action="store_false", help="do not record a bag")
    parser.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID of the private graph (default: one no other hybrid-race on this host holds, reported)",
    )
    parser.add_argument("--out", default="bags", help="folder for the run")
    parser.add_argument("--timeout", type=float, default=600.0, help="wall seconds to wait for the episode")
    return parser.parse_args(argv)


def race_options(args: argparse.Namespace, run_dir: Path) -> dict[str, str]:
    options = {o.name: getattr(args, o.name) for o in RACE_OPTIONS if o.name not in _RUN_FOLDER_OPTIONS and o.choices != FLAG_CHOICES}
    options.update(
        raceline_irp=str(args.raceline_irp).lower(),
        controller=str(args.controller).lower(),
        record=str(args.record).lower(),
        bag=str(run_dir / "bag"),
        summary_file=str(run_dir / "summary.json"),
    )
    return options


def main(argv: list[str] | None = None) -> int:
    args = parse_arguments(argv)
    track_label = Path(args.track).stem if args.track.endswith(".csv") else args.track
    run_dir = Path(args.out) / f"race_{args.scenario}_{args.planner}_{time.strftime('%Y%m%d_%H%M%S')}"
    try:
        nodes = race_graph(race_options(args, run_dir))
    except ValueError as err:
        print(f"hybrid-race: error: {err}", file=sys.stderr)
        return 2
    lease = None
    if args.domain_id is None:  # two races on one host must never see each other: a domain no other race holds
        try:
            lease = DomainLease(start=FIRST_DOMAIN_ID + os.getpid() % (LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1))
        except RuntimeError as err:
            print(f"hybrid-race: error: {err}; pass --domain-id", file=sys.stderr)
            return 2
        args.domain_id = lease.domain_id
    start = time.monotonic()
    # SIGTERM as Ctrl-C: either way every node gets SIGINT and the recorder closes the bag with its metadata.
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)
    with ProcessGroup(nodes, args.domain_id, run_dir / "logs") as group:
        try:
            code = group.wait_for("simulator", args.timeout)
        except KeyboardInterrupt:
            exit_codes = group.stop()
            name = _INTERRUPTED_BY.get("signal", "SIGINT")
            # What is there is kept: the bag (closed by the recorder on SIGINT), the logs, and a summary that says so.
            (run_dir / "summary.json").write_text(
                json.dumps(
                    {
                        "interrupted": True,
                        "signal": name,
                        "node_exit_codes": exit_codes,
                        "bag": str(run_dir / "bag") if args.record else None,
                        "domain_id": args.domain_id,
                        "wall_s": round(time.monotonic() - start, 1),
                    },
                    indent=2,
                )
                + "\n"
            )
            print(f"hybrid-race: interrupted by {name}; every node stopped {exit_codes}; logs, bag and summary.json in {run_dir}", file=sys.stderr)
            return 128 + int(getattr(signal, name))
        failures = group.failed()
        logged = group.logged_errors() if code != 0 or failures else []  # before stop: the other nodes' own reasons
        exit_codes = group.stop()
    if code != 0 or failures:
        for line in failures or [f"simulator did not finish (exit {code})"]:
            print(f"hybrid-race: error: {line}", file=sys.stderr)
        for line in logged:
            print(f"hybrid-race: logged: {line}", file=sys.stderr)
        print(f"hybrid-race: logs in {run_dir / 'logs'}", file=sys.stderr)
        return 1
    summary = json.loads((run_dir / "summary.json").read_text())
    metrics = summary["metrics"]
    report = {
        "run_dir": str(run_dir),
        "scenario": summary["scenario"],
        "planner": args.planner,
        "seed": int(args.seed),
        "guidance": guidance_text(args),
        "nodes": {n.executable: n.parameters for n in nodes if n.executable in ("sampling_planner", "irp_inference")},
        "wall_s": round(time.monotonic() - start, 1),
        "episode_wall_s": summary["wall_s"],
        "metrics": metrics,
        "node_exit_codes": exit_codes,
        "domain_id": args.domain_id,
    }
    if args.record:
        from hybrid_planner_ros.bag.reading import BagError
        from hybrid_planner_ros.tools.race_plot import plot_race

        report["bag"] = bag_figures(run_dir / "bag")
        try:
            report["plot"] = str(
                plot_race(
                    run_dir / "bag",
                    run_dir / "race.png",
                    title=f"{summary['scenario']} on {track_label}, {args.planner} ego: {report['guidance']} (seed {args.seed})",
                )
            )
        except BagError as err:  # e.g. --topics without the vehicle states
            report["plot"] = f"not made: {err}"
    (run_dir / "summary.json").write_text(json.dumps({**summary, "race": report}, indent=2) + "\n")
    ranks = f"ego P{metrics['start_rank'] + 1} -> P{metrics['end_rank'] + 1} (dP {metrics['delta_position']:+d})"
    print(
        f"hybrid-race: {summary['scenario']}, {args.planner} ego ({report['guidance']}), track: {track_label}, "
        f"{metrics['duration_s']:.1f} s sim in {report['wall_s']:.1f} s wall"
    )
    print(f"  positions: {ranks}; progress {', '.join(f'{a} {p:.0f} m' for a, p in zip(summary['agent_ids'], metrics['progress_m']))}")
    drive = f"; driven through tracking_controller, drive timeouts {summary['drive_timeouts']}" if "drive_timeouts" in summary else ""
    if summary.get("strategy_timeouts"):
        drive += f"; strategy timeouts {summary['strategy_timeouts']}"
    print(
        f"  collisions (ego): {metrics['ego_collision_events']}; min clearance {metrics['min_clearance_m']:.2f} m; "
        f"trajectory timeouts {summary['trajectory_timeouts']}{drive}"
    )
    if args.record:
        bag = report["bag"]
        print(
            f"  IRP rate {bag['irp_rate_hz']:.2f} Hz (sim time); trajectories for {bag['steps_with_trajectory']}/{bag['steps']} steps; "
            f"planner {bag['planner_ms_median']} ms median, {bag['planner_ms_p95']} ms p95 (wall), 0 s in sim time"
        )
        print(f"  bag: {run_dir / 'bag'}; plot: {report['plot']}")
        degraded = {name: bag[f"steps_without_{name}"] for name in ("predictions", "irp") if bag[f"steps_without_{name}"]}
        if args.planner == "baseline":
            degraded.pop("irp", None)  # the baseline does not use the IRP
        if degraded:
            report["degraded"] = degraded
            (run_dir / "summary.json").write_text(json.dumps({**summary, "race": report}, indent=2) + "\n")
            print("  DEGRADED: " + ", ".join(f"{n} of {bag['steps']} steps planned without the {k} of their instant" for k, n in degraded.items()))
    print(f"  node exit codes (after SIGINT): {exit_codes}; ROS_DOMAIN_ID {args.domain_id}")
    print(f"  summary: {run_dir / 'summary.json'}")
    return 0


_INTERRUPTED_BY: dict[str, str] = {}


def _interrupt(signum, frame) -> None:
    _INTERRUPTED_BY["signal"] = signal.Signals(signum).name
    raise KeyboardInterrupt


def guidance_text(args: argparse.Namespace) -> str:
    """'w_strat = 10 with the schedule, contact check over 1.5 s with the evasive pool at 1.2 s and the braking pool at
    17 m/s^2', 'w_strat = 0' (baseline), ...
    from the options and config/."""
    if args.planner == "baseline":
        return "w_strat = 0"
    from hybrid_planner_ros.planning.config import load_planner_config
    from hybrid_planner_ros.planning.schedule import load_schedule

    planner = load_planner_config()
    w = float(args.w_strat) if args.w_strat else planner.w_strat
    scheduled = (args.schedule == "on") if args.schedule else load_schedule().enabled
    irp = ", race-line IRP" if args.raceline_irp else ""
    # the ego's contact check is part of the shipped hybrid; the title says so, the baseline has none
    check = f", contact check over {planner.collision_horizon_s:g} s" if planner.collision_horizon_s > 0.0 else ""
    if check and planner.evasive_lateral_s > 0.0:
        check += f" with the evasive pool at {planner.evasive_lateral_s:g} s"
    if check and planner.evasive_brake_decel_mps2 > 0.0:
        check += f" {'and' if planner.evasive_lateral_s > 0.0 else 'with'} the braking pool at {planner.evasive_brake_decel_mps2:g} m/s^2"
    return f"w_strat = {w:g}{' with the schedule' if scheduled else ''}{irp}{check}"


if __name__ == "__main__":
    sys.exit(main())
