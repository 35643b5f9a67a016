"""The start barrier: every node imports first, then all create their DDS participants at once.

DDS participants that come up within a fraction of a second of each other
discover each other at once; one that joins later waits for the others'
periodic announcement (3 s in Fast DDS).  So each node process gets the write
end of a pipe (``$PEN_HAND_BARRIER_FD``), says "imported" on it once its
modules are loaded and then waits on its stdin; when every node has said it,
the orchestrator writes "go" to all of them
(``pen_common.ros.node_shell.wait_at_start_barrier`` is the node's side).
``$PEN_HAND_START_BARRIER=0`` switches the barrier off (the benchmark's
comparison).  No rclpy at import time.

A node loads its numba kernels before it says "imported" ("loading" on the same pipe once its
imports are done); on a cold cache that is a compile of tens of seconds on a busy machine, which
the node announces with a "compiling" line once it has used some CPU
(:mod:`pen_common.core.jit_warmup`).  The start-up limit (:func:`startup_timeout_s`,
``$PEN_HAND_STARTUP_TIMEOUT``) does not end a kernel load or compile that makes progress: past
it, such a node is waited for as long as its CPU time grows (``/proc/PID/stat``), up to
:data:`COMPILE_MAX_FACTOR` times the limit.  (A compile is announced only after seconds of CPU,
which a busy machine may take longer than the limit to give: waiting on "compiling" alone ended a
compiling controller as "still importing".)  A node still importing past the limit is named; one
that is stopped (SIGSTOP) is named at once.
"""

from __future__ import annotations

import math
import os
import select
import time
from collections.abc import Callable, Iterable, Mapping
from typing import IO

from pen_common.core.environment import BARRIER_ENV, seconds_from_environment
from pen_hand.ros import proc_stat
from pen_hand.ros.run_failure import RunFailure

__all__ = [
    "ENABLE_ENV",
    "STARTUP_TIMEOUT_S",
    "STARTUP_TIMEOUT_ENV",
    "COMPILE_MAX_FACTOR",
    "NO_PROGRESS_S",
    "startup_timeout_s",
    "StartBarrier",
]

#: environment variable: ``"0"`` starts the nodes without the barrier
ENABLE_ENV = "PEN_HAND_START_BARRIER"
#: seconds for every node to load (kernels from the cache included) and, after "go", for the graph to
#: connect; measured: 2-15 s on this 2-core machine at load 1-8
STARTUP_TIMEOUT_S = 60.0
#: the environment variable that overrides :data:`STARTUP_TIMEOUT_S`
STARTUP_TIMEOUT_ENV = "PEN_HAND_STARTUP_TIMEOUT"
#: a node loading or compiling its kernels is waited for up to this many start-up limits, while it makes progress
COMPILE_MAX_FACTOR = 10.0
#: past the limit, a compiling node whose CPU time has not grown for this long has stopped progressing
#: (a compile is pure CPU: on 2 cores shared by 8 busy processes it still gets some every second)
NO_PROGRESS_S = 10.0
#: while a node compiles, a progress line this often [s]
SAY_EVERY_S = 15.0


def startup_timeout_s() -> float:
    """:data:`STARTUP_TIMEOUT_S`, or ``$PEN_HAND_STARTUP_TIMEOUT`` [s] when set.

    Raises
    ------
    ValueError
        The variable is set to something that is not a number > 0 (named, with its value).
    """
    return seconds_from_environment(STARTUP_TIMEOUT_ENV, STARTUP_TIMEOUT_S)


def limit_hint(limit: float | None = None) -> str:
    """The sentence a start-up failure ends with: which setting changes the limit (``limit``: the one in use)."""
    return (
        f"set {STARTUP_TIMEOUT_ENV} (seconds; now {startup_timeout_s() if limit is None else limit:g}) to wait longer"
    )


class StartBarrier:
    """One pipe per node: the node's "imported", then one "go" for all.

    Parameters
    ----------
    enabled : bool, optional
        Default: on unless ``$PEN_HAND_START_BARRIER`` is ``"0"``.  When off,
        every method is a no-op and the nodes start at once.
    """

    def __init__(self, enabled: bool | None = None):
        self.enabled = os.environ.get(ENABLE_ENV, "1") != "0" if enabled is None else enabled
        self.waiting: dict[str, int] = {}  # node -> read end, until it has said "imported"
        self._write_ends: dict[str, int] = {}

    def child_side(self, node: str) -> tuple[dict[str, str], tuple[int, ...]]:
        """Open ``node``'s pipe; what its process needs.

        Parameters
        ----------
        node : str
            The node about to be started.

        Returns
        -------
        env : dict
            Variables to add to the child's environment (the pipe's write end).
        pass_fds : tuple of int
            File descriptors the child must inherit.
        """
        if not self.enabled:
            return {}, ()
        read_end, write_end = os.pipe()
        self.waiting[node] = read_end
        self._write_ends[node] = write_end
        return {BARRIER_ENV: str(write_end)}, (write_end,)

    def spawned(self, node: str) -> None:
        """The process of ``node`` is started: close this side's copy of its write end."""
        fd = self._write_ends.pop(node, None)
        if fd is not None:
            os.close(fd)

    def wait(
        self,
        *,
        timeout: float,
        check: Callable[[], None],
        interrupted: Callable[[], object],
        pids: Mapping[str, int] | None = None,
        say: Callable[[str], None] = lambda text: None,
    ) -> None:
        """Wait until every node has said "imported".

        Parameters
        ----------
        timeout : float
            Seconds; a node silent longer has not started, unless it said "loading" (or
            "compiling") and its CPU time still grows (then up to :data:`COMPILE_MAX_FACTOR` times this).
        check : callable
            Called every 50 ms; raises (:class:`RunFailure`) when a process died.
        interrupted : callable
            Truthy once Ctrl-C or SIGTERM arrived.
        pids : mapping, optional
            Process id per node: its CPU progress and run state are read from ``/proc``.
        say : callable
            Progress lines (a node compiling).

        Raises
        ------
        RunFailure
            A node did not start within ``timeout`` (the first by name), stopped progressing
            while compiling, or was stopped by a signal: named, with why and the setting.
        KeyboardInterrupt
            Interrupted while waiting.
        """
        t0 = time.monotonic()
        pids = dict(pids or {})
        waiting = self.waiting
        loading: dict[str, float] = {}  # node -> when it said its kernels started loading
        compiling: dict[str, float] = {}  # node -> when it said so
        cpu: dict[str, tuple[float, float]] = {}  # node -> (CPU seconds, when they last grew)
        stopped_since: dict[str, float] = {}
        said_at = 0.0
        while waiting:
            if interrupted():
                raise KeyboardInterrupt
            check()
            now = time.monotonic()
            for node in sorted(waiting):
                stat = proc_stat.read(pids[node]) if node in pids else None
                if stat is None:
                    continue
                if stat.stopped:
                    since = stopped_since.setdefault(node, now)
                    if now - since > proc_stat.STOPPED_FOR_S:
                        raise RunFailure(node, f"is stopped (state {stat.state}: SIGSTOP?) during start-up", hung=True)
                else:
                    stopped_since.pop(node, None)
                last = cpu.get(node)
                if last is None or stat.cpu_s > last[0]:
                    cpu[node] = (stat.cpu_s, now)
            if now - t0 > timeout:
                self._give_up_or_wait(now - t0, timeout, now, loading, compiling, cpu)
            if compiling and now - said_at > SAY_EVERY_S:
                said_at = now
                say(
                    "pen-hand: waiting for "
                    + ", ".join(
                        f"{n} (compiling its numba kernels, {cpu.get(n, (0.0, 0.0))[0]:.0f} s of CPU)"
                        for n in sorted(compiling)
                        if n in waiting
                    )
                    + f" [{now - t0:.0f} s]"
                )
            ready, _, _ = select.select(list(waiting.values()), [], [], 0.05)
            for node in [n for n, fd in waiting.items() if fd in ready]:
                text = os.read(waiting[node], 256)
                if b"imported" in text or not text:  # not text: the write end closed (checked as a death)
                    os.close(waiting.pop(node))
                    loading.pop(node, None)
                    compiling.pop(node, None)
                    continue
                if b"loading" in text:
                    loading.setdefault(node, now)
                if b"compiling" in text and node not in compiling:
                    loading.setdefault(node, now)
                    compiling[node] = now
                    said_at = 0.0

    def _give_up_or_wait(
        self,
        waited: float,
        timeout: float,
        now: float,
        loading: Mapping[str, float],
        compiling: Mapping[str, float],
        cpu: Mapping[str, tuple[float, float]],
    ) -> None:
        """Past the limit: raise for the first node not worth waiting for, else return (keep waiting)."""
        hint = limit_hint(timeout)
        for node in sorted(self.waiting):
            used, grew_at = cpu.get(node, (float("nan"), now))
            if node not in loading:
                cpu_text = "" if math.isnan(used) else f"; {used:.1f} s of CPU used"
                raise RunFailure(node, f"did not start within {timeout:g} s (still importing{cpu_text}); {hint}")
            doing = "compiling" if node in compiling else "loading"
            if now - grew_at > NO_PROGRESS_S:
                raise RunFailure(
                    node,
                    f"did not start within {waited:.0f} s: {doing} its numba kernels made no progress for "
                    f"{now - grew_at:.0f} s ({used:.1f} s of CPU used); {hint}",
                )
            if waited > COMPILE_MAX_FACTOR * timeout:
                raise RunFailure(
                    node,
                    f"did not start within {waited:.0f} s: still {doing} its numba kernels ({used:.1f} s of CPU "
                    f"used; `make venv` compiles them once beforehand); {hint}",
                )

    def release(self, stdins: Iterable[IO[bytes] | None]) -> None:
        """Say "go" to every node (on its stdin, which is then closed)."""
        if not self.enabled:
            return
        for stdin in stdins:
            if stdin is None:
                continue
            try:
                stdin.write(b"go\n")
                stdin.close()
            except (OSError, AttributeError):
                pass
