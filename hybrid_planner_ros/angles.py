"""Angles: the one wrap of the project (the simulator, the game features and the message conversions use it)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def wrap_angle(angle_rad: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Angle wrapped to [-pi, pi) [rad]."""
    return np.mod(np.asarray(angle_rad, dtype=np.float64) + np.pi, 2.0 * np.pi) - np.pi
