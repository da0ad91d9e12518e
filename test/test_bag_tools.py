"""hybrid-bag info/export/plot and the bag_player node, on a bag written by our writer."""

import json
import subprocess
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from hybrid_planner_msgs.msg import Track, VehicleState, VehicleStateArray
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from conftest import executable
from hybrid_planner_ros.bag.writer import SplitBagWriter, TopicSpec, make_qos
from hybrid_planner_ros.nodes.common import LATCHED_QOS
from hybrid_planner_ros.nodes.conversions import reference_to_track_msg, s_to_stamp
from hybrid_planner_ros.tools.bag_cli import main as bag_main


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory, yas):
    """2 s of a fake race at 20 Hz: ego and one opponent driving along the race line, plus the track."""
    path = tmp_path_factory.mktemp("bags") / "race"
    writer = SplitBagWriter(path)
    writer.add_topic(TopicSpec("/track", "hybrid_planner_msgs/msg/Track", make_qos(True, True)))
    writer.add_topic(TopicSpec("/ego/state", "hybrid_planner_msgs/msg/VehicleState", make_qos(True, False)))
    writer.add_topic(TopicSpec("/opponents", "hybrid_planner_msgs/msg/VehicleStateArray", make_qos(True, False)))
    t0 = 1_000_000_000
    writer.write("/track", t0, serialize_message(reference_to_track_msg(yas, "map", Time(sec=1))))
    for k in range(40):
        t_ns = t0 + k * 50_000_000
        states = []
        for agent, s0 in (("ego", 100.0), ("opp1", 80.0)):
            s = s0 + 40.0 * k * 0.05
            x, y = yas.to_cartesian(np.array([s]), np.array([0.0]))
            msg = VehicleState(id=agent, v=40.0, s=s)
            msg.header.stamp = s_to_stamp(t_ns * 1e-9)
            msg.pose.position.x, msg.pose.position.y = float(x[0]), float(y[0])
            states.append(msg)
        writer.write("/ego/state", t_ns, serialize_message(states[0]))
        writer.write("/opponents", t_ns, serialize_message(VehicleStateArray(states=states[1:])))
    writer.close()
    return path


def test_info_reports_topics_counts_duration_and_rates(small_bag, capsys):
    assert bag_main(["info", str(small_bag)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["messages"] == 81
    assert info["topics"]["/ego/state"]["count"] == 40
    assert info["topics"]["/ego/state"]["type"] == "hybrid_planner_msgs/msg/VehicleState"
    assert info["duration_s"] == pytest.approx(1.95, abs=1e-6)
    assert info["topics"]["/opponents"]["rate_hz"] == pytest.approx(40 / 1.95, rel=1e-3)


def test_export_writes_one_csv_per_topic(small_bag, tmp_path):
    assert bag_main(["export", str(small_bag), str(tmp_path)]) == 0
    lines = (tmp_path / "ego__state.csv").read_text().splitlines()
    assert len(lines) == 41 and "pose.position.x" in lines[0] and lines[0].startswith("timestamp_ns")
    assert (tmp_path / "track.csv").is_file() and (tmp_path / "opponents.csv").is_file()


def test_plot_draws_the_race(small_bag, tmp_path):
    out = tmp_path / "race.png"
    assert bag_main(["plot", str(small_bag), str(out)]) == 0
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"


def test_foreign_and_missing_bags_are_clear_errors(tmp_path, capsys):
    assert bag_main(["info", str(tmp_path / "none")]) == 2
    assert "no such bag" in capsys.readouterr().err
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("hello")
    assert bag_main(["info", str(tmp_path / "foreign")]) == 2
    assert "not a finished rosbag2 bag" in capsys.readouterr().err
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    assert bag_main(["info", str(corrupt)]) == 2
    assert "cannot read bag" in capsys.readouterr().err


def test_bag_player_replays_messages_and_clock(small_bag):
    rclpy.init()
    try:
        node = Node("player_listener")
        states, clocks, tracks = [], [], []
        node.create_subscription(VehicleState, "/ego/state", states.append, QoSProfile(depth=100))
        node.create_subscription(Clock, "/clock", clocks.append, 10)
        node.create_subscription(Track, "/track", tracks.append, LATCHED_QOS)
        proc = subprocess.Popen([executable("bag_player"), "--ros-args", "-p", f"bag:={small_bag}", "-p", "rate:=2.0",
                                 "-p", "exclude_topics:=[/opponents]", "-p", "start_delay_s:=20.0"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 30
        while proc.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.05)
        output = proc.communicate(timeout=10)[0]
        assert proc.returncode == 0, output
        assert "end of bag: 41 messages published" in output
        assert tracks and tracks[0].name == "YasMarina"
        # Reliable with a deep queue: every state arrives, in order.
        assert len(states) == 40
        assert [m.s for m in states] == sorted(m.s for m in states)
        assert clocks and clocks[-1].clock.sec == 2 and clocks[-1].clock.nanosec == 950_000_000
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_bag_player_refuses_a_missing_bag(tmp_path):
    result = subprocess.run([executable("bag_player"), "--ros-args", "-p", f"bag:={tmp_path / 'nope'}"],
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 1 and "no such bag" in result.stderr and "Traceback" not in result.stderr
