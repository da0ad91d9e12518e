"""The batch runner (hybrid_planner_ros.batch): the same results in this process, on local workers and on a
Ray cluster started here on loopback; a study (game data) run on Ray is identical to the local one."""

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import executable
from hybrid_planner_ros.batch import run_jobs


def square_with_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def test_local_backends_give_the_same_results_in_order_or_as_they_finish():
    inline = [r for r, _ in run_jobs(square_with_pid, range(7), workers=1)]
    pooled = list(run_jobs(square_with_pid, range(7), workers=2, ordered=True))
    assert inline == [r for r, _ in pooled] == [x * x for x in range(7)]
    assert {pid for _, pid in pooled} != {os.getpid()}  # they ran in the workers
    assert sorted(r for r, _ in run_jobs(square_with_pid, range(7), workers=2)) == inline
    with pytest.raises(ValueError, match="workers"):
        list(run_jobs(square_with_pid, [1], workers=0))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_cluster():
    """A one-node Ray cluster on 127.0.0.1 with two CPUs, its own temp folder (short: Ray's socket paths must
    fit the 107 bytes of a Unix socket name), stopped by signalling only the processes it started."""
    pytest.importorskip("ray")
    # Token authentication off for this loopback-only test cluster (head and this client alike): a token is
    # a secret of a real cluster, which docs/architecture.md says how to pass.
    saved = os.environ.get("RAY_AUTH_MODE")
    os.environ["RAY_AUTH_MODE"] = "disabled"
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")
    head = subprocess.Popen(
        [
            executable("ray"),
            "start",
            "--head",
            "--block",
            "--node-ip-address=127.0.0.1",
            f"--port={port}",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--temp-dir={temp}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert head.poll() is None, head.stdout.read()
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.5)
        yield address
    finally:
        import ray

        ray.shutdown()
        os.killpg(head.pid, signal.SIGTERM)  # the head's session: ray start and what it spawned
        try:
            head.wait(timeout=5)  # ray start --block does not always end on SIGTERM
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait()
        shutil.rmtree(temp, ignore_errors=True)
        if saved is None:
            os.environ.pop("RAY_AUTH_MODE", None)
        else:
            os.environ["RAY_AUTH_MODE"] = saved


def test_a_ray_cluster_runs_the_jobs_like_local_workers(ray_cluster):
    from hybrid_planner_ros.angles import wrap_angle  # a job function the cluster's workers can import

    angles = [0.5, 4.0, -4.0, 7.0, 10.0]
    local = list(run_jobs(wrap_angle, angles, workers=2, ordered=True))
    assert list(run_jobs(wrap_angle, angles, ray_address=ray_cluster, ordered=True)) == local
    assert sorted(run_jobs(wrap_angle, angles, ray_address=ray_cluster)) == sorted(local)


def test_game_data_generated_on_ray_is_identical_to_the_local_data(ray_cluster, tmp_path):
    from hybrid_planner_ros.studies.datagen import DatagenSettings, generate, shard_path

    settings = DatagenSettings(episodes=2, duration_s=6.5, warmup_s=1.0, sample_period_s=0.5, shard_size=1, seed=5)
    local = generate(settings, tmp_path / "local", workers=2, progress=False)
    on_ray = generate(settings, tmp_path / "ray", workers=2, ray_address=ray_cluster, progress=False)
    assert local["status"] == on_ray["status"] == "complete"
    for shard in range(settings.n_shards):
        a, b = np.load(shard_path(tmp_path / "local", shard)), np.load(shard_path(tmp_path / "ray", shard))
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"shard {shard}: {name}")
    assert Path(tmp_path / "ray" / "progress.log").read_text().count(f"ray {ray_cluster}") == 1
