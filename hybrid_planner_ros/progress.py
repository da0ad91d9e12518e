"""Progress of a batch of episodes: one line on stderr at most every ``period_s`` (and at the end), and
optionally a log file. Shared by the dataset generation and the evaluation."""

from __future__ import annotations

import sys
import time
from pathlib import Path


class Progress:
    """'<prefix> k/n episodes, r episodes/min, elapsed m min, ETA m min'; the rate counts the episodes of
    this run only (``done`` at the start were finished before, e.g. read from a cache or valid shards)."""

    def __init__(
        self, total: int, done: int = 0, prefix: str = "", enabled: bool = True, log_file: Path | None = None, period_s: float = 5.0
    ) -> None:
        self.total, self.done, self.start_done = total, done, done
        self.prefix, self.enabled, self.log_file, self.period_s = prefix, enabled, log_file, period_s
        self.start = time.perf_counter()
        self._last = -float("inf")

    def rate_per_min(self) -> float:
        elapsed = time.perf_counter() - self.start
        return 60.0 * (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0

    def line(self) -> str:
        rate = self.rate_per_min()
        eta = f"{(self.total - self.done) / rate:.1f} min" if rate > 0 else "?"
        head = f"{self.prefix} " if self.prefix else ""
        return (
            f"{head}{self.done}/{self.total} episodes, {rate:.1f} episodes/min, "
            f"elapsed {(time.perf_counter() - self.start) / 60.0:.1f} min, ETA {eta}"
        )

    def update(self, n: int = 1) -> None:
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self._last >= self.period_s or self.done >= self.total):
            self._last = now
            print(self.line(), file=sys.stderr, flush=True)

    def log(self, message: str) -> None:
        if self.log_file is not None:
            with self.log_file.open("a") as handle:
                handle.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {message}\n")
