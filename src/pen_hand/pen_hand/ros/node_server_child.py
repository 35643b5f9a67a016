"""The node server's child side (:mod:`pen_hand.ros.node_server`): a forked child becomes the node.

:func:`become` sets the child up as ``python -m <module>`` would find itself (descriptors at their
numbers, its own session and name, the request's environment, working directory and standard streams,
default signals, the death signal, ``SCHED_FIFO`` when asked) and runs the module as ``__main__``.
"""

from __future__ import annotations

import io
import os
import runpy
import signal
import sys
import time

from pen_common.ros import graph
from pen_hand.ros.processes import PR_SET_NAME, prctl, realtime_priority_setter, set_pdeathsig

__all__ = ["ChildExit", "become", "name_process"]


def name_process(module: str) -> None:
    """The child's name in ``ps`` and ``top`` (``/proc/PID/comm``): its node's, not the server's ``python``."""
    name = graph.NODE_OF_MODULE.get(module, module)
    prctl(PR_SET_NAME, name.encode()[:15])


class ChildExit(BaseException):
    """How a forked child's node ended, carried out of the server's frames to the top of the program
    (:func:`pen_hand.ros.node_server.main`), so that the child ends through the interpreter's own exit
    (threads joined, ``atexit``, finalization).  A ``BaseException`` that wraps whatever the module
    raised: no ``except Exception`` or ``except OSError`` of the server's catches it on the way, and
    the server's ``finally`` blocks do nothing in a child (they check the pid).

    ``outcome``: ``None`` (the module returned), the module's ``SystemExit``, or any other exception
    it raised (re-raised at the top: a traceback and 1, or an uncaught Ctrl-C's death by SIGINT)."""

    def __init__(self, outcome: BaseException | None):
        super().__init__(outcome)
        self.outcome = outcome


def become(request: dict, fds: list[int], ready_w: int, own: list) -> None:
    """In the forked child: become the node and run it; never returns, raises :class:`ChildExit`.

    A set-up that fails is said to the server, which refuses the request, and ends the child (127).
    Signals stay blocked (as the server blocked them around the fork) until the child's own
    dispositions are in place."""
    server, ready = os.getppid(), ready_w
    try:
        signal.set_wakeup_fd(-1)  # first: the server's wake-up socket is closed below, its number reused
        ready = _descriptors(request["targets"], fds, ready_w, own)
        _signals(request["attributes"]["ignored_signals"])
        os.setsid()
        name_process(request["module"])
        set_pdeathsig()
        if os.getppid() != server:  # the server died before the death signal was set
            os._exit(1)
        _attributes(request["attributes"])
        if request["rt_priority"] > 0:
            realtime_priority_setter(request["rt_priority"])()
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        time.tzset()
        sys.dont_write_bytecode = bool(request["env"].get("PYTHONDONTWRITEBYTECODE"))
        sys.argv = [request["module"], *request["argv"]]  # runpy sets argv[0] to the module's file
        sys.path[0] = request["cwd"]  # what python -m puts first
        _streams(bool(request["env"].get("PYTHONUNBUFFERED")))
        sys.modules.pop(request["module"], None)  # run as __main__ only, as python -m runs it
        os.write(ready, b"ok")
        os.close(ready)
    except BaseException as exc:  # noqa: BLE001 - said to the server, which refuses the request
        try:
            os.write(ready, f"{type(exc).__name__}: {exc}".encode())
        finally:
            os._exit(127)
    signal.pthread_sigmask(signal.SIG_SETMASK, request_mask(request))
    try:
        runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
    except BaseException as exc:  # noqa: BLE001 - carried to the top, re-raised there
        raise ChildExit(exc) from None
    raise ChildExit(None)


def request_mask(request: dict) -> set[int]:
    """The signal mask the child runs with: the asking process's (a fresh child inherits it)."""
    return set(request["attributes"].get("blocked_signals", []))


def _descriptors(targets: list[int], fds: list[int], ready_w: int, own: list) -> int:
    """The passed descriptors at their numbers, nothing else open but the ready pipe (as ``close_fds``);
    the ready pipe's new number."""
    import fcntl

    above = max([2, *targets]) + 1  # copies above every target, so that no dup2 lands on one in use
    moved = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, above) for fd in fds]
    ready = fcntl.fcntl(ready_w, fcntl.F_DUPFD_CLOEXEC, above)
    for thing in own:  # the server's sockets and selector, closed through their objects
        thing.close()
    for fd in {*fds, ready_w}:
        os.close(fd)
    for fd, target in zip(moved, targets):
        os.dup2(fd, target, inheritable=True)
    keep = {*targets, ready}
    for name in os.listdir("/proc/self/fd"):
        fd = int(name)
        if fd not in keep:
            try:
                os.close(fd)
            except OSError:  # the listing's own descriptor, gone
                pass
    return ready


def _signals(ignored: list[int]) -> None:
    """The dispositions a fresh interpreter would start with: what its parent ignored stays ignored
    (SIGINT and SIGTERM excepted: the orchestrator's children get them back), the rest default; then
    Python's own (SIGINT raises KeyboardInterrupt; SIGPIPE and SIGXFSZ ignored)."""
    signal.set_wakeup_fd(-1)
    for signum in signal.valid_signals():
        if signum in (signal.SIGKILL, signal.SIGSTOP):
            continue
        keep_ignored = signum in ignored and signum not in (signal.SIGINT, signal.SIGTERM)
        try:
            signal.signal(signum, signal.SIG_IGN if keep_ignored else signal.SIG_DFL)
        except (OSError, ValueError):  # real-time signals the C library keeps
            pass
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for signum in (signal.SIGPIPE, signal.SIGXFSZ):
        signal.signal(signum, signal.SIG_IGN)


def _attributes(attributes: dict) -> None:
    """The asking process's limits, umask, niceness and CPUs, which a fresh child would inherit from it.
    One the server cannot give (a hard limit above its own, a niceness below its own without the
    privilege) raises, saying which: the request is refused and that node started fresh."""
    import resource

    for name, (soft, hard) in attributes["rlimits"].items():
        which = getattr(resource, name)
        try:
            resource.setrlimit(which, (soft, hard))
        except (OSError, ValueError) as exc:
            raise ValueError(f"{name} {soft, hard}: the server has {resource.getrlimit(which)} ({exc})") from None
    os.umask(attributes["umask"])
    try:
        os.setpriority(os.PRIO_PROCESS, 0, attributes["nice"])
    except OSError as exc:
        raise ValueError(
            f"niceness {attributes['nice']}: the server's is {os.getpriority(os.PRIO_PROCESS, 0)} ({exc})"
        ) from None
    os.sched_setaffinity(0, attributes["affinity"])


def _streams(unbuffered: bool) -> None:
    """sys.stdin, stdout and stderr on descriptors 0-2, buffered as a fresh interpreter's
    (``PYTHONUNBUFFERED``: written through)."""
    encoding, errors = sys.stdout.encoding, sys.stdout.errors
    sys.stdin = open(0, encoding=encoding, closefd=False)
    if unbuffered:
        sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), encoding, errors, write_through=True)
        sys.stderr = io.TextIOWrapper(
            io.FileIO(2, "w", closefd=False), encoding, "backslashreplace", write_through=True
        )
    else:
        sys.stdout = open(1, "w", encoding=encoding, errors=errors, closefd=False)
        sys.stderr = open(2, "w", encoding=encoding, errors="backslashreplace", buffering=1, closefd=False)
