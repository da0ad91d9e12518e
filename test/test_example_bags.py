"""The committed example bags: small, complete, readable by rosbags and by Foxglove's mcap_ros2, and
`hybrid-bag info` works on them after setup."""

import json
import subprocess
from pathlib import Path

import pytest
from mcap_ros2.reader import read_ros2_messages

from conftest import executable
from hybrid_planner_ros.bag.reading import deserialize, read_messages

BAGS = Path(__file__).resolve().parents[1] / "bags"
EXAMPLES = ["example_t1_baseline", "example_t1_hybrid"]
SIM_STEPS = 201  # 10 s at 0.05 s, including the start state


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_bag_is_small_and_info_reads_it(name):
    bag = BAGS / name
    assert bag.is_dir(), f"{bag} missing: see bags/README.md for the command that makes it"
    assert sum(p.stat().st_size for p in bag.iterdir()) < 5_000_000
    result = subprocess.run([executable("hybrid-bag"), "info", str(bag)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["duration_s"] == pytest.approx(10.0, abs=0.1)
    topics = info["topics"]
    assert topics["/clock"]["count"] == SIM_STEPS and topics["/ego/state"]["count"] == SIM_STEPS
    assert topics["/ego/trajectory"]["count"] >= SIM_STEPS
    assert abs(topics["/irp"]["rate_hz"] - 20.0) <= 1.0
    assert topics["/track"]["type"] == "hybrid_planner_msgs/msg/Track"


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_bag_reads_with_rosbags_and_mcap_ros2(name):
    bag = BAGS / name
    rosbags_counts = {}
    for topic, msgtype, _, raw in read_messages(bag):
        rosbags_counts[topic] = rosbags_counts.get(topic, 0) + 1
        msg = deserialize(raw, msgtype)  # every message decodes with the type definitions in the bag's store
        if topic == "/ego/state":
            assert msg.frenet_valid and msg.v > 0.0
    mcap_files = sorted(bag.glob("*.mcap"))
    assert mcap_files
    foxglove_counts = {}
    for path in mcap_files:
        for item in read_ros2_messages(str(path)):
            foxglove_counts[item.channel.topic] = foxglove_counts.get(item.channel.topic, 0) + 1
            if item.channel.topic == "/ego/trajectory":
                assert len(item.ros_msg.points) > 0
    assert foxglove_counts == rosbags_counts
