"""hybrid-race: a race over the real node graph, every node its own process, on loopback with a domain of its own.

Starts track_server, recorder, opponent_prediction, irp_inference, sampling_planner (the ego) and the
simulator (which owns /clock and drives the opponents with the baseline planner), waits for the episode,
stops everything with SIGINT, and prints a summary: positions, collisions, the IRP rate and the planner's
latency, both read back from the recorded bag. Writes under --out/race_<scenario>_<planner>_<time>/: the
bag (bag/), summary.json, race.png (driven paths, race line, IRP) and the node logs (logs/).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from hybrid_planner_ros.paths import default_model_path
from hybrid_planner_ros.tools.launcher import NodeProcess, ProcessGroup

DEFAULT_W_STRAT = 10.0  # J_strat and the velocity term are of one size here (docs/planner.md, "Scale"; docs/evaluation.md)


def race_nodes(args: argparse.Namespace, run_dir: Path) -> list[NodeProcess]:
    hybrid = args.planner == "hybrid"
    raceline_only = not hybrid or args.raceline_irp or not Path(args.model).is_file()
    sim_time = {"use_sim_time": True}
    nodes = [NodeProcess("track_server", {"track_name": args.track})]
    if args.record:
        topics = {"topics": "[" + ", ".join(args.topics) + "]"} if args.topics else {}
        nodes.append(NodeProcess("recorder", {**sim_time, "output": str(run_dir / "bag"), **topics}))
    nodes += [
        NodeProcess("opponent_prediction", sim_time),
        NodeProcess("irp_inference", {**sim_time, "sync_state": True, "raceline_only": raceline_only,
                                      **({} if raceline_only else {"model_file": args.model})}),
        NodeProcess("sampling_planner", {**sim_time, "w_strat": float(args.w_strat if hybrid else 0.0), "p_vel": args.ego_p_vel,
                                         "use_strategy_speed": hybrid, "wait_for_predictions_s": 1.0, "wait_for_irp_s": 1.0 if hybrid else 0.0},
                    remaps={"trajectory": "ego/trajectory", "trajectory_path": "ego/trajectory_path"}),
        NodeProcess("simulator", {"scenario": args.scenario, "episode_index": args.episode_index, "track_name": args.track,
                                  "seed": args.seed, "duration_s": args.duration, "summary_file": str(run_dir / "summary.json"),
                                  "wait_for_topics": "irp,strategy,predictions"}),
    ]
    return nodes


def bag_figures(bag: Path) -> dict:
    """IRP rate and planner latency from the recorded bag (sim time), and how many steps have a trajectory."""
    from hybrid_planner_ros.bag.reading import deserialize, read_messages

    clock, irp_stamps, traj_stamps, plan_ms, state_stamps = [], [], [], [], []
    for topic, msgtype, timestamp, raw in read_messages(bag):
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
    sim_span = (max(clock) - min(clock)) if len(clock) > 1 else 0.0
    irp = np.unique(np.round(irp_stamps, 6))
    states = np.unique(np.round(state_stamps, 6))
    with_traj = np.isin(states, np.unique(np.round(traj_stamps, 6)))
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
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hybrid-race", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="T1", choices=["T1", "T5", "random"])
    parser.add_argument("--episode-index", type=int, default=0, help="with --scenario random: which episode of the set")
    parser.add_argument("--planner", default="hybrid", choices=["hybrid", "baseline"], help="the ego's planner")
    parser.add_argument("--w-strat", type=float, default=DEFAULT_W_STRAT, help="weight of J_strat for the hybrid ego")
    parser.add_argument("--ego-p-vel", type=float, default=0.0, help="ego speed scale when the IRP carries none; 0 = the scenario's")
    parser.add_argument("--duration", type=float, default=0.0, help="episode length [s]; 0 = the scenario's")
    parser.add_argument("--track", default="YasMarina")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model", default=str(default_model_path()), help="game model for the hybrid ego")
    parser.add_argument("--raceline-irp", action="store_true", help="hybrid ego with the race line as IRP (no model)")
    parser.add_argument("--no-record", dest="record", action="store_false", help="do not record a bag")
    parser.add_argument("--topics", nargs="+", help="record only these topics (default: all)")
    parser.add_argument("--domain-id", type=int, default=57, help="ROS_DOMAIN_ID of the private graph")
    parser.add_argument("--out", default="bags", help="folder for the run")
    parser.add_argument("--timeout", type=float, default=600.0, help="wall seconds to wait for the episode")
    args = parser.parse_args(argv)
    if args.w_strat < 0 or args.ego_p_vel < 0:
        parser.error("--w-strat and --ego-p-vel must be >= 0")
    if args.ego_p_vel == 0:
        from hybrid_planner_ros.sim.episodes import build_scenario
        from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle

        try:
            scenario = build_scenario(args.scenario, cached_reference(args.track), cached_vehicle(), args.episode_index, args.duration)
        except ValueError as err:
            parser.error(str(err))
        args.ego_p_vel = scenario.p_vel[0]

    run_dir = Path(args.out) / f"race_{args.scenario}_{args.planner}_{time.strftime('%Y%m%d_%H%M%S')}"
    nodes = race_nodes(args, run_dir)
    start = time.monotonic()
    with ProcessGroup(nodes, args.domain_id, run_dir / "logs") as group:
        code = group.wait_for("simulator", args.timeout)
        failures = group.failed()
        exit_codes = group.stop()
    if code != 0 or failures:
        for line in failures or [f"simulator did not finish (exit {code})"]:
            print(f"hybrid-race: error: {line}", file=sys.stderr)
        print(f"hybrid-race: logs in {run_dir / 'logs'}", file=sys.stderr)
        return 1
    summary = json.loads((run_dir / "summary.json").read_text())
    metrics = summary["metrics"]
    report = {"run_dir": str(run_dir), "scenario": summary["scenario"], "planner": args.planner, "seed": args.seed,
              "nodes": {n.executable: n.parameters for n in nodes if n.executable in ("sampling_planner", "irp_inference")},
              "wall_s": round(time.monotonic() - start, 1), "episode_wall_s": summary["wall_s"], "metrics": metrics,
              "node_exit_codes": exit_codes}
    if args.record:
        from hybrid_planner_ros.tools.bag_cli import plot_race

        report["bag"] = bag_figures(run_dir / "bag")
        report["plot"] = str(plot_race(run_dir / "bag", run_dir / "race.png",
                                       title=f"{summary['scenario']}, {args.planner} ego (seed {args.seed})"))
    (run_dir / "summary.json").write_text(json.dumps({**summary, "race": report}, indent=2) + "\n")
    ranks = f"ego P{metrics['start_rank'] + 1} -> P{metrics['end_rank'] + 1} (dP {metrics['delta_position']:+d})"
    print(f"hybrid-race: {summary['scenario']}, {args.planner} ego, track: {args.track}, {metrics['duration_s']:.1f} s sim in {report['wall_s']:.1f} s wall")
    print(f"  positions: {ranks}; progress {', '.join(f'{a} {p:.0f} m' for a, p in zip(summary['agent_ids'], metrics['progress_m']))}")
    print(f"  collisions (ego): {metrics['ego_collision_events']}; min clearance {metrics['min_clearance_m']:.2f} m; "
          f"trajectory timeouts {summary['trajectory_timeouts']}")
    if args.record:
        bag = report["bag"]
        print(f"  IRP rate {bag['irp_rate_hz']:.2f} Hz (sim time); trajectories for {bag['steps_with_trajectory']}/{bag['steps']} steps; "
              f"planner {bag['planner_ms_median']} ms median, {bag['planner_ms_p95']} ms p95 (wall), 0 s in sim time")
        print(f"  bag: {run_dir / 'bag'}; plot: {report['plot']}")
    print(f"  node exit codes (after SIGINT): {exit_codes}")
    print(f"  summary: {run_dir / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
