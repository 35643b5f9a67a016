"""Where a node's threads were when it had to be killed: Python's own stack dump, asked for by signal.

Every node process registers :mod:`faulthandler` on :data:`DUMP_SIGNAL` (``pen_common.ros.spin``): the
interpreter then writes every thread's Python stack to the node's stderr, its log, from a C signal
handler that needs no GIL, so a node stuck in a deadlock or a C call still answers.  Before the
orchestrator SIGKILLs a node (hung, or still running :data:`pen_hand.ros.processes.STOP_GRACE_S`
after SIGINT) it asks for that dump (:func:`dump_stacks`) and says where the node was: a kill that
only says ``-9`` cannot be mended (CI, 2026-12-23: ``pen_estimator`` killed at the end of a run, and
nothing kept of why).  No rclpy.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

__all__ = ["DUMP_SIGNAL", "DUMP_WAIT_S", "dump_stacks", "catches", "innermost_frames"]

#: the signal a node answers with its threads' stacks (faulthandler.register in every node)
DUMP_SIGNAL = signal.SIGUSR1
#: how long the orchestrator waits for the dump to be written [s]
DUMP_WAIT_S = 0.3


def dump_stacks(pid: int, log_path: Path) -> str:
    """Ask process ``pid`` for its threads' stacks and return what it wrote to ``log_path`` ("" if nothing).

    The dump is what the log gained after the signal; a stopped (SIGSTOP) or dead process writes none.
    """
    path = Path(log_path)
    if not catches(pid, DUMP_SIGNAL):  # still importing (before spin()): SIGUSR1 would end it, not dump
        return ""
    try:
        start = path.stat().st_size
        os.kill(pid, DUMP_SIGNAL)
    except OSError:
        return ""
    deadline = time.monotonic() + DUMP_WAIT_S
    text = ""
    while time.monotonic() < deadline:
        time.sleep(0.05)
        try:
            with open(path, "rb") as f:
                f.seek(start)
                now = f.read().decode("utf-8", "replace")
        except OSError:
            return text
        if now and now == text:  # written and no longer growing
            break
        text = now
    return text


def catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (the kernel's ``SigCgt`` mask in
    ``/proc/PID/status``); False when it cannot be read."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (int(signum) - 1) & 1)
    except (OSError, ValueError, IndexError):
        pass
    return False


def innermost_frames(dump: str, n: int = 4) -> list[str]:
    """The ``n`` innermost frames of the main thread in a :func:`dump_stacks` text, as faulthandler writes
    them (``File "...", line N in function``).  faulthandler lists the threads newest first, so the main
    thread is the last block, and each block innermost frame first."""
    blocks: list[list[str]] = []
    for line in dump.splitlines():
        if line.startswith(("Thread 0x", "Current thread 0x")):
            blocks.append([])
        elif blocks and line.strip().startswith("File "):
            blocks[-1].append(line.strip())
    return blocks[-1][:n] if blocks else []
