"""Summary statistics of an evaluation: seeded percentile-bootstrap intervals and runtime percentiles.

Percentile bootstrap (Efron): draw B resamples of the n episodes with replacement, compute the statistic on
each, and take the (1 - level)/2 and (1 + level)/2 quantiles of the B values as the interval. The
statistic is the mean (average dP) or the sum (the number of episodes with an ego collision). The
resampling indices come from ``numpy.random.default_rng(seed)``, so an interval is reproducible.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
STATISTICS = ("mean", "sum")


def bootstrap_ci(
    values: Sequence[float] | FloatArray, statistic: str = "mean", n_resamples: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile-bootstrap interval (low, high) of ``statistic`` ('mean' or 'sum') of ``values``.

    values: one number per episode (1-D, finite, at least one); n_resamples: B >= 1; level in (0, 1);
    seed: the resampling Generator's seed. ValueError on bad input.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1 or x.size < 1 or not np.all(np.isfinite(x)):
        raise ValueError(f"values must be a non-empty 1-D array of finite numbers, got shape {x.shape}")
    if statistic not in STATISTICS:
        raise ValueError(f"statistic must be one of {STATISTICS}, got {statistic!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be an integer >= 1, got {n_resamples!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    rng = np.random.default_rng(seed)
    index = rng.integers(0, x.size, size=(int(n_resamples), x.size))
    samples = x[index].sum(axis=1)
    if statistic == "mean":
        samples = samples / x.size
    low, high = np.quantile(samples, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(low), float(high)


def percentiles_ms(samples_ms: Sequence[float] | FloatArray) -> dict:
    """n, median, p95, p99, mean and max of timing samples [ms] (empty dict for no samples)."""
    x = np.asarray(samples_ms, dtype=np.float64)
    if x.size == 0:
        return {}
    return {
        "n": int(x.size),
        "median_ms": round(float(np.median(x)), 4),
        "p95_ms": round(float(np.percentile(x, 95)), 4),
        "p99_ms": round(float(np.percentile(x, 99)), 4),
        "mean_ms": round(float(x.mean()), 4),
        "max_ms": round(float(x.max()), 4),
    }
