"""Load a node's numba kernels before it joins the graph, and say so when that means compiling.

numba's cache (``cache=True``) is filled by ``make venv`` (:mod:`pen_hand.core.kernels`); a node
then loads its kernels in about 0.2 s.  On a cold cache (a fresh ``$NUMBA_CACHE_DIR``, a kernel
source changed since the set-up, another Python) the first load compiles: 6-10 s of CPU for the
plant (``benchmarks/compile_speed.py``), tens of seconds of wall time on a busy machine.  That happens here, before the node says
"imported" at the orchestrator's start barrier: the node is not yet on the graph, so nothing
waits for its topics, and it tells the barrier (and its log) that it is compiling, so the
orchestrator keeps waiting while the compile uses CPU (:mod:`pen_hand.ros.barrier`).  No rclpy.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterable

__all__ = ["LOADING", "COMPILING", "NOTICE_AFTER_S", "cache_location", "warm_up"]

#: the line a node writes on the start barrier's pipe when its kernels start loading (imports done):
#: from then on the barrier waits past its limit while the node's CPU time grows, since a load that
#: turns out to be a compile is announced only after :data:`NOTICE_AFTER_S` of CPU, which a busy
#: machine may take longer than the limit to give it
LOADING = b"loading\n"
#: the line a node writes on the start barrier's pipe while it compiles (before "imported")
COMPILING = b"compiling\n"
#: a load from the cache costs ~0.2 s of CPU (more wall time on a busy machine); a warm-up that has used
#: this much CPU is compiling, and is announced
NOTICE_AFTER_S = 2.0
#: how often the warm-up's CPU time is looked at [s]
POLL_S = 0.25


def cache_location() -> str:
    """Where numba keeps the compiled kernels, as a user would look for them."""
    return os.environ.get("NUMBA_CACHE_DIR") or "__pycache__ beside each kernel's source"


def warm_up(
    name: str,
    kernels: Iterable[Callable[[], None]],
    barrier_fd: int | None = None,
    notice_after_s: float = NOTICE_AFTER_S,
    log: Callable[[str], None] = lambda text: print(text, file=sys.stderr, flush=True),
) -> float:
    """Call every kernel's warm-up; if that takes longer than ``notice_after_s``, say it is compiling.

    Parameters
    ----------
    name : str
        The node (in the log lines).
    kernels : iterable of callable
        Warm-up functions (``pen_sim_node.core.kernel.warm_up``, ...), called in order.
    barrier_fd : int, optional
        The write end of the start barrier's pipe: :data:`LOADING` is written on it first, and
        :data:`COMPILING` once the warm-up is seen to compile (the pipe stays open for the node's
        "imported").
    notice_after_s : float
        CPU seconds (of this process) after which the warm-up is a compile, and is announced.
    log : callable
        Where the announcement goes (the node's log: stderr).

    Returns
    -------
    float
        Wall seconds the warm-up took.
    """
    kernels = tuple(kernels)
    if not kernels:
        return 0.0
    if barrier_fd is not None:
        try:
            os.write(barrier_fd, LOADING)
        except OSError:
            pass
    t0 = time.monotonic()
    cpu0 = time.process_time()
    announced = threading.Event()
    finished = threading.Event()

    def announce() -> None:
        announced.set()
        log(
            f"{name}: compiling its numba kernels (a cold cache: {cache_location()}); "
            "once, some seconds of CPU, then cached"
        )
        if barrier_fd is not None:
            try:
                os.write(barrier_fd, COMPILING)
            except OSError:
                pass

    def watch() -> None:
        while not finished.wait(POLL_S):
            if time.process_time() - cpu0 > notice_after_s:
                announce()
                return

    watcher = threading.Thread(target=watch, name="jit-warmup-watch", daemon=True)
    watcher.start()
    try:
        for kernel in kernels:
            kernel()
    finally:
        finished.set()
        watcher.join()
    took = time.monotonic() - t0
    if announced.is_set():
        log(f"{name}: numba kernels compiled and cached in {took:.1f} s")
    return took
