"""track_server as its own process over real DDS: latched topics reach a late subscriber; bad files exit 1."""

import subprocess
import time

import pytest
import rclpy
from hybrid_planner_msgs.msg import Track
from nav_msgs.msg import Path
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from conftest import executable
from hybrid_planner_ros.nodes.common import LATCHED_QOS


@pytest.fixture
def track_server_process():
    proc = subprocess.Popen(
        [executable("track_server"), "--ros-args", "-p", "track:=Monza"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    yield proc
    proc.terminate()
    proc.wait(timeout=10)


def test_latched_track_reaches_a_late_subscriber(track_server_process):
    # Subscribe only after the server has published (it logs once it has).
    deadline = time.monotonic() + 30
    for line in track_server_process.stdout:
        if "serving track" in line:
            break
        assert time.monotonic() < deadline, "track_server did not publish"
    time.sleep(1.0)
    rclpy.init()
    try:
        node = Node("late_listener")
        got = {}
        for topic, kind in (("track", Track), ("raceline", Path), ("track_bounds", MarkerArray)):
            node.create_subscription(kind, topic, lambda msg, topic=topic: got.setdefault(topic, msg), LATCHED_QOS)
        deadline = time.monotonic() + 20
        while len(got) < 3 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert set(got) == {"track", "raceline", "track_bounds"}
        assert got["track"].name == "Monza" and got["track"].header.frame_id == "map"
        assert len(got["track"].s) == len(got["track"].v_ref) > 5000
        assert len(got["raceline"].poses) == len(got["track"].s) + 1
        assert len(got["track_bounds"].markers) == 2
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize(
    "content, expected",
    [
        (None, "file not found"),
        ("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "1,2,3,4\n" * 3 + "1,2,x,4\n", ":5: not a number"),
    ],
)
def test_bad_track_file_is_one_clear_line_and_exit_1(tmp_path, content, expected):
    centre = tmp_path / "centre.csv"
    if content is not None:
        centre.write_text(content)
    result = subprocess.run(
        [executable("track_server"), "--ros-args", "-p", f"track:={centre}", "-p", f"raceline_csv:={tmp_path / 'line.csv'}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "Traceback" not in result.stderr + result.stdout
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("track_server: error: ")
    assert str(centre) in lines[0] and expected in lines[0]
