"""Start the project's nodes as separate processes on loopback with a ROS domain of their own, stop them cleanly."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO


@dataclass(frozen=True)
class NodeProcess:
    """One node to start: its console script, ``--ros-args`` parameters (lists as YAML lists), remaps, a
    namespace ('' = none) and parameter files (read before the ``-p`` values, which win)."""

    executable: str
    parameters: dict = field(default_factory=dict)
    remaps: dict = field(default_factory=dict)
    namespace: str = ""
    params_files: tuple[str, ...] = ()

    def command(self) -> list[str]:
        exe = Path(sys.executable).parent / self.executable
        if not exe.exists():
            raise FileNotFoundError(f"{exe} not found; run `make setup`")
        args = [str(exe), "--ros-args"]
        for file in self.params_files:
            args += ["--params-file", str(file)]
        if self.namespace:
            args += ["-r", f"__ns:=/{self.namespace.strip('/')}"]
        for key, value in self.parameters.items():
            if isinstance(value, bool):
                text = str(value).lower()
            elif isinstance(value, (list, tuple)):
                text = "[" + ", ".join(str(v) for v in value) + "]"
            elif isinstance(value, float):
                text = repr(value)  # a double stays a double ('10.0', not '10'; '1.0e-05', not '1e-05')
                if "e" in text and "." not in text:
                    text = text.replace("e", ".0e")
            else:
                text = str(value)
            args += ["-p", f"{key}:={text}"]
        for source, target in self.remaps.items():
            args += ["-r", f"{source}:={target}"]
        return args


# ROS 2 on Linux: domain ids 0-101 keep clear of the ephemeral ports; 0 is everyone's default, so not ours.
FIRST_DOMAIN_ID, LAST_DOMAIN_ID = 1, 101


class DomainLease:
    """A ROS_DOMAIN_ID that no other hybrid-race (or holder of a lease) on this host uses while this lives: an
    exclusive lock on <tmp>/hybrid_planner_domains/<id>.lock, taken from ``start`` on, wrapping round.
    Released on ``close`` or when the process ends (the OS drops the lock, even after a SIGKILL)."""

    _handle: TextIO | None  # the open lock file; None once closed

    def __init__(self, start: int, lock_dir: Path | None = None) -> None:
        lock_dir = lock_dir if lock_dir is not None else Path(tempfile.gettempdir()) / "hybrid_planner_domains"
        lock_dir.mkdir(parents=True, exist_ok=True)
        span = LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1
        for k in range(span):
            domain = FIRST_DOMAIN_ID + (start - FIRST_DOMAIN_ID + k) % span
            handle = open(lock_dir / f"{domain}.lock", "a")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self.domain_id, self._handle = domain, handle
            return
        raise RuntimeError(f"every ROS domain id {FIRST_DOMAIN_ID}-{LAST_DOMAIN_ID} is taken by another race on this host")

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def graph_environment(domain_id: int) -> dict:
    """Environment of a private graph: loopback discovery only, in its own domain."""
    return dict(
        os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1", RCUTILS_LOGGING_BUFFERED_STREAM="0"
    )


def last_error_line(lines: list[str]) -> str:
    """The line of a node log that says what went wrong: the last one with an error level or an exception,
    else the last line (a node's own error comes before its shutdown lines and any traceback's frames)."""
    markers = ("[ERROR]", "[FATAL]", "error:", "Error:", "Exception", "Traceback")
    for line in reversed(lines):
        if any(m in line for m in markers) and not line.startswith("Traceback"):
            return line.strip()
    return lines[-1].strip() if lines else "(no output)"


class ProcessGroup:
    """The running node processes of one graph; logs go to ``log_dir/<executable>.log``."""

    def __init__(self, nodes: list[NodeProcess], domain_id: int, log_dir: Path) -> None:
        self.nodes = nodes
        self.env = graph_environment(domain_id)
        self.log_dir = log_dir
        self.procs: list[tuple[NodeProcess, subprocess.Popen]] = []

    def __enter__(self) -> "ProcessGroup":
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for node in self.nodes:
            log = open(self.log_dir / f"{node.executable}.log", "w")
            proc = subprocess.Popen(node.command(), env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            log.close()
            self.procs.append((node, proc))
        return self

    def failed(self) -> list[str]:
        """Nodes that already exited with an error, with their own last error line (else their last line)."""
        out = []
        for node, proc in self.procs:
            code = proc.poll()
            if code not in (None, 0):
                lines = (self.log_dir / f"{node.executable}.log").read_text().strip().splitlines()
                out.append(f"{node.executable} exited with {code}: {last_error_line(lines)}")
        return out

    def logged_errors(self) -> list[str]:
        """The last [ERROR] / [FATAL] log line of each node that ``failed`` does not report (still running, or
        ended cleanly): a managed node that refused configure stays up, unconfigured, and says why only in its log."""
        out = []
        for node, proc in self.procs:
            if proc.poll() not in (None, 0):
                continue
            lines = [line for line in (self.log_dir / f"{node.executable}.log").read_text().splitlines() if "[ERROR]" in line or "[FATAL]" in line]
            if lines:
                out.append(f"{node.executable}: {lines[-1].strip()}")
        return out

    def wait_for(self, executable: str, timeout_s: float) -> int | None:
        """Exit code of the node ``executable`` once it ends, None if it is still running after timeout_s,
        or as soon as another node fails."""
        proc = next(p for n, p in self.procs if n.executable == executable)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            code = proc.poll()
            if code is not None:
                return code
            if self.failed():
                return None
            time.sleep(0.1)
        return None

    def stop(self, timeout_s: float = 10.0) -> dict[str, int]:
        """SIGINT every node, wait, then SIGKILL stragglers; returns exit codes."""
        for _, proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        codes = {}
        for node, proc in self.procs:
            try:
                codes[node.executable] = proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[node.executable] = proc.wait()
        return codes

    def __exit__(self, *exc) -> None:
        self.stop()
