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
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TypeGuard

from pen_common.ros import graph
from pen_hand.ros import proc_stat

__all__ = [
    "NODE_SERVER_ENV",
    "Refused",
    "RunningServer",
    "ServedProcess",
    "check_server",
    "peer_uid",
    "whole_number",
    "servable",
    "start",
    "start_server",
]

#: the node server's socket: set, the orchestrator has the server start the nodes it can
NODE_SERVER_ENV = "PEN_HAND_NODE_SERVER"

#: how long the server may take to answer a request, or to be ready: it may still be importing and
#: loading the kernels (about 2 s of CPU; a first run's cold cache compiles them)
ANSWER_TIMEOUT_S = 300.0
#: the longest path of a Unix socket (``sun_path`` less its terminating NUL)
MAX_SOCKET_PATH = 107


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
            if proc_stat.alive(self.pid):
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
        if not (code is None or whole_number(code)):
            code = None  # not an exit status: taken as the connection's loss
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


def whole_number(value: object) -> TypeGuard[int]:
    """Whether ``value`` (decoded JSON of the server's protocol) is an integer, a bool not counted as one."""
    return isinstance(value, int) and not isinstance(value, bool)


def peer_uid(conn: socket.socket) -> int:
    """The user id of the process at the other end of a Unix socket (``SO_PEERCRED``: pid, uid, gid)."""
    import struct

    return struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, 12))[1]


def _check_peer(conn: socket.socket, socket_path: str) -> None:
    """Refuse a server of another user: it would get this process's environment and descriptors."""
    uid = peer_uid(conn)
    if uid != os.getuid():
        raise Refused(f"the server at {socket_path} runs as uid {uid}, not this user's {os.getuid()}")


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
        try:
            _check_peer(probe, socket_path)
        except Refused as exc:
            raise OSError(f"${NODE_SERVER_ENV}={socket_path}: {exc}") from None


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
        _check_peer(conn, socket_path)
        request = {
            "attributes": process_attributes(),
            "executable": sys.executable,
            "prefix": sys.prefix,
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
            pid = answer["pid"]
            if not (whole_number(pid) and pid > 1):
                # 0 or -1 would make a later killpg/kill signal this process's group or every process
                raise ValueError(f"the server answered pid {pid!r}, not a child's")
        except (OSError, ValueError, KeyError, TypeError) as exc:  # a server that stops or breaks: start fresh
            raise Refused(f"the node server at {socket_path} failed: {type(exc).__name__}: {exc}") from None
    except BaseException:
        conn.close()
        os.close(stdin_w)
        raise
    finally:
        os.close(stdin_r)
    return ServedProcess(conn, pid, list(cmd), open(stdin_w, "wb"))


class RunningServer:
    """A node server this process started (:func:`start_server`): ``pid``, ``socket``, ``log``; :meth:`stop`."""

    def __init__(self, proc: subprocess.Popen, socket_path: Path, log: Path, folder: Path | None):
        self.proc, self.pid, self.socket, self.log, self._folder = proc, proc.pid, str(socket_path), log, folder

    def stop(self, timeout: float = 30.0) -> int:
        """SIGTERM (the server stops its children as a run would), SIGKILL after ``timeout``; its exit code."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
        return self.proc.returncode


def start_server(
    *, folder: Path | None = None, timeout: float = ANSWER_TIMEOUT_S, dies_with_me: bool = True
) -> RunningServer:
    """Start a node server (``python -m pen_hand.ros.node_server``) and wait until it is ready.

    Parameters
    ----------
    folder : Path, optional
        Where its socket and log go; default a new folder under ``/tmp`` (short: a socket's path is at
        most :data:`MAX_SOCKET_PATH` characters), removed by :meth:`RunningServer.stop`.
    timeout : float
        Seconds it may take to import and load (a cold numba cache compiles).
    dies_with_me : bool
        SIGKILL when this process dies (``PR_SET_PDEATHSIG``), with every node it forked.

    Raises
    ------
    RuntimeError
        It ended, or was not ready within ``timeout`` (its log's end in the message).
    """
    from pen_hand.ros.processes import set_pdeathsig

    own = folder is None
    if folder is None:
        folder = Path(tempfile.mkdtemp(prefix="pen-hand-ns-", dir="/tmp" if os.access("/tmp", os.W_OK) else None))
    sock, log = Path(folder) / "node-server.sock", Path(folder) / "node-server.log"
    if len(str(sock)) > MAX_SOCKET_PATH:
        raise RuntimeError(f"node server: socket path {sock} is longer than {MAX_SOCKET_PATH} characters")
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "pen_hand.ros.node_server", "--socket", str(sock)],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=set_pdeathsig if dies_with_me else None,
        )
    server = RunningServer(proc, sock, log, folder if own else None)
    deadline = time.monotonic() + timeout
    while "node_server: ready" not in log.read_text(errors="replace"):
        if proc.poll() is not None or time.monotonic() > deadline:
            text = log.read_text(errors="replace")[-2000:]
            server.stop()
            raise RuntimeError(f"the node server was not ready (exit {proc.returncode}): {text}")
        time.sleep(0.05)
    return server
