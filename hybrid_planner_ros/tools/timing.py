"""Timing helpers of the benchmarks (hybrid-bench): repeated calls timed with perf_counter, and the summary
fields every benchmark entry reports."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np


def time_it(func: Callable[[], object], repeat: int, warmup: int) -> dict:
    for _ in range(warmup):
        func()
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        samples.append((time.perf_counter() - start) * 1e3)
    return summarize_ms(samples)


def summarize_ms(samples) -> dict:
    """n, median, p95, p99 and min of timings [ms] (the fields every entry reports)."""
    arr = np.asarray(samples, dtype=float)
    return {
        "n": int(arr.size),
        "median_ms": round(float(np.median(arr)), 4),
        "p95_ms": round(float(np.percentile(arr, 95)), 4),
        "p99_ms": round(float(np.percentile(arr, 99)), 4),
        "min_ms": round(float(arr.min()), 4),
    }
