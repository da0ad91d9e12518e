"""hybrid-bench prints one JSON object with the agreed keys (speed itself is the benchmark's job, not a test's)."""

import json
import subprocess

from conftest import executable


def test_bench_track_prints_one_json_object():
    result = subprocess.run(
        [executable("hybrid-bench"), "track", "--points", "2000", "--repeat", "3", "--warmup", "1"], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    report = json.loads(lines[0])
    assert report["name"] == "track" and report["n"] == 3 and report["points"] == 2000
    for key in ("median_ms", "p95_ms", "p99_ms"):
        assert report[key] > 0
    assert report["p99_ms"] >= report["p95_ms"] >= report["min_ms"]
    assert report["max_roundtrip_error_m"] < 0.01
    probes = report["host_probe_ms"]  # the host's speed around the run, for telling its slow phases from the code's
    assert set(probes) == {"before", "after"} and all(probe["python_ms"] > 0 and probe["numpy_ms"] > 0 for probe in probes.values())


def test_bench_rejects_unknown_names():
    result = subprocess.run([executable("hybrid-bench"), "nothing"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "invalid choice" in result.stderr


def test_bench_planner_reports_candidates_and_feasible_count():
    result = subprocess.run([executable("hybrid-bench"), "planner", "--repeat", "2", "--warmup", "1"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["name"] == "planner" and report["candidates"] == 1200 and report["opponents"] == 2
    assert 0 < report["feasible"] <= 1200 and report["median_ms"] > 0


def test_bench_sim_reports_episode_timings_and_metrics():
    for workers in ("1", "2"):
        result = subprocess.run(
            [executable("hybrid-bench"), "sim", "--episodes", "2", "--duration", "1", "--workers", workers],
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert result.returncode == 0, result.stderr
        report = json.loads(result.stdout)
        assert report["name"] == "sim" and report["n"] == 2 and report["agents"] == 3 and report["workers"] == int(workers)
        assert report["p99_ms"] >= report["p95_ms"] >= report["median_ms"] > 0 and report["episodes_per_minute"] > 0
        assert report["planner_calls"] == 2 * 3 * 10 and report["metrics"]["episodes"] == 2


def test_bench_graph_times_a_race_over_the_real_nodes():
    result = subprocess.run([executable("hybrid-bench"), "graph", "--duration", "2"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["name"] == "graph" and report["duration_s"] == 2.0 and report["trajectory_timeouts"] == 0
    assert 0 < report["startup_s"] < report["total_wall_s"] and report["sim_s_per_wall_s"] > 0
    milestones = report["startup_milestones_s"]
    assert list(milestones) == ["simulator_up", "nodes_activated", "tracks_built", "subscriptions_matched", "publishers_matched"]
    assert 0 < milestones["simulator_up"] <= milestones["publishers_matched"] <= report["startup_s"]
    assert list(milestones.values()) == sorted(milestones.values())
    assert report["planner"] == (
        "w_strat = 10 with the schedule, contact check over 1.5 s with the evasive pool at 1.2 s and the braking pool at 17 m/s^2"
    )
