"""hybrid-race brings the graph up as separate processes and stops it cleanly."""

import json
import os
import subprocess
import sys

import pytest

from conftest import executable


def test_hybrid_race_starts_the_track_server_and_stops_cleanly(tmp_path):
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 1) % 200)
    result = subprocess.run(
        [
            executable("hybrid-race"),
            "--track",
            "Monza",
            "--out",
            str(tmp_path),
            "--domain-id",
            domain,
            "--duration",
            "2",
            "--no-record",
            "--raceline-irp",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "track: Monza" in result.stdout
    assert "'track_server': 0" in result.stdout and "'simulator': 0" in result.stdout
    logs = list(tmp_path.glob("race_*/logs/track_server.log"))
    assert logs and "serving track 'Monza'" in logs[0].read_text()


def test_hybrid_race_finishes_on_a_track_that_is_not_vendored(tmp_path):
    """A centre-line CSV made here, no race line: its safe line is computed on first use, and the default
    (hybrid) graph races it for 15 s."""
    from test_any_track import write_stadium

    track = write_stadium(tmp_path / "oval.csv")
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 3) % 200)
    env = {**os.environ, "HYBRID_PLANNER_CACHE": str(tmp_path / "cache")}
    result = subprocess.run(
        [executable("hybrid-race"), "--track", str(track), "--duration", "15", "--out", str(tmp_path / "runs"), "--domain-id", domain, "--no-record"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert (
        "track: oval" in result.stdout
        and "hybrid ego (w_strat = 10 with the schedule, contact check over 1.5 s with the evasive pool at 1.2 s and the braking pool at 17 m/s^2)"
        in result.stdout
    )
    summary = json.loads(next((tmp_path / "runs").glob("race_T1_hybrid_*/summary.json")).read_text())
    assert summary["metrics"]["duration_s"] == 15.0 and summary["trajectory_timeouts"] == 0
    # the managed nodes were started unconfigured and brought up through their lifecycle services
    managed = ("opponent_prediction", "irp_inference", "sampling_planner")
    assert summary["lifecycle_transitions"] == {name: ["configure", "activate"] for name in managed}
    assert min(summary["metrics"]["progress_m"]) > 300.0  # both cars drove on
    assert list((tmp_path / "cache" / "racelines_safe").glob("oval-*.csv"))


@pytest.mark.parametrize("signal_name, to_group", [("SIGINT", True), ("SIGTERM", False)])
def test_ctrl_c_stops_every_node_and_leaves_a_complete_bag(tmp_path, signal_name, to_group):
    """SIGINT to hybrid-race's process group (Ctrl-C in a terminal), or SIGTERM to hybrid-race alone (a
    supervisor), mid-race: every node stops, the bag is complete, summary.json says it was interrupted."""
    import signal
    import time

    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 4) % 200)
    proc = subprocess.Popen(
        [executable("hybrid-race"), "--duration", "60", "--out", str(tmp_path), "--domain-id", domain, "--raceline-irp"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(tmp_path.glob("race_*/bag/*.mcap")):
        time.sleep(0.5)
    time.sleep(8.0)  # well into the race
    number = getattr(signal, signal_name)
    os.killpg(proc.pid, number) if to_group else proc.send_signal(number)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + number, out + err
    assert "Traceback" not in err and f"interrupted by {signal_name}; every node stopped" in err
    run = next(tmp_path.glob("race_*"))
    assert (run / "bag" / "metadata.yaml").is_file()  # the recorder closed the bag
    summary = json.loads((run / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["signal"] == signal_name
    assert set(summary["node_exit_codes"]) == {"track_server", "recorder", "opponent_prediction", "irp_inference", "sampling_planner", "simulator"}
    for log in (run / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log


def recorded_trajectories(bag):
    from hybrid_planner_ros.bag.reading import deserialize, read_messages

    out = {}
    for topic, msgtype, _, raw in read_messages(bag):
        if topic == "/ego/trajectory":
            msg = deserialize(raw, msgtype)
            out[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = [(p.x, p.y, p.v) for p in msg.points]
    return out


@pytest.mark.parametrize("planner", ["baseline", "hybrid"])
def test_the_same_race_twice_gives_the_same_trajectories(tmp_path, planner):
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 5) % 200)
    runs = []
    for k in range(2):
        out = tmp_path / str(k)
        result = subprocess.run(
            [
                executable("hybrid-race"),
                "--planner",
                planner,
                "--duration",
                "3",
                "--out",
                str(out),
                "--domain-id",
                domain,
                "--topics",
                "/ego/trajectory,/ego/state,/clock",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, result.stdout + result.stderr
        runs.append(recorded_trajectories(next(out.glob("race_*/bag"))))
    assert len(runs[0]) == 31  # one trajectory per replanning instant, t = 0, 0.1, .., 3 s
    assert runs[0] == runs[1]


def test_races_on_one_host_take_different_domains(tmp_path):
    """Each hybrid-race holds a host-wide lease on its ROS_DOMAIN_ID (a lock file), so two races started at
    the same time never share a graph; a lease held by another process is skipped, a closed one is free."""
    from hybrid_planner_ros.tools.launcher import DomainLease

    first = DomainLease(start=7, lock_dir=tmp_path)
    second = DomainLease(start=7, lock_dir=tmp_path)
    assert (first.domain_id, second.domain_id) == (7, 8)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path;"
            "from hybrid_planner_ros.tools.launcher import DomainLease;"
            f"lease = DomainLease(start=7, lock_dir=Path({str(tmp_path)!r})); print(lease.domain_id, flush=True);"
            "time.sleep(30)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "9"
        first.close()
        assert DomainLease(start=7, lock_dir=tmp_path).domain_id == 7
        assert DomainLease(start=9, lock_dir=tmp_path).domain_id == 10  # 9 is the other process's
    finally:
        holder.kill()
        holder.wait()
    assert DomainLease(start=101, lock_dir=tmp_path).domain_id == 101


def test_a_missing_model_fails_the_race_with_the_nodes_own_error(tmp_path):
    result = subprocess.run(
        [executable("hybrid-race"), "--model", str(tmp_path / "none.pt"), "--duration", "3", "--no-record", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert result.returncode == 1, result.stdout + result.stderr
    # irp_inference starts unconfigured; the simulator's configure call is refused and the race ends with the reason
    assert "irp_inference refused configure" in result.stderr and "model file not found" in result.stderr


def test_two_races_started_together_each_record_only_their_own(tmp_path):
    """Two hybrid-race runs started at the same moment, with no --domain-id, lease two domains and each bag
    holds its own race alone: 61 ego states (t = 0 .. 3 s at 20 Hz), one per stamp, from its own episode."""
    from hybrid_planner_ros.bag.reading import deserialize, read_messages

    procs = []
    for index in (0, 1):
        procs.append(
            subprocess.Popen(
                [
                    executable("hybrid-race"),
                    "--scenario",
                    "random",
                    "--episode-index",
                    str(index),
                    "--duration",
                    "3",
                    "--raceline-irp",
                    "--out",
                    str(tmp_path / str(index)),
                    "--topics",
                    "/ego/state,/clock",
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        )
    outputs = [proc.communicate(timeout=300)[0] for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0], outputs
    domains, first_s = [], []
    for index in (0, 1):
        run = next((tmp_path / str(index)).glob("race_*"))
        domains.append(json.loads((run / "summary.json").read_text())["race"]["domain_id"])
        states = [deserialize(raw, msgtype) for topic, msgtype, _, raw in read_messages(run / "bag") if topic == "/ego/state"]
        stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in states]
        assert len(states) == 61 and len(set(stamps)) == 61, (index, len(states), len(set(stamps)))
        first_s.append(states[0].s)
    assert domains[0] != domains[1]
    assert first_s[0] != first_s[1]  # episodes 0 and 1 start the ego at different places: no bag holds the other's


def test_a_race_driven_through_the_controller_node_keeps_the_lead_and_its_bag_is_rosbag2s(tmp_path):
    """T1 with --controller: planner -> tracking_controller (AckermannDriveStamped on /ego/drive) -> simulator.
    The hybrid ego keeps the lead; the bag holds the commands and /tf, and its metadata.yaml is what rosbag2
    (jazzy) writes: ros_distro jazzy, the wall-clock starting time of the first message, a type hash per topic."""
    import time

    import yaml

    from hybrid_planner_ros.bag.reading import deserialize, read_messages

    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 9) % 200)
    started_ns = time.time_ns()
    result = subprocess.run(
        [executable("hybrid-race"), "--scenario", "T1", "--controller", "--out", str(tmp_path), "--domain-id", domain],
        capture_output=True,
        text=True,
        timeout=400,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    run = next(tmp_path.glob("race_*"))
    summary = json.loads((run / "summary.json").read_text())
    assert summary["ego_control"] == "drive" and summary["drive_timeouts"] == 0, summary
    metrics = summary["metrics"]
    assert metrics["start_rank"] == 0 and metrics["end_rank"] == 0 and metrics["ego_collision_events"] == 0, metrics
    drives, transforms = [], []
    for topic, msgtype, _, raw in read_messages(run / "bag"):
        if topic == "/ego/drive":
            drives.append(deserialize(raw, msgtype))
        elif topic == "/tf":
            transforms.extend(deserialize(raw, msgtype).transforms)
    assert len({(m.header.stamp.sec, m.header.stamp.nanosec) for m in drives}) == 401  # one command per state, t = 0 .. 20 s
    assert max(abs(m.drive.steering_angle) for m in drives) > 0.0 and max(m.drive.speed for m in drives) > 40.0
    assert {t.child_frame_id for t in transforms} == {"ego/base_link", "opponent_1/base_link"}
    assert {t.header.frame_id for t in transforms} == {"map"}
    info = yaml.safe_load((run / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"
    assert started_ns < info["starting_time"]["nanoseconds_since_epoch"] < time.time_ns()  # receive time on the wall clock
    assert info["duration"]["nanoseconds"] > 0
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    assert {"/ego/drive", "/tf", "/clock", "/ego/trajectory"} <= set(topics)
    assert all(t["type_description_hash"].startswith("RIHS01_") for t in topics.values())
