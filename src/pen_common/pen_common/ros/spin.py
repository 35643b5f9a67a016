"""Spinning a node process: the executor, the start barrier, signals and exit codes.

Every node's ``main`` is ``spin(NodeClass)``; the orchestrator and the
recorder use :func:`make_executor` too.
"""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import traceback
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pen_common.core import jit_warmup
from pen_common.core.environment import BARRIER_ENV
from pen_common.ros import identified, stall_probe

__all__ = [
    "barrier_fd",
    "make_executor",
    "node_label",
    "wait_at_start_barrier",
    "start_stall_probe",
    "spin",
    "stop_requested",
    "end_process",
]


#: how long the spin loop's ``spin_once`` may wait for an event [s]: a stop signal is acted on within it
SPIN_SLICE_S = 0.05

#: the stop signals (SIGINT, SIGTERM) :func:`spin` has seen in this process
_stop_signals: list[int] = []


def stop_requested() -> bool:
    """Whether this process has been asked to stop (SIGINT or SIGTERM, seen by :func:`spin`).

    A node's own blocking wait checks it and gives up: ``pen_sim``'s wait at the end of a run for every
    subscriber's acknowledgements (Fast DDS acknowledges at its next heartbeat: up to a second) is
    pointless once the orchestrator, whose recorder has every message, has asked it to stop."""
    return bool(_stop_signals)


def make_executor():
    """The executor of every node (``$PEN_HAND_EXECUTOR``: single or events)."""
    if os.environ.get("PEN_HAND_EXECUTOR", "events") == "events":
        from rclpy.experimental import EventsExecutor  # lazy: the experimental executor only when chosen

        return EventsExecutor()
    return SingleThreadedExecutor()


def barrier_fd() -> int | None:
    """The write end of the orchestrator's start-barrier pipe (taken out of the environment), if any."""
    fd = os.environ.pop(BARRIER_ENV, None)
    try:
        return int(fd) if fd else None
    except ValueError:
        return None


def wait_at_start_barrier(fd: int | None) -> bool:
    """When started by the orchestrator: say "imported" on ``fd`` and wait for its "go"; whether to go on.

    DDS participants that come up within a fraction of a second of each other
    discover each other at once; one that joins later waits for the others'
    periodic announcement (3 s in Fast DDS).  So every node creates its
    participant at the orchestrator's "go", sent once all have imported
    their modules (and loaded their kernels).  Without ``$PEN_HAND_BARRIER_FD``
    (``ros2 run``, ``ros2 launch``) nothing waits.

    False when stdin ends without "go": the orchestrator called the start off (it closes every
    node's stdin before its SIGINT).  That ends a node whose SIGINT was lost (:func:`spin` says
    how one was: that ``pen_sim`` waited here until it was killed after the grace).
    """
    if fd is None:
        return True
    try:
        os.write(fd, b"imported\n")
        os.close(fd)
        return sys.stdin.readline().strip() == "go"
    except OSError:
        return True


def node_label(argv: list[str], default: str) -> str:
    """The node's name as its command line sets it (``-r __node:=NAME``), else ``default``."""
    for arg in argv:
        for prefix in ("__node:=", "__name:="):
            if arg.startswith(prefix):
                return arg[len(prefix) :]
    return default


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


def start_stall_probe(node: Node, loop_code) -> stall_probe.StallProbe | None:
    """Watch this (the main) thread and the node's taking threads, which run its per-sample callbacks, for
    stalls (:mod:`pen_common.ros.stall_probe`); None when off.

    ``loop_code``: the spin loop's code object, where the main thread waits between callbacks.
    ``$PEN_HAND_STALL_LIMIT_MS`` sets the limit (default 30 ms, 0 off); what it sees goes to
    ``logs/<node>.stalls.json`` beside the node's timing log when the node stops; a node without a
    timing log (``ros2 run``) has nowhere to write it and runs no probe.
    """
    try:
        limit_s = stall_probe.limit_from_environment()
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    if limit_s <= 0 or not stall_probe.stalls_log_path(str(getattr(node, "timing_log", "") or "")):
        return None
    rclpy_dir = os.path.dirname(rclpy.__file__)
    from pen_common.ros.node_shell import locked_call  # (node_shell imports the messages: only when probing)

    probe = stall_probe.StallProbe(
        limit_s, idle_code=loop_code, idle_paths=(rclpy_dir,), name=node.get_name(), wait_codes=(locked_call.__code__,)
    )
    for thread_id, idle_code, beats, name in identified.delivering_threads(node):
        probe.watch(thread_id, idle_code, beats, name)  # the per-sample callbacks run there
    return probe.start()


def spin(
    node_factory: Callable[[], Node],
    args: list[str] | None = None,
    warm_up: tuple[Callable[[], None], ...] = (),
    name: str = "node",
) -> int:
    """Load the kernels, create the node and spin it until Ctrl-C / SIGTERM / shutdown; exit code.

    ``warm_up``: the node's numba kernels, loaded (or compiled, announced) before the start
    barrier's "imported" (:mod:`pen_common.core.jit_warmup`); ``name``: the node in those lines
    when the command line does not rename it.

    Executor: rclpy's EventsExecutor, driven by a ``spin_once`` loop (its
    ``spin()`` busy-waits and ignores signals).  It halves the graph's tick
    latency against SingleThreadedExecutor, whose wait set is rebuilt on every
    callback (``benchmarks/graph_speed.py``; ``PEN_HAND_EXECUTOR=single``
    switches back).

    Ctrl-C and SIGTERM only set a flag that the loop checks between
    ``spin_once`` calls (at most :data:`SPIN_SLICE_S` apart; a node's own wait
    reads it with :func:`stop_requested`): rclpy's own handler raises
    KeyboardInterrupt wherever the main thread is, and inside an executor
    callback hand-over that surfaced as a RuntimeError instead of a clean exit.
    The flag handler stays installed until the process ends: ``ros2 launch``'s
    Ctrl-C gives each node two SIGINTs (the terminal's to the process group, then
    launch's own), and a second one raised as KeyboardInterrupt inside rclpy's
    teardown aborted the node (exit -6).  Before the node exists (kernels, barrier)
    the first signal ends the process at once (exit 0), as does a start called off
    at the barrier.  Not by a KeyboardInterrupt: raised during numba's kernel load it
    lands in llvmlite's object-cache callback, a ctypes one, which prints and drops it
    ("Exception ignored on calling ctypes callback function"), and the node then waited
    at the barrier until it was killed (``tests/test_start_called_off.py``).
    """
    argv = sys.argv if args is None else args
    stop = _stop_signals
    stop.clear()
    joined = False

    def on_signal(signum, frame) -> None:
        first = not stop
        stop.append(signum)
        if first and not joined:  # still loading or waiting at the barrier: nothing to tear down
            _flush_and_exit(0)

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, on_signal)
    # SIGUSR1: every thread's stack to stderr (the node's log), even when stuck: the orchestrator asks
    # before it kills a node (pen_hand.ros.stacks)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    fd = barrier_fd()
    jit_warmup.warm_up(node_label(argv, name), warm_up, barrier_fd=fd)
    go = wait_at_start_barrier(fd)
    joined = True
    if not go:
        print(f"{node_label(argv, name)}: the start was called off before its go; not starting", file=sys.stderr)
    if stop or not go:
        return 0
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    probe = None
    code = 0
    shut_down = False  # the ROS context shut down under the loop (not by this process's own stop)
    try:
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        freeze_startup_objects()
        probe = start_stall_probe(node, sys._getframe().f_code)
        while rclpy.ok() and not stop:
            try:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
                if probe is not None:
                    probe.beat()
                identified.raise_failure(node)  # a callback's exception on a taking thread: as one of spin_once's
            except RuntimeError:
                if stop or not rclpy.ok():
                    break  # a stop arrived while an event was handed over
                raise
            exit_code = getattr(node, "exit_code", None)
            if exit_code is not None:
                code = exit_code
                break
        shut_down = not stop and not rclpy.ok()
    except KeyboardInterrupt:
        pass
    except ExternalShutdownException:
        shut_down = True
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        code = 2
    except Exception:
        # a crash (a callback's exception): its traceback and exit 1, then the same quick end as any other;
        # left to the interpreter, its teardown with rclpy's and Fast DDS's threads alive aborted the process
        # now and then after the traceback ("terminate called without an active exception", exit -6)
        traceback.print_exc()
        code = 1
    finally:
        # asked to stop (a signal, or the context shut down): the simulator's report of a run cut short,
        # first, since it is small and the run's summary needs it; not after a crash (its traceback says)
        stopped_by = signal.Signals(stop[0]).name if stop else "the ROS context shut down" if shut_down else None
        if node is not None:
            identified.hold_delivery(node)  # no callback on a taking thread while the node ends
            late = identified.take_failure(node)  # a callback's exception the loop did not get to raise
            if late is not None:
                traceback.print_exception(late)
                code = 1
        if node is not None and stopped_by is not None:
            _stop_hook(node, "write_stopped_report", stopped_by)
        if probe is not None:
            probe.stop()
            try:
                probe.write(stall_probe.stalls_log_path(str(getattr(node, "timing_log", "") or "")))
            except OSError as exc:
                print(f"{probe.name}: could not write its stalls log: {exc}", file=sys.stderr)
        if node is not None:
            _stop_hook(node, "write_timing")
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    # here after a crash too (its traceback printed, code 1); only an exception of the teardown itself gets past
    end_process(code)
    return code


def _stop_hook(node: Node, name: str, *args) -> None:
    """Call ``node.<name>(*args)`` if the node has it; a failure is said, never raised (the node must end)."""
    hook = getattr(node, name, None)
    if hook is None:
        return
    try:
        hook(*args)
    except Exception as exc:
        print(f"{node.get_name()}: {name} failed: {exc!r}", file=sys.stderr)


def end_process(code: int) -> None:
    """End this node process now with ``code``, its ROS context finalised and its output flushed, without the
    interpreter's teardown.  (The context's DDS participant is deleted only when no node of it is held: a
    node here is, by its taking threads and its EventsExecutor, so its shared-memory files stay for the
    orchestrator to remove; docs/architecture.md, "Stops", says why it is not destroyed.)

    That teardown frees numba's and LLVM's state and every module: 0.2-0.45 s of CPU in a node process, at
    the end of every run, after everything the node writes is closed (its logs, bag, timing and outcome
    files).  Nothing in numba, llvmlite or rclpy persists anything at exit once the context is finalised."""
    context = rclpy.get_default_context()
    context.destroy()
    _flush_and_exit(code)


def _flush_and_exit(code: int) -> None:
    """``os._exit(code)`` once Python's and the C library's output buffers are flushed (as far as they can be:
    called from a signal handler too, it must end the process whatever a flush raises)."""
    import ctypes

    try:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - closed, None, or a signal's exit inside the stream's own write
                pass
        ctypes.CDLL(None).fflush(None)  # the C library's buffers too (a native library's printf)
    finally:
        os._exit(code)
