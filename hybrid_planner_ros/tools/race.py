"""hybrid-race: run the node graph as separate processes on loopback and print a summary.

What runs today: track_server (the foundation). The simulator, planner, prediction and IRP nodes join the
graph as their issues land; until then this checks that the graph comes up and serves the track.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from hybrid_planner_ros.tools.launcher import NodeProcess, ProcessGroup, graph_environment


def wait_for_track(domain_id: int, timeout_s: float):
    """Subscribe (latched) to the track, race line and bounds; return the Track once all three are in, or None."""
    os.environ.update({k: v for k, v in graph_environment(domain_id).items() if k.startswith("ROS_")})
    import rclpy
    from hybrid_planner_msgs.msg import Track
    from nav_msgs.msg import Path
    from rclpy.node import Node
    from visualization_msgs.msg import MarkerArray

    from hybrid_planner_ros.nodes.common import LATCHED_QOS

    rclpy.init()
    try:
        node = Node("hybrid_race_probe")
        got = {}
        for topic, kind in (("track", Track), ("raceline", Path), ("track_bounds", MarkerArray)):
            node.create_subscription(kind, topic, lambda msg, topic=topic: got.setdefault(topic, msg), LATCHED_QOS)
        deadline = time.monotonic() + timeout_s
        while len(got) < 3 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        node.destroy_node()
        return got["track"] if len(got) == 3 else None
    finally:
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hybrid-race", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--track", default="YasMarina", help="vendored track name")
    parser.add_argument("--domain-id", type=int, default=57, help="ROS_DOMAIN_ID of the private graph")
    parser.add_argument("--out", default="bags", help="folder for the run's logs")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the track")
    args = parser.parse_args(argv)

    run_dir = Path(args.out) / time.strftime("race_%Y%m%d_%H%M%S")
    nodes = [NodeProcess("track_server", {"track_name": args.track})]
    start = time.monotonic()
    with ProcessGroup(nodes, args.domain_id, run_dir / "logs") as group:
        track = wait_for_track(args.domain_id, args.timeout)
        failures = group.failed()
        codes = group.stop()
    if failures or track is None:
        for line in failures or ["track_server published no track in time"]:
            print(f"hybrid-race: error: {line}", file=sys.stderr)
        print(f"hybrid-race: logs in {run_dir / 'logs'}", file=sys.stderr)
        return 1
    print(f"hybrid-race summary ({time.monotonic() - start:.1f} s wall)")
    print(f"  graph: {', '.join(n.executable for n in nodes)} (domain {args.domain_id}, loopback)")
    print(f"  track: {track.name}, {len(track.s)} samples, {track.length:.1f} m, frame '{track.header.frame_id}'")
    print(f"  node exit codes: {codes}")
    print(f"  logs: {run_dir / 'logs'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
