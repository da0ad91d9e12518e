"""Batches of independent jobs, on local processes or on a Ray cluster: the one runner of every study.

A job is a pure function of its argument (``func(job)``: the settings and the episode index it carries),
so where it runs does not change its result: in this process (``workers=1``), in a pool of local worker
processes, or on a Ray cluster (``ray_address``, e.g. '10.0.0.5:6379' or 'auto'). ``run_jobs`` yields
the results as they finish (``ordered=False``, for studies that checkpoint as they go) or in the order
of the jobs. Callers keep their own checkpoints and progress (hybrid_planner_ros.progress); the assets a
job needs (track, vehicle, planner, model) are built once per process by the caches of
hybrid_planner_ros.assets and sim.runner, in whichever process the job lands.

Local workers are forked where the platform allows it and rclpy is not loaded (the parent's caches are
shared), else spawned; each is pinned to one math thread. Ray is imported only when asked for.
"""

from __future__ import annotations

import multiprocessing
import sys
from typing import Callable, Iterable, Iterator, TypeVar

from hybrid_planner_ros.threads import pin_threads

Job = TypeVar("Job")
Result = TypeVar("Result")


def process_context():
    """multiprocessing context for workers: fork (workers share the parent's cached track and planner)
    unless rclpy is loaded in this process. Forking a process whose DDS threads hold locks can deadlock the
    child, so then (e.g. in a test session that also ran nodes) workers are spawned."""
    methods = multiprocessing.get_all_start_methods()
    use_fork = "fork" in methods and not any(name == "rclpy" or name.startswith("rclpy.") for name in sys.modules)
    return multiprocessing.get_context("fork" if use_fork else "spawn")


def worker_pool(processes: int):
    """A pool of local workers (``process_context``), each pinned to one math thread at its start. A forked
    child of a parent whose torch ran on its OpenMP pool hangs in its first parallel torch call (seen loading
    the game model in a worker of a test session); with one thread torch never enters it."""
    return process_context().Pool(processes=processes, initializer=pin_threads, initargs=(1, True))


def check_workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


def backend_text(workers: int, ray_address: str | None) -> str:
    """How a batch runs, for logs: 'ray ADDRESS' or 'N local worker(s)'."""
    return f"ray {ray_address}" if ray_address else f"{workers} local worker(s)"


def run_jobs(
    func: Callable[[Job], Result], jobs: Iterable[Job], workers: int = 2, ray_address: str | None = None, ordered: bool = False
) -> Iterator[Result]:
    """``func(job)`` for every job: in this process (workers 1 or a single job), on ``workers`` local
    processes, or on the Ray cluster at ``ray_address`` (its size decides the parallelism). Yields the
    results as they finish, or in the jobs' order with ``ordered``. ``func`` and the jobs must pickle."""
    jobs = list(jobs)
    check_workers(workers)
    if ray_address:
        yield from _ray_results(func, jobs, ray_address, ordered)
    elif workers == 1 or len(jobs) <= 1:
        for job in jobs:
            yield func(job)
    else:
        with worker_pool(min(workers, len(jobs))) as pool:
            results = pool.imap(func, jobs, chunksize=1) if ordered else pool.imap_unordered(func, jobs, chunksize=1)
            yield from results


def _ray_results(func, jobs: list, address: str, ordered: bool) -> Iterator:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--ray needs the 'ray' package (requirements.txt installs it; pip install ray)") from None
    if not ray.is_initialized():
        # The cluster's workers import this package themselves: they run in the environment the cluster was
        # started from (docs/architecture.md, "Studies on a Ray cluster").
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(func)
    pending = [remote.remote(job) for job in jobs]
    if ordered:
        for ref in pending:
            yield ray.get(ref)
        return
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            yield ray.get(ref)
