"""Shared test setup: ROS 2 traffic stays on this machine, in a domain of the test run's own."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

# Set before any rclpy import so every participant (this process and its children) uses them.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

REPO = Path(__file__).resolve().parent.parent

# numpy has its own float64 SIMD loops for exp and the trigonometry with AVX-512 only; elsewhere it calls libm's, as
# the compiled kernels do, so a kernel and its numpy reference agree bit for bit there (and to an ulp or two on AVX-512).
NUMPY_FLOAT64_IS_LIBM = not np._core._multiarray_umath.__cpu_features__.get("AVX512F", False)
VENV_BIN = Path(sys.executable).parent


def executable(name: str) -> str:
    """Path of one of the project's console scripts in the venv running the tests."""
    path = VENV_BIN / name
    if not path.exists():
        pytest.fail(f"{name} not found next to {sys.executable}; run `make setup`")
    return str(path)


@pytest.fixture(scope="session")
def yas():
    from hybrid_planner_ros.track import load_track

    return load_track("YasMarina")


@pytest.fixture(scope="session")
def monza():
    from hybrid_planner_ros.track import load_track

    return load_track("Monza")


@pytest.fixture(scope="session")
def ref():
    """Yas Marina as the simulator and the evaluation cache it (sim.cached_reference); a test file may define its own."""
    from hybrid_planner_ros.sim import cached_reference

    return cached_reference("YasMarina")


@pytest.fixture(scope="session")
def vehicle():
    """The vehicle the simulator caches (sim.cached_vehicle)."""
    from hybrid_planner_ros.sim import cached_vehicle

    return cached_vehicle()
