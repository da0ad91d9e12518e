"""np.gradient's arithmetic along the last axis, in one pass over stacked rows."""

from __future__ import annotations

import numpy as np


def gradient_along_last_axis(values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """d values / dx of ``values`` (..., n) at the coordinates ``x`` (n >= 2, increasing): np.gradient(values, x,
    axis=-1)'s arithmetic (second-order central differences inside, one-sided at the ends, the uniform-spacing
    form when every step is the same), the same bits, in one call for stacked rows; np.gradient costs about
    30 us a call, mostly checking its arguments."""
    steps = np.diff(x)
    out = np.empty_like(values)
    if steps.size < 2:
        out[..., 0] = out[..., -1] = (values[..., -1] - values[..., 0]) / steps[0]
        return out
    if (steps == steps[0]).all():
        step = steps[0]
        out[..., 1:-1] = (values[..., 2:] - values[..., :-2]) / (2.0 * step)
        first = last = step
    else:
        dx1, dx2 = steps[:-1], steps[1:]
        a = -(dx2) / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[..., 1:-1] = a * values[..., :-2] + b * values[..., 1:-1] + c * values[..., 2:]
        first, last = steps[0], steps[-1]
    out[..., 0] = (values[..., 1] - values[..., 0]) / first
    out[..., -1] = (values[..., -1] - values[..., -2]) / last
    return out
