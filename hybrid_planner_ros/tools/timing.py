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


# host_probe's fixed workloads: the interpreter, and numpy calls on three-value arrays (a simulator step's kind).
_PROBE_VALUES = np.linspace(0.1, 3.0, 3)


def _python_workload() -> float:
    total = 0.0
    for i in range(20_000):
        total += i * 0.5
    return total


def _numpy_workload() -> float:
    values = _PROBE_VALUES
    total = 0.0
    for _ in range(100):
        total += float(np.hypot(values, values + 1.0).sum() + np.clip(np.sin(values), -0.5, 0.5).max())
    return total


def host_probe(repeat: int = 15) -> dict:
    """How fast the host runs two fixed workloads now: medians [ms] of ``repeat`` runs of a pure-Python loop and
    of numpy calls on three-value arrays. The code never changes, so a bench taken while these are slow against
    their usual figure was taken in a slow phase of a shared host (docs/benchmarks.md), not slowed by its own code."""
    return {
        "python_ms": time_it(_python_workload, repeat, 2)["median_ms"],
        "numpy_ms": time_it(_numpy_workload, repeat, 2)["median_ms"],
    }
