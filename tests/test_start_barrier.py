"""The start barrier waits for a node that loads or compiles its kernels while it makes CPU progress, and names
the one that does not, or that is still importing past the limit."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from busy_child import BUSY_FOR

from pen_hand.ros import barrier as barrier_mod
from pen_hand.ros.barrier import STARTUP_TIMEOUT_ENV, StartBarrier, startup_timeout_s
from pen_hand.ros.run_failure import RunFailure

#: a node's side: what it says first ("compiling", "loading", or "-": nothing, still importing), then the
#: given seconds using CPU ("cpu": half a core, tests/busy_child.py) or asleep ("sleep"), then "imported";
#: "ready" on stdout once the first word is said
CHILD = (
    BUSY_FOR
    + """
import os, sys, time
fd = int(os.environ["PEN_HAND_BARRIER_FD"])
first = sys.argv.pop(1)
if first != "-":
    os.write(fd, first.encode() + b"\\n")
print("ready", flush=True)
if sys.argv[1] == "cpu":
    busy_for(float(sys.argv[2]))
else:
    time.sleep(float(sys.argv[2]))
os.write(fd, b"imported\\n")
sys.stdin.readline()
"""
)


def _start(barrier: StartBarrier, node: str, *args: str, first: str = "compiling") -> subprocess.Popen:
    """The child, once it has said its first word: the limits here are a fraction of a second, and an
    interpreter's start on a busy machine (make test's other workers beside) can take longer than that."""
    env, fds = barrier.child_side(node)
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, first, *args],
        env=env,
        pass_fds=fds,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    barrier.spawned(node)
    assert proc.stdout is not None and proc.stdout.readline() == b"ready\n", "the child did not start"
    return proc


def _wait(barrier: StartBarrier, procs: dict[str, subprocess.Popen], timeout: float) -> None:
    def check() -> None:  # as the orchestrator's: a node that ended is a failure (here: of the test)
        ended = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
        assert not ended, ended

    try:
        barrier.wait(timeout=timeout, check=check, interrupted=lambda: False, pids={n: p.pid for n, p in procs.items()})
    finally:
        for p in procs.values():
            p.kill()
            p.wait()


def test_a_compile_that_uses_cpu_is_waited_for_past_the_limit(monkeypatch):
    # a slow test process may see the child's 2.5 s as more than COMPILE_MAX_FACTOR limits
    monkeypatch.setattr(barrier_mod, "COMPILE_MAX_FACTOR", 1e6)
    # the no-progress window of the sleeping compile's test below: CPU that grows keeps the node waited for
    monkeypatch.setattr(barrier_mod, "NO_PROGRESS_S", 1.0)
    b = StartBarrier(enabled=True)
    _wait(b, {"pen_sim": _start(b, "pen_sim", "cpu", "2.5")}, timeout=0.5)
    assert not b.waiting


def test_a_kernel_load_not_yet_seen_as_a_compile_is_waited_for_past_the_limit(monkeypatch):
    # what ended a fresh clone's cold-cache run under load: the controller had used 1.9 s of CPU, its
    # compile not yet announced (after 2 s of warm-up CPU), when the limit passed
    monkeypatch.setattr(barrier_mod, "COMPILE_MAX_FACTOR", 1e6)
    monkeypatch.setattr(barrier_mod, "NO_PROGRESS_S", 1.0)
    b = StartBarrier(enabled=True)
    _wait(b, {"pen_controller": _start(b, "pen_controller", "cpu", "1.5", first="loading")}, timeout=0.3)
    assert not b.waiting


def test_a_node_still_importing_past_the_limit_is_named_though_it_uses_cpu():
    b = StartBarrier(enabled=True)
    with pytest.raises(RunFailure, match="still importing") as failure:
        _wait(b, {"pen_estimator": _start(b, "pen_estimator", "cpu", "30", first="-")}, timeout=0.5)
    assert failure.value.node == "pen_estimator"
    assert STARTUP_TIMEOUT_ENV in str(failure.value)


def test_a_kernel_load_without_cpu_progress_is_named(monkeypatch):
    monkeypatch.setattr(barrier_mod, "NO_PROGRESS_S", 1.0)
    b = StartBarrier(enabled=True)
    with pytest.raises(RunFailure, match="loading its numba kernels made no progress"):
        _wait(b, {"pen_controller": _start(b, "pen_controller", "sleep", "30", first="loading")}, timeout=0.5)


def test_a_compile_without_cpu_progress_is_named_with_the_setting(monkeypatch):
    monkeypatch.setattr(barrier_mod, "NO_PROGRESS_S", 1.0)
    b = StartBarrier(enabled=True)
    with pytest.raises(RunFailure) as failure:
        _wait(b, {"pen_sim": _start(b, "pen_sim", "sleep", "30")}, timeout=0.5)
    assert failure.value.node == "pen_sim"
    assert "compiling its numba kernels made no progress" in str(failure.value)
    assert STARTUP_TIMEOUT_ENV in str(failure.value)


def test_a_stopped_node_is_named_at_once():
    b = StartBarrier(enabled=True)
    proc = _start(b, "pen_estimator", "sleep", "30")
    proc.send_signal(signal.SIGSTOP)
    with pytest.raises(RunFailure, match="stopped") as failure:
        _wait(b, {"pen_estimator": proc}, timeout=60.0)
    assert failure.value.node == "pen_estimator"


def test_the_startup_limit_is_a_setting(monkeypatch):
    monkeypatch.setenv(STARTUP_TIMEOUT_ENV, "90")
    assert startup_timeout_s() == 90.0
    monkeypatch.setenv(STARTUP_TIMEOUT_ENV, "soon")
    with pytest.raises(ValueError, match=STARTUP_TIMEOUT_ENV):
        startup_timeout_s()
