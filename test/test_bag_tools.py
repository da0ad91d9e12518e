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


def test_race_rows_and_the_gap_panel(small_bag, yas):
    from hybrid_planner_ros.tools.race_plot import nearest_gap, race_paths

    paths = race_paths(small_bag)["paths"]
    ego, opp = paths["ego"], paths["opp1"]
    assert ego.shape == (40, 6) and np.all(ego[:, 3] == 40.0)  # t, x, y, v, s, d
    assert np.all(np.isnan(ego[:, 4]))  # no exact Frenet state recorded: the plot projects the pose
    s_ego, _ = yas.to_frenet(ego[:, 1], ego[:, 2])
    s_opp, _ = yas.to_frenet(opp[:, 1], opp[:, 2])
    np.testing.assert_allclose(nearest_gap(ego[:, 0], s_ego, [(opp[:, 0], s_opp)], yas.length_m), -20.0, atol=0.05)
    # across the finish line: 10 m ahead, not a lap behind
    assert nearest_gap(np.array([0.0]), np.array([yas.length_m - 4.0]), [(np.array([0.0, 1.0]), np.array([6.0, 7.0]))], yas.length_m)[
        0
    ] == pytest.approx(10.0)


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
        from tf2_msgs.msg import TFMessage

        states, clocks, tracks, transforms = [], [], [], []
        node.create_subscription(VehicleState, "/ego/state", states.append, QoSProfile(depth=100))
        node.create_subscription(TFMessage, "/tf", lambda m: transforms.extend(m.transforms), QoSProfile(depth=100))
        node.create_subscription(Clock, "/clock", clocks.append, 10)
        node.create_subscription(Track, "/track", tracks.append, LATCHED_QOS)
        proc = subprocess.Popen(
            [
                executable("bag_player"),
                "--ros-args",
                "-p",
                f"bag:={small_bag}",
                "-p",
                "rate:=2.0",
                "-p",
                "exclude_topics:=[/opponents]",
                "-p",
                "start_delay_s:=20.0",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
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
        # The bag has no /tf: map -> ego/base_link from each replayed state (the opponents were excluded)
        assert [(t.header.frame_id, t.child_frame_id) for t in transforms] == [("map", "ego/base_link")] * 40
        assert [(t.transform.translation.x, t.transform.translation.y) for t in transforms] == [
            (m.pose.position.x, m.pose.position.y) for m in states
        ]
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_bag_player_refuses_a_missing_bag(tmp_path):
    result = subprocess.run([executable("bag_player"), "--ros-args", "-p", f"bag:={tmp_path / 'nope'}"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1 and "no such bag" in result.stderr and "Traceback" not in result.stderr


# -- bad bags: one line and a non-zero code, nothing lost that can be kept -----------------------------------

CUSTOM_TYPE = "other_pkg/msg/Gauge"  # a type this project does not know


@pytest.fixture(scope="module")
def faulty_bag(tmp_path_factory):
    """Ten good states, one state whose data is cut short, and a topic of a type foreign to this project."""
    from rosbags.typesys import get_types_from_msg

    from hybrid_planner_ros.bag.typestore import typestore_with

    store = typestore_with(get_types_from_msg("float64 level\nstring unit", CUSTOM_TYPE))
    path = tmp_path_factory.mktemp("faulty") / "bag"
    writer = SplitBagWriter(path, typestore=store)
    writer.add_topic(TopicSpec("/ego/state", "hybrid_planner_msgs/msg/VehicleState", make_qos(True, False)))
    writer.add_topic(TopicSpec("/gauge", CUSTOM_TYPE, make_qos(True, False)))
    gauge_class = store.types[CUSTOM_TYPE]
    for k in range(10):
        writer.write("/ego/state", 1_000_000_000 + k * 50_000_000, serialize_message(VehicleState(id="ego", v=40.0, s=float(k))))
        writer.write("/gauge", 1_000_000_000 + k * 50_000_000, bytes(store.serialize_cdr(gauge_class(level=float(k), unit="bar"), CUSTOM_TYPE)))
    good = serialize_message(VehicleState(id="ego", v=40.0, s=99.0))
    writer.write("/ego/state", 1_600_000_000, good[: len(good) // 3])
    writer.close()
    return path


def test_export_keeps_what_decodes_and_says_what_it_skipped(faulty_bag, tmp_path, capsys):
    assert bag_main(["export", str(faulty_bag), str(tmp_path / "csv")]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["rows"] == {"/ego/state": 10}
    assert out["skipped"]["/ego/state"]["messages"] == 1 and "damaged data" in out["skipped"]["/ego/state"]["reason"]
    assert out["skipped"]["/gauge"]["messages"] == 10 and "not known" in out["skipped"]["/gauge"]["reason"]
    assert len((tmp_path / "csv" / "ego__state.csv").read_text().splitlines()) == 11


def test_repair_keeps_a_foreign_type_from_the_files_schema(faulty_bag, tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    data = next(faulty_bag.glob("*.mcap")).read_bytes()
    cut.write_bytes(data[: len(data) - 200])  # summary and footer gone, as after a SIGKILL
    assert bag_main(["repair", str(cut), str(tmp_path / "fixed")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["topics"] == {"/ego/state": 11, "/gauge": 10} and report["skipped_topics"] == {}
    from hybrid_planner_ros.bag.reading import open_reader

    reader = open_reader(tmp_path / "fixed")
    assert {c.topic: c.msgtype for c in reader.connections}["/gauge"] == CUSTOM_TYPE
    reader.close()


def test_repair_that_recovers_nothing_fails_and_writes_nothing(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    assert bag_main(["repair", str(junk), str(tmp_path / "out")]) == 2
    assert "no message could be recovered" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_cut_off_finished_bag_points_to_repair(faulty_bag, tmp_path, capsys):
    import shutil

    bag = tmp_path / "bag"
    shutil.copytree(faulty_bag, bag)
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) - 100])
    assert bag_main(["info", str(bag)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "hybrid-bag repair" in err


def test_bag_player_skips_damaged_messages_and_exits_1(faulty_bag):
    result = subprocess.run(
        [
            executable("bag_player"),
            "--ros-args",
            "-p",
            f"bag:={faulty_bag}",
            "-p",
            "rate:=5.0",
            "-p",
            "include_topics:=[/ego/state]",
            "-p",
            "linger_s:=0.1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "end of bag: 10 messages published, 1 damaged messages not published" in output and "Traceback" not in output


@pytest.mark.parametrize("planned", [None, (0, 2, 3, 4, 6, 8)])
def test_race_figures_count_states_planned_without_their_instants_inputs(tmp_path, planned):
    """hybrid-race's degraded report: a planned state whose predictions or IRP of the same instant are missing
    (every state without recorded trajectories; with them, the states that have one: a planner with
    plan_period_s plans the replanning instants only)."""
    from hybrid_planner_msgs.msg import PredictionArray, Trajectory
    from nav_msgs.msg import Path as PathMsg

    from hybrid_planner_ros.tools.race import bag_figures

    writer = SplitBagWriter(tmp_path / "bag")
    writer.add_topic(TopicSpec("/ego/state", "hybrid_planner_msgs/msg/VehicleState", make_qos(True, False)))
    writer.add_topic(TopicSpec("/predictions", "hybrid_planner_msgs/msg/PredictionArray", make_qos(True, False)))
    writer.add_topic(TopicSpec("/irp", "nav_msgs/msg/Path", make_qos(True, False)))
    writer.add_topic(TopicSpec("/ego/trajectory", "hybrid_planner_msgs/msg/Trajectory", make_qos(True, False)))
    for k in range(10):
        if planned is not None and k in planned:
            trajectory = Trajectory()
            trajectory.header.stamp = s_to_stamp(1.0 + 0.05 * k)
            writer.write("/ego/trajectory", 1_000_000_000 + k * 50_000_000, serialize_message(trajectory))
        stamp = s_to_stamp(1.0 + 0.05 * k)
        t_ns = 1_000_000_000 + k * 50_000_000
        state = VehicleState(id="ego")
        state.header.stamp = stamp
        writer.write("/ego/state", t_ns, serialize_message(state))
        if k not in (3, 7):
            prediction = PredictionArray()
            prediction.header.stamp = stamp
            writer.write("/predictions", t_ns, serialize_message(prediction))
        if k != 5:
            irp = PathMsg()
            irp.header.stamp = stamp
            writer.write("/irp", t_ns, serialize_message(irp))
    writer.close()
    figures = bag_figures(tmp_path / "bag")
    if planned is None:
        assert figures["steps"] == 10 and figures["steps_without_predictions"] == 2 and figures["steps_without_irp"] == 1
    else:  # of 3 and 7 without predictions only 3 was planned; 5, without its IRP, was not
        assert figures["steps_with_trajectory"] == 6 and figures["steps_without_predictions"] == 1 and figures["steps_without_irp"] == 0


def test_a_failed_nodes_line_is_its_own_error_not_its_last_line():
    from hybrid_planner_ros.tools.launcher import last_error_line

    log = ["[INFO] [irp_inference]: loading model", "[ERROR] [irp_inference]: model has NaN weights", "[INFO] [rclpy]: shutdown"]
    assert last_error_line(log) == "[ERROR] [irp_inference]: model has NaN weights"
    assert last_error_line(["[INFO] a", "[INFO] b"]) == "[INFO] b" and last_error_line([]) == "(no output)"


def test_bags_carry_the_fields_rosbag2_jazzy_writes(small_bag):
    """metadata.yaml and the MCAP file as rosbag2 (jazzy) writes them: ros_distro, each channel's
    topic_type_hash next to its offered QoS, the starting time and duration of the recorded stamps."""
    import yaml
    from mcap.reader import make_reader

    info = yaml.safe_load((small_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000  # the first stamp written
    assert info["duration"]["nanoseconds"] == 39 * 50_000_000
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"] for t in info["topics_with_message_count"]}
    assert all(h.startswith("RIHS01_") for h in hashes.values())
    with open(next(small_bag.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        channels = reader.get_summary().channels.values()
        assert {c.topic: c.metadata["topic_type_hash"] for c in channels} == hashes
        assert all("offered_qos_profiles" in c.metadata for c in channels)
        embedded = {m.name: m.metadata for m in reader.iter_metadata()}
    assert "ros_distro: jazzy" in embedded["rosbag2"]["serialized_metadata"]
    rclpy.init()  # the hash is the one ROS itself gives the type
    try:
        node = Node("type_hash_probe")
        node.create_publisher(VehicleState, "/type_hash_probe", 1)
        assert hashes["/ego/state"] == str(node.get_publishers_info_by_topic("/type_hash_probe")[0].topic_type_hash)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
