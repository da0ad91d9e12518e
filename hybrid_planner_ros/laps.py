"""Arc lengths on a closed track: the one wrap of a gap along s (the planner's cost and schedule, the game
step, the simulator's metrics and the evaluation use it)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def wrap_gap(gap_m: NDArray[np.float64] | float, length_m: float) -> NDArray[np.float64]:
    """Arc-length difference wrapped to [-L/2, L/2): the signed gap on a closed track of length L [m]."""
    return np.mod(np.asarray(gap_m, dtype=np.float64) + 0.5 * length_m, length_m) - 0.5 * length_m
