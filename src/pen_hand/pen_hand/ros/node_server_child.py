"""The node server's child side (:mod:`pen_hand.ros.node_server`): a forked child becomes the node.

:func:`become` sets the child up as ``python -m <module>`` would find itself (descriptors at their
numbers, its own session and name, the request's environment, working directory and standard streams,
default signals, the death signal, ``SCHED_FIFO`` when asked) and runs the module as ``__main__``.
"""

from __future__ import annotations

import os
import runpy
import signal
import sys

from pen_common.ros import graph

__all__ = ["ChildExit", "become", "name_process"]


def name_process(module: str) -> None:
    """The child's name in ``ps`` and ``top`` (``/proc/PID/comm``): its node's, not the server's ``python``."""
    name = next((n for n, m in graph.MODULE.items() if m == module), module)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(15, name.encode()[:15], 0, 0, 0)  # PR_SET_NAME
    except Exception:  # noqa: BLE001 - a name is a convenience
        pass


class ChildExit(Exception):
    """Raised in a forked child whose module returned: up to :func:`pen_hand.ros.node_server.main`, out of the server's frames, so
    that the child ends through the interpreter's own exit (threads joined, ``atexit``, finalization)."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def become(request: dict, fds: list[int], ready_w: int, own: list) -> None:
    """In the forked child: become the node and run it; never returns.

    What the module raises goes up to the interpreter's top, as under ``python -m`` (``SystemExit``'s
    code, a traceback and 1, an uncaught Ctrl-C's death by SIGINT); a module that returns raises
    :class:`ChildExit` (0).  A set-up that fails is said to the server and ends the child (127)."""
    from pen_hand.ros.processes import default_stop_signals, realtime_priority_setter, set_pdeathsig

    server = os.getppid()
    try:
        signal.set_wakeup_fd(-1)
        for s in (signal.SIGCHLD, signal.SIGHUP):
            signal.signal(s, signal.SIG_DFL)
        default_stop_signals()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # what a fresh interpreter installs
        import fcntl

        high = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 256) for fd in fds]  # above any target
        for thing in own:
            thing.close()
        for fd in fds:
            os.close(fd)
        for fd, target in zip(high, request["targets"]):
            os.dup2(fd, target, inheritable=True)
        for fd in high:
            os.close(fd)
        os.setsid()
        name_process(request["module"])
        set_pdeathsig()
        if os.getppid() != server:  # the server died before the death signal was set
            os._exit(1)
        if request["rt_priority"] > 0:
            realtime_priority_setter(request["rt_priority"])()
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        sys.argv = [request["module"], *request["argv"]]  # runpy sets argv[0] to the module's file
        sys.stdin = open(0, encoding="utf-8", closefd=False)
        sys.stdout = open(1, "w", encoding="utf-8", closefd=False)
        sys.stderr = open(2, "w", encoding="utf-8", errors="backslashreplace", buffering=1, closefd=False)
    except BaseException as exc:  # noqa: BLE001 - said to the server, which refuses the request
        os.write(ready_w, f"{type(exc).__name__}: {exc}".encode())
        os._exit(127)
    os.write(ready_w, b"ok")
    os.close(ready_w)
    runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
    raise ChildExit(0)
