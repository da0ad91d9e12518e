"""The colcon route: msg_defs and this package build in a fresh workspace, and every node lands where ros2 run looks."""

import os
import shutil
import subprocess
import sys

import pytest

from conftest import REPO, VENV_BIN
from hybrid_planner_ros.nodes import NODE_ENTRY_POINTS

SKIP_DIRS = {".venv", "build", "install", "log", ".git", "bags", "__pycache__", ".pytest_cache", ".hypothesis", "msg_defs"}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src"
    shutil.copytree(REPO / "msg_defs", src / "hybrid_planner_msgs")
    shutil.copytree(REPO, src / "hybrid_planner_ros", ignore=lambda d, names: [n for n in names if n in SKIP_DIRS or n.endswith(".egg-info")])
    venv = VENV_BIN.parent
    env = dict(os.environ, AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv), PATH=f"{VENV_BIN}:{os.environ['PATH']}")
    result = subprocess.run(
        [
            str(VENV_BIN / "colcon"),
            "build",
            "--event-handlers",
            "console_direct-",
            "--cmake-args",
            "-DBUILD_TESTING=OFF",
            f"-DPython3_EXECUTABLE={sys.executable}",
        ],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, f"colcon build failed:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
    return ws


def test_every_node_is_installed_where_ros2_run_looks(workspace):
    lib = workspace / "install" / "hybrid_planner_ros" / "lib" / "hybrid_planner_ros"
    for node in NODE_ENTRY_POINTS:
        exe = lib / node
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing"


def test_share_has_package_launch_and_config(workspace):
    share = workspace / "install" / "hybrid_planner_ros" / "share" / "hybrid_planner_ros"
    assert (share / "package.xml").is_file()
    assert (share / "launch" / "race.launch.py").is_file()
    assert (share / "config" / "tracks" / "LICENSE").is_file()
    assert (share / "config" / "tracks" / "racelines_safe" / "YasMarina.csv").is_file()
    index = workspace / "install" / "hybrid_planner_ros" / "share" / "ament_index" / "resource_index" / "packages"
    assert (index / "hybrid_planner_ros").is_file()
    assert (workspace / "install" / "hybrid_planner_msgs" / "share" / "hybrid_planner_msgs" / "msg" / "Trajectory.msg").is_file()


def test_installed_package_finds_its_installed_config(workspace):
    install = workspace / "install" / "hybrid_planner_ros"
    site = next(install.glob("lib/python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=str(site))
    code = "import hybrid_planner_ros.paths as p, hybrid_planner_ros.track as t; print(p.__file__); print(p.config_dir())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60, cwd=workspace)
    assert out.returncode == 0, out.stderr
    module_file, config = out.stdout.split()
    assert module_file.startswith(str(install)) and config == str(install / "share" / "hybrid_planner_ros" / "config")
