"""recorder as its own process: what was published comes back from the bag via rosbags and mcap_ros2."""

import signal
import subprocess
import time

import pytest
import rclpy
from builtin_interfaces.msg import Time
from hybrid_planner_msgs.msg import Trajectory, TrajectoryPoint
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

from conftest import executable
from hybrid_planner_ros.nodes.common import LATEST_QOS


def trajectory(i):
    msg = Trajectory(agent_id="ego", cost=float(i), n_candidates=1200, n_feasible=i)
    msg.header.stamp = Time(sec=i)
    msg.points = [TrajectoryPoint(t=0.1 * k, s=float(i + k), v=40.0) for k in range(30)]
    return msg


def record(tmp_path, stop_signal, extra=(), n=40):
    out = tmp_path / "bag"
    proc = subprocess.Popen(
        [executable("recorder"), "--ros-args", "-p", f"output:={out}", "-p", "topics:=[/traj]", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    rclpy.init()
    try:
        node = Node("recorder_test_publisher")
        pub = node.create_publisher(Trajectory, "/traj", LATEST_QOS)
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "recorder never subscribed"
            rclpy.spin_once(node, timeout_sec=0.1)
        sent = []
        for i in range(n):
            msg = trajectory(i)
            pub.publish(msg)
            sent.append(msg)
            time.sleep(0.02)
        time.sleep(1.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    proc.send_signal(stop_signal)
    output, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, output
    return out, sent, output


def read_rosbags(path):
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == "/traj"]
        assert conns and conns[0].msgtype == "hybrid_planner_msgs/msg/Trajectory"
        return [deserialize_message(raw, Trajectory) for _, _, raw in reader.messages(connections=conns)]


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_recorded_messages_equal_the_published_ones(tmp_path, stop_signal):
    out, sent, log = record(tmp_path, stop_signal)
    assert (out / "metadata.yaml").is_file(), log
    assert read_rosbags(out) == sent
    # Foxglove's reader decodes with the type definitions stored in the bag (ours included).
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(next(out.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = [msg for _, channel, _, msg in reader.iter_decoded_messages() if channel.topic == "/traj"]
    assert [m.n_feasible for m in decoded] == [m.n_feasible for m in sent]
    assert decoded[-1].points[29].s == pytest.approx(sent[-1].points[29].s)
    with Reader(out) as reader:
        qos = reader.connections[0].ext.offered_qos_profiles
        assert qos and qos[0].reliability.name == "RELIABLE"


def test_size_splits_are_complete_bags_in_order(tmp_path):
    out, sent, log = record(tmp_path, signal.SIGINT, extra=["-p", "split_max_mb:=0.004"], n=30)
    splits = sorted(tmp_path.glob("bag_*"))
    assert len(splits) > 1, log
    got = [m for split in splits for m in read_rosbags(split)]
    assert got == sent


def test_existing_output_is_refused(tmp_path):
    (tmp_path / "bag").mkdir()
    result = subprocess.run([executable("recorder"), "--ros-args", "-p", f"output:={tmp_path / 'bag'}"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1 and "exists already" in result.stderr and "Traceback" not in result.stderr


def test_sigkill_then_repair_loses_at_most_about_a_second(tmp_path):
    """Trajectories at 75 Hz for 4 s (3.2 kB each, 0.96 MB: less than one 1 MiB chunk, so without the
    recorder's flush every 0.5 s a SIGKILL would lose all of them); killed 0.2 s after the last one, the
    repaired bag holds all but at most 1 s of them, in order."""
    from hybrid_planner_ros.tools.bag_cli import main as bag_main

    out = tmp_path / "bag"
    proc = subprocess.Popen(
        [executable("recorder"), "--ros-args", "-p", f"output:={out}", "-p", "topics:=[/traj]"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    rate_hz = 75
    rclpy.init()
    try:
        node = Node("recorder_kill_publisher")
        # A deep reliable history: with depth 1 a recorder slowed by a busy machine misses messages, which is not
        # what this test measures (the loss of a SIGKILL).
        pub = node.create_publisher(Trajectory, "/traj", QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "recorder never subscribed"
            rclpy.spin_once(node, timeout_sec=0.1)
        sent = []
        start = time.monotonic()
        for i in range(4 * rate_hz):
            sent.append(trajectory(i))
            pub.publish(sent[-1])
            time.sleep(max(0.0, start + (i + 1) / rate_hz - time.monotonic()))
        time.sleep(0.2)
        proc.kill()
        proc.wait(timeout=10)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert not (out / "metadata.yaml").exists()
    # The unfinished bag is refused with a pointer to repair.
    assert bag_main(["info", str(out)]) == 2
    assert bag_main(["repair", str(out), str(tmp_path / "repaired")]) == 0
    got = read_rosbags(tmp_path / "repaired")
    assert len(got) >= len(sent) - rate_hz, f"lost {len(sent) - len(got)} of {len(sent)} messages (more than 1 s)"
    assert got == sent[: len(got)]


@pytest.mark.parametrize(
    "argument, fragment",
    [("flush_period_s:=-1.0", "flush_period_s"), ("discovery_period_s:=0.0", "discovery_period_s"), ("split_max_mb:=abc", "split_max_mb must be")],
)
def test_a_bad_recorder_parameter_is_one_line_and_exit_1(tmp_path, argument, fragment):
    result = subprocess.run(
        [executable("recorder"), "--ros-args", "-p", f"output:={tmp_path / 'bag'}", "-p", argument], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 1 and "Traceback" not in result.stderr and fragment in result.stderr, result.stderr
