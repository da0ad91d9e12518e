"""docs/integration.md's "planner on a real car" commands, run as written, against a feeder that publishes
only what a racing stack has: the ego's Odometry and a tracker's PoseArray, on the wall clock."""

import os
import re
import shlex
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point, Pose, PoseArray
from hybrid_planner_msgs.msg import StrategyParams, Trajectory
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Header

from conftest import REPO, executable
from hybrid_planner_ros.nodes.common import LATEST_QOS
from hybrid_planner_ros.nodes.conversions import odometry_msg, yaw_to_quaternion
from hybrid_planner_ros.nodes import NODE_ENTRY_POINTS


def documented_commands() -> list[list[str]]:
    """The sh block under "## Example: the planner on a real car", one argv per command (comments dropped,
    continuation lines joined)."""
    text = (REPO / "docs" / "integration.md").read_text()
    block = re.search(r"## Example: the planner on a real car.*?```sh\n(.*?)```", text, re.S).group(1)
    commands = []
    for line in block.replace("\\\n", " ").splitlines():
        argv = shlex.split(line, comments=True)
        if argv:
            assert argv[0] in NODE_ENTRY_POINTS, f"docs/integration.md runs {argv[0]!r}, which is not one of our nodes"
            commands.append([executable(argv[0]), *argv[1:]])
    return commands


def remapped(commands, node: str, topic: str) -> str:
    """The topic a documented command remaps ``topic`` to (the test feeds and reads what the doc names)."""
    argv = next(c for c in commands if c[0].endswith("/" + node))
    return next(a.split(":=")[1] for a in argv if a.startswith(topic + ":="))


def test_the_documented_commands_plan_with_the_game_from_odometry_and_tracks(ref, tmp_path):
    commands = documented_commands()
    assert {c[0].rsplit("/", 1)[1] for c in commands} >= {
        "track_server",
        "opponent_adapter",
        "opponent_prediction",
        "irp_inference",
        "sampling_planner",
    }
    odom_topic = remapped(commands, "sampling_planner", "ego/odom")
    assert remapped(commands, "irp_inference", "ego/odom") == odom_topic
    tracks_topic = remapped(commands, "opponent_adapter", "tracks")
    trajectory_topic = remapped(commands, "sampling_planner", "trajectory")
    logs = [open(tmp_path / f"{k}.log", "w") for k in range(len(commands))]
    procs = [
        subprocess.Popen(argv, cwd=REPO, env=dict(os.environ), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        for argv, log in zip(commands, logs)
    ]
    rclpy.init()
    feeder = Node("stack_feeder")
    try:
        odom_pub = feeder.create_publisher(Odometry, odom_topic, LATEST_QOS)
        tracks_pub = feeder.create_publisher(PoseArray, tracks_topic, LATEST_QOS)
        trajectories, strategies = [], []
        feeder.create_subscription(Trajectory, trajectory_topic, trajectories.append, 100)
        feeder.create_subscription(StrategyParams, "strategy", strategies.append, 100)
        start = time.monotonic()
        # A faster car 30 m behind, left of the line, on the straight after s = 2000 m: it closes 4 m/s.
        s_ego, v_ego, gap, v_opp, d_opp = 2000.0, 40.0, -30.0, 44.0, 1.5
        deadline = start + 60.0

        def done():
            return any(not m.raceline_only for m in strategies) and any(m.strategy_cost > 0.0 for m in trajectories)

        while time.monotonic() < deadline and not done():
            t = time.monotonic() - start
            stamp = feeder.get_clock().now().to_msg()
            s = np.array([s_ego + v_ego * t, s_ego + gap + v_opp * t])
            x, y = ref.to_cartesian(s, np.array([0.0, d_opp]))
            yaw = ref.heading(s)
            odom_pub.publish(odometry_msg("ego", "map", stamp, x[0], y[0], yaw[0], v_ego))
            tracks_pub.publish(
                PoseArray(
                    header=Header(frame_id="map", stamp=stamp),
                    poses=[Pose(position=Point(x=float(x[1]), y=float(y[1])), orientation=yaw_to_quaternion(float(yaw[1])))],
                )
            )
            rclpy.spin_once(feeder, timeout_sec=0.02)
        failed = [
            (c[0], p.poll(), (tmp_path / f"{k}.log").read_text()[-2000:]) for k, (c, p) in enumerate(zip(commands, procs)) if p.poll() is not None
        ]
        assert not failed, failed
        assert trajectories, "no trajectory on the documented output topic"
        game = [m for m in strategies if not m.raceline_only]
        assert game, f"{len(strategies)} StrategyParams, every one raceline_only: the game never saw the opponent"
        assert any(m.strategy_cost > 0.0 for m in trajectories), "no trajectory carries a strategy cost"
        assert all(m.header.frame_id == "map" and len(m.points) == 30 for m in trajectories)
    finally:
        feeder.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for log in logs:
            log.close()


@pytest.mark.parametrize("node", ["sampling_planner", "irp_inference"])
def test_the_documented_commands_name_the_same_inputs(node):
    commands = documented_commands()
    assert (
        remapped(commands, node, "opponents")
        == remapped(commands, "opponent_prediction", "opponents")
        == remapped(commands, "opponent_adapter", "opponents")
    )
