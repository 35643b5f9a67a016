"""A node process started by the node server (:mod:`pen_hand.ros.node_server`), behind the part of
:class:`subprocess.Popen` that :class:`pen_hand.ros.processes.NodeProcesses` uses.

:func:`servable` says whether a command line is one the server can start (``python -m <a node's module>``,
this interpreter); :func:`start` asks the server at ``$PEN_HAND_NODE_SERVER`` and returns a
:class:`ServedProcess`, or raises :class:`Refused` (the server said why, or failed: start the node
fresh); :func:`check_server`, before a run, raises an ``OSError`` naming the variable when nothing
answers there.  The process is not this one's child: its exit
status comes over the connection, and closing the connection (this process ending) kills it.  No rclpy.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping

from pen_common.ros import graph

__all__ = ["NODE_SERVER_ENV", "Refused", "ServedProcess", "check_server", "servable", "start"]

#: the node server's socket: set, the orchestrator has the server start the nodes it can
NODE_SERVER_ENV = "PEN_HAND_NODE_SERVER"

#: how long the server may take to answer a request: it may still be importing and loading the kernels
#: (about 2 s of CPU; a first run's cold cache compiles them)
ANSWER_TIMEOUT_S = 300.0


class Refused(Exception):
    """The node server will not start this node (the reason is the message): start it fresh."""


def servable(cmd: list[str]) -> bool:
    """Whether ``cmd`` is ``[this python, -m, a node's module, ...]``: what the server starts."""
    return len(cmd) >= 3 and cmd[0] == sys.executable and cmd[1] == "-m" and cmd[2] in graph.MODULE.values()


class ServedProcess:
    """A served node: ``pid``, ``args``, ``stdin`` (a pipe), ``returncode``, ``poll``, ``wait``,
    ``send_signal``, ``terminate``, ``kill``, as :class:`subprocess.Popen` has them."""

    def __init__(self, conn: socket.socket, pid: int, args: list[str], stdin):
        self._conn: socket.socket | None = conn
        self.pid, self.args, self.stdin = pid, args, stdin
        self.returncode: int | None = None

    def _take(self, timeout: float | None) -> int | None:
        """The exit status, if it has come (waiting up to ``timeout`` seconds for it)."""
        if self.returncode is not None:
            return self.returncode
        if self._conn is None:  # the server is gone: its death signal (SIGKILL) ends the node
            if _alive(self.pid):
                time.sleep(0.05 if timeout is None else min(timeout, 0.05))
                return None
            self.returncode = -signal.SIGKILL  # assumed: the status went with the server
            return self.returncode
        if not select.select([self._conn], [], [], timeout)[0]:
            return None
        try:
            data = self._conn.recv(4096)
        except OSError:
            data = b""
        try:
            code = json.loads(data)["returncode"] if data else None
        except (ValueError, KeyError, TypeError):
            code = None
        self._conn.close()  # the server reaps the child now
        self._conn = None
        if code is None:
            return self._take(0.0)
        self.returncode = int(code)
        return self.returncode

    def poll(self) -> int | None:
        """The exit code if the process has ended, else None."""
        return self._take(0.0)

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the end (``subprocess.TimeoutExpired`` after ``timeout`` seconds); the exit code."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            code = self._take(None if left is None else min(left, 0.2))
            if code is not None:
                return code
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, float(timeout or 0.0))

    def send_signal(self, sig: int) -> None:
        """Signal the process, unless it has ended."""
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def process_attributes() -> dict:
    """What a fresh child inherits from this process and a forked one must be given: its resource
    limits, umask, niceness, CPUs, and the signals it ignores and blocks."""
    import resource

    with open("/proc/self/status") as f:  # read, not set and reset: another thread may create files
        umask = int(next(line for line in f if line.startswith("Umask:")).split()[1], 8)
    return {
        "rlimits": {
            n: list(resource.getrlimit(getattr(resource, n))) for n in dir(resource) if n.startswith("RLIMIT_")
        },
        "umask": umask,
        "nice": os.getpriority(os.PRIO_PROCESS, 0),
        "affinity": sorted(os.sched_getaffinity(0)),
        "ignored_signals": [int(s) for s in signal.valid_signals() if _ignored(s)],
        "blocked_signals": [int(s) for s in signal.pthread_sigmask(signal.SIG_BLOCK, [])],
    }


def _ignored(signum: int) -> bool:
    try:
        return signal.getsignal(signum) is signal.SIG_IGN
    except (OSError, ValueError):
        return False


def _no_server(socket_path: str, exc: OSError) -> OSError:
    return OSError(
        exc.errno,
        f"${NODE_SERVER_ENV}={socket_path}: no node server answers there ({exc.strerror}); start one "
        f"(python -m pen_hand.ros.node_server --socket {socket_path}) or unset the variable",
    )


def check_server(environ: Mapping[str, str] | None = None) -> None:
    """Before a run: when :data:`NODE_SERVER_ENV` names a socket, that a server listens there
    (``OSError`` naming the variable otherwise); a connection that sends nothing is the server's probe."""
    socket_path = (os.environ if environ is None else environ).get(NODE_SERVER_ENV)
    if not socket_path:
        return
    with socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET) as probe:
        try:
            probe.connect(socket_path)
        except OSError as exc:
            raise _no_server(socket_path, exc) from None


def start(
    socket_path: str,
    cmd: list[str],
    env: Mapping[str, str],
    *,
    stdout: int,
    pass_fds: tuple[int, ...] = (),
    rt_priority: int = 0,
) -> ServedProcess:
    """Have the server at ``socket_path`` start ``cmd`` (:func:`servable`), stdin a pipe, stdout and
    stderr to ``stdout``, ``pass_fds`` inherited at their numbers.

    Raises
    ------
    Refused
        The server refused, saying why, or failed (nothing answers at ``socket_path`` any more, it
        stopped, it broke the protocol): start the node fresh.  Before a run, :func:`check_server`
        makes a socket nobody answers on an error instead.
    """
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    stdin_r, stdin_w = os.pipe()
    try:
        try:
            conn.connect(socket_path)
        except OSError as exc:
            raise Refused(str(_no_server(socket_path, exc))) from None
        request = {
            "attributes": process_attributes(),
            "executable": sys.executable,
            "module": cmd[2],
            "argv": cmd[3:],
            "env": dict(env),
            "cwd": os.getcwd(),
            "rt_priority": rt_priority,
            "targets": [0, 1, 2, *pass_fds],
        }
        try:
            socket.send_fds(conn, [json.dumps(request).encode()], [stdin_r, stdout, stdout, *pass_fds])
            if not select.select([conn], [], [], ANSWER_TIMEOUT_S)[0]:
                raise Refused(f"no answer in {ANSWER_TIMEOUT_S:g} s")
            data = conn.recv(65536)
            answer = json.loads(data) if data else {"refused": "the server closed the connection (stopping?)"}
            if "refused" in answer:
                raise Refused(str(answer["refused"]))
            pid = int(answer["pid"])
        except (OSError, ValueError, KeyError, TypeError) as exc:  # a server that stops or breaks: start fresh
            raise Refused(f"the node server at {socket_path} failed: {type(exc).__name__}: {exc}") from None
    except BaseException:
        conn.close()
        os.close(stdin_w)
        raise
    finally:
        os.close(stdin_r)
    return ServedProcess(conn, pid, list(cmd), open(stdin_w, "wb"))
