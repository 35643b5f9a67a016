"""A node that has not joined the graph yet always ends when its start is stopped: at its first SIGINT, even one
that lands in a ctypes callback (llvmlite's, during numba's kernel load, drops what is raised there), and when
the orchestrator closes its stdin without "go" (``Processes.stop`` does, before its SIGINTs)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from pipe_reads import read_until

from pen_common.core.environment import BARRIER_ENV
from pen_hand.ros import processes

#: a node process: ``spin`` of a factory that says "created"; argv[1] "callback" warms up with a kernel whose
#: ctypes callback receives the process's own SIGINT (as llvmlite's object-cache callback did)
NODE = """
import ctypes, os, signal, sys
from pen_common.ros.spin import spin

def interrupted_in_a_callback():
    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(100_000):  # the handler runs here, inside the callback
            pass
    ctypes.CFUNCTYPE(None)(callback)()
    print("warmed up", flush=True)  # the control: what was raised in the callback did not end the warm-up

def factory():
    print("created", flush=True)
    raise SystemExit("the node was made")  # spin says it and ends with 2

warm_up = (interrupted_in_a_callback,) if sys.argv[1] == "callback" else ()
sys.exit(spin(factory, args=["probe"], warm_up=warm_up, name="probe"))
"""


def _start(mode: str) -> tuple[subprocess.Popen, int]:
    """The node behind a start barrier (its stdin a pipe), and the barrier pipe's read end."""
    r, w = os.pipe()
    p = subprocess.Popen(
        [sys.executable, "-c", NODE, mode],
        env={**os.environ, BARRIER_ENV: str(w)},
        pass_fds=(w,),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    os.close(w)
    return p, r


def _said(r: int, timeout: float = 120.0) -> str:
    """What the node said on the barrier pipe until it closed it (or ``timeout`` seconds passed)."""
    try:
        return read_until(r, timeout).decode()
    finally:
        os.close(r)


def test_a_sigint_that_lands_in_a_ctypes_callback_still_ends_the_node_before_it_joins():
    p, r = _start("callback")
    try:
        p.wait(timeout=120)  # its stdin stays open: nothing but the signal may end it
    finally:
        p.kill()
        p.stdin.close()
    out, err = p.stdout.read(), p.stderr.read()
    assert "Exception ignored" not in err, err  # ended in the handler, not raised into the callback
    assert "imported" not in _said(r)
    assert (p.returncode, out) == (0, ""), (p.returncode, out, err)


def test_a_start_called_off_at_the_barrier_ends_the_node_and_go_starts_it():
    for word, code, created in (("", 0, False), ("go\n", 2, True)):
        p, r = _start("none")
        try:
            assert _said(r) == "imported\n"  # it waits at the barrier now
            out, err = p.communicate(input=word, timeout=120)  # then its stdin ends, with or without "go"
        finally:
            p.kill()
        assert p.returncode == code and ("created" in out) == created, (word, p.returncode, out, err)
        assert ("called off" in err) == (not created), err


#: a node process whose SIGINT is lost (blocked) while it waits at the barrier: only its stdin's end ends it
DEAF = (
    "import signal, sys\n"
    "signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})\n"
    "print('up', flush=True)\n"
    "sys.exit(0 if sys.stdin.readline() == '' else 4)\n"
)


def test_stop_calls_off_the_start_of_a_node_that_lost_its_sigint(tmp_path):
    procs = processes.NodeProcesses(tmp_path)
    procs.start("deaf", [sys.executable, "-c", DEAF], {})
    deadline = time.monotonic() + 60
    while "up" not in procs.log_path("deaf").read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    codes = procs.stop(grace=30.0)  # without the call-off: killed after the 30 s
    assert codes == {"deaf": 0} and procs.killed == {}, (codes, procs.killed)
