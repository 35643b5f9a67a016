"""Spinning a node process: the executor, the start barrier, signals and exit codes.

Every node's ``main`` is ``spin(NodeClass)``; the orchestrator and the
recorder use :func:`make_executor` too.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

__all__ = ["BARRIER_ENV", "make_executor", "wait_at_start_barrier", "spin"]


BARRIER_ENV = "PEN_HAND_BARRIER_FD"


def make_executor():
    """The executor of every node (``$PEN_HAND_EXECUTOR``: single or events)."""
    if os.environ.get("PEN_HAND_EXECUTOR", "events") == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def wait_at_start_barrier() -> None:
    """When started by the orchestrator: say "imported" and wait for its "go".

    DDS participants that come up within a fraction of a second of each other
    discover each other at once; one that joins later waits for the others'
    periodic announcement (3 s in Fast DDS).  So every node creates its
    participant at the orchestrator's "go", sent once all have imported
    their modules.  Without ``$PEN_HAND_BARRIER_FD`` (``ros2 run``) nothing waits.
    """
    fd = os.environ.pop(BARRIER_ENV, None)
    if not fd:
        return
    try:
        os.write(int(fd), b"imported\n")
        os.close(int(fd))
        sys.stdin.readline()
    except OSError:
        pass


def freeze_startup_objects() -> None:
    """Move every object alive after start-up out of the garbage collector's reach (``gc.freeze``).

    A node holds some 130 000 objects once its imports (rclpy, numpy, numba, the messages) and its
    core are built; each full (generation-2) collection walked them all, pausing the node for
    18-91 ms on this 2-core machine under load (measured with ``gc.callbacks`` in loaded real-time
    runs, 2026-12-15): the 90-110 ms stalls that lost the pen (docs/model.md, "Stalls").  They live
    as long as the node, so nothing is lost by never collecting them; what is created later is
    collected as before.
    """
    gc.collect()
    gc.freeze()


def spin(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create the node and spin it until Ctrl-C / SIGTERM / shutdown; exit code.

    Executor: rclpy's EventsExecutor, driven by a ``spin_once`` loop (its
    ``spin()`` busy-waits and ignores signals).  It halves the graph's tick
    latency against SingleThreadedExecutor, whose wait set is rebuilt on every
    callback (``benchmarks/graph_speed.py``; ``PEN_HAND_EXECUTOR=single``
    switches back).

    Ctrl-C and SIGTERM only set a flag that the loop checks between
    ``spin_once`` calls (at most 0.2 s apart): rclpy's own handler raises
    KeyboardInterrupt wherever the main thread is, and inside an executor
    callback hand-over that surfaced as a RuntimeError instead of a clean exit.
    """
    try:
        wait_at_start_barrier()
    except KeyboardInterrupt:
        return 0
    stop: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: stop.append(signum)) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        freeze_startup_objects()
        while rclpy.ok() and not stop:
            try:
                executor.spin_once(timeout_sec=0.2)
            except RuntimeError:
                if stop or not rclpy.ok():
                    break  # a stop arrived while an event was handed over
                raise
            exit_code = getattr(node, "exit_code", None)
            if exit_code is not None:
                code = exit_code
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            write = getattr(node, "write_timing", None)
            if write is not None:
                write()
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return code
