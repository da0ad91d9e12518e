"""The one way a command pins the math libraries' threads (our parallelism is processes, one thread each)."""

from __future__ import annotations

import os
import sys

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def pin_threads(threads: int, override: bool = False) -> None:
    """OpenMP/BLAS (their environment variables, read when they load), threadpoolctl's pools when it is
    installed, and torch when it is already loaded, to ``threads`` threads. ``override`` False keeps a
    variable the user set (the CLIs); True sets it whatever it was (a benchmark must pin)."""
    for name in THREAD_VARIABLES:
        if override:
            os.environ[name] = str(threads)
        else:
            os.environ.setdefault(name, str(threads))
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(threads)
    except ImportError:
        pass
    if "torch" in sys.modules:  # torch reads OMP_NUM_THREADS when it loads; a loaded one is told directly
        sys.modules["torch"].set_num_threads(threads)
