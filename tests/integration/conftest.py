"""Helpers of the node-graph tests: real processes over DDS on loopback, no mocks.

Each graph run gets its own ROS_DOMAIN_ID (the orchestrator picks a free one
from its pid and prints it), discovery is limited to localhost.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


class GraphRun:
    """``python -m pen_hand run ...`` as a child process, its output collected by a thread."""

    def __init__(self, *args: str, env: dict | None = None):
        full_env = dict(os.environ)
        full_env.update(env or {})
        full_env["PYTHONUNBUFFERED"] = "1"
        self.args = [sys.executable, "-m", "pen_hand", "run", *args]
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     cwd=REPO, env=full_env, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, pattern: str, timeout: float = 30.0) -> re.Match:
        deadline = time.monotonic() + timeout
        rx = re.compile(pattern)
        while time.monotonic() < deadline:
            for line in list(self.lines):
                m = rx.search(line)
                if m:
                    return m
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        raise AssertionError(f"'{pattern}' not seen within {timeout} s; output:\n{self.output}")

    def pids(self) -> dict[str, int]:
        return {m.group(1): int(m.group(2)) for m in
                (re.search(r"started (\w+) \(pid (\d+)\)", line) for line in list(self.lines)) if m}

    def domain_id(self) -> int:
        return int(self.wait_for(r"ROS_DOMAIN_ID=(\d+)").group(1))

    def wait(self, timeout: float = 60.0) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        self._reader.join(timeout=5)
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.fixture
def graph_run_factory():
    runs: list[GraphRun] = []

    def make(*args: str, **kw) -> GraphRun:
        run = GraphRun(*args, **kw)
        runs.append(run)
        return run

    yield make
    for run in runs:
        run.kill()
