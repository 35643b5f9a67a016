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
"""

from __future__ import annotations

import os
import select
import time
from collections.abc import Callable, Iterable
from typing import IO

from pen_hand.ros.run_failure import RunFailure

__all__ = ["ENABLE_ENV", "StartBarrier"]

#: environment variable: ``"0"`` starts the nodes without the barrier
ENABLE_ENV = "PEN_HAND_START_BARRIER"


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
        from pen_common.ros.spin import BARRIER_ENV

        read_end, write_end = os.pipe()
        self.waiting[node] = read_end
        self._write_ends[node] = write_end
        return {BARRIER_ENV: str(write_end)}, (write_end,)

    def spawned(self, node: str) -> None:
        """The process of ``node`` is started: close this side's copy of its write end."""
        fd = self._write_ends.pop(node, None)
        if fd is not None:
            os.close(fd)

    def wait(self, *, timeout: float, check: Callable[[], None], interrupted: Callable[[], object]) -> None:
        """Wait until every node has said "imported".

        Parameters
        ----------
        timeout : float
            Seconds; a node silent longer has not started.
        check : callable
            Called every 50 ms; raises (:class:`RunFailure`) when a process died.
        interrupted : callable
            Truthy once Ctrl-C or SIGTERM arrived.

        Raises
        ------
        RunFailure
            A node did not start within ``timeout`` (the first by name).
        KeyboardInterrupt
            Interrupted while waiting.
        """
        deadline = time.monotonic() + timeout
        waiting = self.waiting
        while waiting:
            if interrupted():
                raise KeyboardInterrupt
            check()
            if time.monotonic() > deadline:
                raise RunFailure(sorted(waiting)[0], f"did not start within {timeout:g} s")
            ready, _, _ = select.select(list(waiting.values()), [], [], 0.05)
            for node in [n for n, fd in waiting.items() if fd in ready]:
                os.read(waiting[node], 64)
                os.close(waiting.pop(node))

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
