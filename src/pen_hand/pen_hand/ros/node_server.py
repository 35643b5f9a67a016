"""The node server: node processes forked from one that has already imported them and loaded their kernels.

    python -m pen_hand.ros.node_server --socket PATH

A node started fresh spends most of its start-up importing (rclpy, numpy, numba) and loading its numba
kernels: 3.9 CPU-s for the four nodes of a run, 0.7 forked (``benchmarks/node_startup.py``), paid again
by every run.  The server pays it once: it listens on ``PATH`` (a Unix socket), then imports the module
of every node (:data:`pen_common.ros.graph.MODULE`, the recorder's too) and loads every kernel
(:mod:`pen_hand.core.kernels`); a request that came meanwhile waits for that.  For each request it forks a
child that becomes the node as ``python -m <module> <args>`` would: its own session, the request's
environment, working directory, standard streams and inherited descriptors (at their numbers),
``SCHED_FIFO`` when asked, default SIGINT/SIGTERM, SIGKILL when the server dies; then the module runs as
``__main__`` (:func:`runpy.run_module`, :mod:`pen_hand.ros.node_server_child`) and the child ends as the interpreter would (non-daemon threads
joined, ``atexit``, exit code; an uncaught Ctrl-C ends it by SIGINT).

The orchestrator asks it when ``$PEN_HAND_NODE_SERVER`` names its socket (:mod:`pen_hand.ros.served_process`).
Each child belongs to the connection that asked for it: the server sends its pid once it is set up and
its exit status (``Popen.returncode``) when it ends; a connection that closes while its child lives (the
orchestrator died) has the child's process group SIGKILLed, as ``PR_SET_PDEATHSIG`` does for a fresh node.
Only the server's own user may connect (``SO_PEERCRED``), only the modules of the graph are served, and a
request whose environment differs from the server's in what importing fixed (:data:`FIXED_AT_IMPORT`) is
refused with the reason: that node is then started fresh.

Why this file is over 300 lines: the server's loop, its checks of what arrives and its stop are one state machine.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import selectors
import signal
import socket
import stat
import sys
import time
from collections.abc import Callable
from pathlib import Path

from pen_common.ros import graph
from pen_hand.core.threads import SINGLE_THREADED, single_threaded
from pen_hand.ros.domain import RMW_ENV
from pen_hand.ros.node_server_child import ChildExit, become
from pen_hand.ros.processes import STOP_GRACE_S, StopGrace, signal_group
from pen_hand.ros.served_process import peer_uid, whole_number

__all__ = ["FIXED_AT_IMPORT", "FIXED_PREFIXES", "MAX_REQUEST", "MAX_FDS", "refusal", "serve", "main"]

#: environment variables read once, when the server imported the nodes: a request must agree on them
#: (these names, and every name that starts with one of :data:`FIXED_PREFIXES`)
FIXED_AT_IMPORT = ("LD_PRELOAD", "LD_LIBRARY_PATH", RMW_ENV, *SINGLE_THREADED)
FIXED_PREFIXES = ("NUMBA_", "PYTHON")
#: ... except these, which the child honours itself (its streams written through; no bytecode written)
HONOURED = ("PYTHONUNBUFFERED", "PYTHONDONTWRITEBYTECODE")
#: the largest request (JSON) and the most descriptors one may pass
MAX_REQUEST, MAX_FDS = 1 << 20, 16
#: how long a child may take from the fork to "set up" [s]
SETUP_TIMEOUT_S = 10.0
#: how long a client may take to send its request once connected [s]: a stalled one holds up the others
#: (the server is single-threaded), so it is cut off, never waited for
REQUEST_TIMEOUT_S = 5.0
SERVED_MODULES = frozenset(graph.MODULE.values())


#: compared as sets of entries: the ROS wheels' start-up (ros_wheels_bootstrapper) writes it in no fixed order
UNORDERED = ("LD_LIBRARY_PATH",)


def _fixed(env: dict[str, str]) -> dict[str, object]:
    return {
        k: frozenset(filter(None, v.split(os.pathsep))) if k in UNORDERED else v
        for k, v in env.items()
        if (k in FIXED_AT_IMPORT or k.startswith(FIXED_PREFIXES)) and k not in HONOURED
    }


def _attributes_refusal(attributes: dict) -> str | None:
    """Why the process attributes of a request are malformed (None: well formed): each is what
    :func:`pen_hand.ros.served_process.process_attributes` sends, checked before the fork."""
    import resource

    rlimits = attributes["rlimits"]
    if not (
        isinstance(rlimits, dict)
        and all(
            isinstance(name, str)
            and name.startswith("RLIMIT_")
            and hasattr(resource, name)
            and isinstance(pair, list)
            and len(pair) == 2
            and all(whole_number(v) for v in pair)
            for name, pair in rlimits.items()
        )
    ):
        return "rlimits must map RLIMIT_ names of this system to [soft, hard] integers"
    if not (
        whole_number(attributes["umask"]) and 0 <= attributes["umask"] <= 0o777 and whole_number(attributes["nice"])
    ):
        return "umask (0-0o777) and nice must be integers"
    for key in ("affinity", "ignored_signals", "blocked_signals"):
        values = attributes[key]
        if not (isinstance(values, list) and all(whole_number(v) and v >= 0 for v in values)):
            return f"{key} must list non-negative integers"
    valid = {int(s) for s in signal.valid_signals()}
    if not set(attributes["ignored_signals"]) | set(attributes["blocked_signals"]) <= valid:
        return "ignored_signals and blocked_signals must be signals of this system"
    return None


def refusal(request: object) -> str | None:
    """Why ``request`` cannot be served (None: it can): its shape, its module, its environment."""
    if not isinstance(request, dict):
        return "a request is a JSON object"
    module, argv, env = request.get("module"), request.get("argv"), request.get("env")
    if not isinstance(module, str) or module not in SERVED_MODULES:
        return f"module {module!r} is not a node of the graph (served: {', '.join(sorted(SERVED_MODULES))})"
    if not (isinstance(argv, list) and all(isinstance(a, str) for a in argv)):
        return "argv must be a list of strings"
    if not (isinstance(env, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in env.items())):
        return "env must map strings to strings"
    if not isinstance(request.get("cwd"), str) or not isinstance(request.get("rt_priority"), int):
        return "cwd (a string) and rt_priority (an integer) are required"
    targets = request.get("targets")
    if not (isinstance(targets, list) and all(isinstance(t, int) and t >= 0 for t in targets)):
        return "targets must list descriptor numbers"
    attributes = request.get("attributes")
    if not (
        isinstance(attributes, dict)
        and set(attributes) >= {"rlimits", "umask", "nice", "affinity", "ignored_signals", "blocked_signals"}
    ):
        return "attributes (rlimits, umask, nice, affinity, ignored_signals, blocked_signals) are required"
    why = _attributes_refusal(attributes)
    if why is not None:
        return why
    executable, prefix = request.get("executable"), request.get("prefix")
    if not (isinstance(executable, str) and os.path.realpath(executable) == os.path.realpath(sys.executable)):
        return f"the server runs {sys.executable}, the request wants {executable}"
    if prefix != sys.prefix:
        return f"the server's environment is {sys.prefix}, the request's {prefix}"
    mine, theirs = _fixed(dict(os.environ)), _fixed(env)
    differ = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
    if differ:
        return f"the environment differs from the server's in what its imports fixed: {', '.join(differ)}"
    return None


def _send(conn: socket.socket, message: dict) -> None:
    try:
        conn.send(json.dumps(message).encode())
    except OSError:  # the client went away: its child is killed when the connection is seen closed
        pass


class _Server:
    def __init__(self, path: Path, say: Callable[[str], None]):
        self.path, self.say = path, say
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.wake_r, self.wake_w = socket.socketpair()
        self.selector = selectors.DefaultSelector()
        self.children: dict[int, socket.socket | None] = {}  # pid -> the connection it belongs to
        self.conns: dict[socket.socket, int] = {}  # connection -> its child's pid
        self.ended: set[int] = set()  # children ended, their status sent, not yet reaped
        self.pid = os.getpid()
        self.stopping = self.stop_requested = False
        self.graces: dict[int, StopGrace] = {}  # once stopping: each child's SIGINT -> SIGKILL
        self.served = self.refused = 0

    def bind(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and not stat.S_ISSOCK(self.path.stat().st_mode):
            raise SystemExit(f"node_server: --socket {self.path}: exists and is not a socket")
        if self.path.exists():
            probe = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            try:
                probe.connect(str(self.path))
            except ConnectionRefusedError:
                self.path.unlink()  # a dead server's socket
            except OSError as exc:  # another user's (EACCES), or worse: not ours to remove
                raise SystemExit(f"node_server: --socket {self.path}: {exc.strerror}; choose another path") from None
            else:
                raise SystemExit(f"node_server: --socket {self.path}: another node server answers there")
            finally:
                probe.close()
        old = os.umask(0o077)  # the socket is the server's user's alone
        try:
            self.listener.bind(str(self.path))
        finally:
            os.umask(old)
        self.listener.listen(64)

    def loop(self) -> None:
        for end in (self.wake_r, self.wake_w):
            end.setblocking(False)
        signal.set_wakeup_fd(self.wake_w.fileno())
        for signum in (signal.SIGCHLD, signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(signum, self._on_signal)
        self.selector.register(self.listener, selectors.EVENT_READ)
        self.selector.register(self.wake_r, selectors.EVENT_READ)
        while not self.stopping or self.children:
            if self.stop_requested and not self.stopping:
                self._stop()
            self._kill_past_grace(time.monotonic())
            for key, _ in self.selector.select(timeout=1.0):
                if key.fileobj is self.listener:
                    self._accept_safely()
                elif key.fileobj is self.wake_r:
                    self.wake_r.recv(4096)
                else:
                    self._closed(key.fileobj)  # type: ignore[arg-type]  # only connections are left
            self._reap()
        self.selector.close()

    def _on_signal(self, signum: int, frame: object) -> None:
        if signum != signal.SIGCHLD:
            self.stop_requested = True  # acted on by the loop

    def _stop(self) -> None:
        """No new requests; the children still running are stopped as a run would stop them."""
        self.stopping = True
        self.selector.unregister(self.listener)
        self.listener.close()  # a client that asks now is refused at once (and starts its node fresh)
        now = time.monotonic()
        for pid in self.children:
            self._signal(pid, signal.SIGINT)
            self.graces[pid] = StopGrace(pid, STOP_GRACE_S, now)  # the orchestrator's rule

    def _signal(self, pid: int, sig: int) -> None:
        """``sig`` to a child's group (processes.signal_group); what the kernel refuses is said, never raised:
        the server, and every child it serves, must outlive one child that cannot be signalled."""
        try:
            signal_group(pid, sig)
        except OSError as exc:
            self.say(f"node_server: could not send {signal.Signals(sig).name} to {pid}: {exc}")

    def _kill_past_grace(self, now: float) -> None:
        """SIGKILL each child still running past its stop grace (longer while it uses CPU: StopGrace)."""
        for pid, grace in list(self.graces.items()):
            if pid not in self.children:
                del self.graces[pid]
            elif now >= grace.deadline and grace.kill_reason(now) is not None:
                self._signal(pid, signal.SIGKILL)
                del self.graces[pid]

    def _accept_safely(self) -> None:
        """One request; what goes wrong with it is said and ends that request, not the server."""
        try:
            self._accept()
        except Exception as exc:  # noqa: BLE001 - the server serves on
            if os.getpid() != self.pid:  # a forked child's node raised: up to the interpreter's top
                raise
            self.say(f"node_server: a request failed: {type(exc).__name__}: {exc}")

    def _accept(self) -> None:
        conn, _ = self.listener.accept()
        uid = peer_uid(conn)
        if uid != os.getuid():
            self.say(f"node_server: refused a connection of uid {uid}")
            conn.close()
            return
        conn.settimeout(REQUEST_TIMEOUT_S)
        try:
            data, fds, flags, _ = socket.recv_fds(conn, MAX_REQUEST, MAX_FDS)
        except OSError as exc:
            self.say(f"node_server: a request could not be read ({exc})")
            conn.close()
            return
        if not data and not fds:  # a probe (served_process.check_server): it only looked
            conn.close()
            return
        try:
            request, why = _parse(data, flags, fds)
            pid, error = self._fork(request, fds, conn) if request is not None else (None, why)
        finally:
            if os.getpid() == self.pid:  # not in a child on its way out (it closed them itself)
                for fd in fds:
                    os.close(fd)
        if pid is None or error is not None:
            self.refused += 1
            self.say(f"node_server: refused a request: {error}")
            _send(conn, {"refused": error})
            conn.close()
            return
        self.served += 1
        self.children[pid] = conn
        self.conns[conn] = pid
        self.selector.register(conn, selectors.EVENT_READ)
        _send(conn, {"pid": pid})

    def _fork(self, request: dict, fds: list[int], conn: socket.socket) -> tuple[int | None, str | None]:
        """Fork the child and wait for its set-up: (its pid, None) or (pid or None, why it failed)."""
        ready_r, ready_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        # no signal handler of the server's may run in the child: blocked until it has its own
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, signal.valid_signals())
        try:
            pid = os.fork()
        except OSError as exc:  # no fork (no memory, a process limit)
            os.close(ready_r)
            os.close(ready_w)
            return None, f"no fork: {exc}"
        finally:
            if os.getpid() == self.pid:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        if pid == 0:  # the child: raises ChildExit, up to main()
            os.close(ready_r)
            become(request, fds, ready_w, [*self._own_sockets(), conn])
        os.close(ready_w)
        deadline, said = time.monotonic() + SETUP_TIMEOUT_S, b""
        try:
            while (left := deadline - time.monotonic()) > 0 and select.select([ready_r], [], [], left)[0]:
                chunk = os.read(ready_r, 65536)  # the child writes once, then closes (or dies)
                if not chunk:
                    break
                said += chunk
        finally:
            os.close(ready_r)
        if said != b"ok":
            self._signal(pid, signal.SIGKILL)
            self.children[pid] = None  # reaped once it has ended
            return pid, f"the child's set-up failed: {said.decode(errors='replace') or 'it died or hung'}"
        return pid, None

    def _own_sockets(self) -> list:
        return [self.selector, self.listener, self.wake_r, self.wake_w, *self.conns]

    def _closed(self, conn: socket.socket) -> None:
        """A client's connection is readable: it closed (or broke the protocol). Its child, if still
        running, is killed; once ended it is reaped (its pid was held until now, as a zombie)."""
        pid = self._drop(conn)
        if pid in self.ended:
            self._reaped(pid)
        else:
            self._signal(pid, signal.SIGKILL)
            self.children[pid] = None  # nobody to tell: reaped once it has ended

    def _drop(self, conn: socket.socket) -> int:
        """Forget and close a client's connection; its child's pid."""
        pid = self.conns.pop(conn)
        self.selector.unregister(conn)
        conn.close()
        return pid

    def _reap(self) -> None:
        """Every child that has ended: its exit status to its client, which then closes the connection,
        and only then is it reaped, so that its pid cannot be reused while its client may still signal
        it (as a Popen's child stays a zombie until waited for).  Stopping, or with nobody to tell: at once."""
        for pid, conn in list(self.children.items()):
            if pid not in self.ended:
                try:
                    info = os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
                except ChildProcessError:
                    self.children.pop(pid, None)
                    continue
                if info is None or info.si_pid == 0:
                    continue
                self.ended.add(pid)
                if conn is not None:
                    _send(conn, {"returncode": _returncode(info)})
            if pid in self.ended and (conn is None or self.stopping):
                if conn is not None:
                    self._drop(conn)
                self._reaped(pid)

    def _reaped(self, pid: int) -> None:
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
        self.children.pop(pid, None)
        self.ended.discard(pid)


def _returncode(info: os.waitid_result) -> int:
    """``Popen.returncode`` of a ``waitid`` result: the exit code, or minus the signal that ended it."""
    return info.si_status if info.si_code == os.CLD_EXITED else -info.si_status


def _parse(data: bytes, flags: int, fds: list[int]) -> tuple[dict | None, str]:
    """A request read off the socket: (the request, "") or (None, why it is refused)."""
    if flags & (socket.MSG_TRUNC | socket.MSG_CTRUNC):
        return None, "the request was larger than allowed"
    try:
        request = json.loads(data)
    except ValueError as exc:
        return None, f"not JSON ({exc})"
    why = refusal(request)
    if why is None and len(fds) != len(request["targets"]):
        why = f"{len(fds)} descriptors passed for {len(request['targets'])} targets"
    return (None, why) if why is not None else (request, "")


def warm(say: Callable[[str], None]) -> float:
    """Import every served module and load every numba kernel; CPU seconds it took."""
    import importlib

    from pen_hand.core import kernels

    cpu0 = time.process_time()
    for module in sorted(SERVED_MODULES):
        importlib.import_module(module)
    kernels.warm_all(say)
    import gc

    gc.collect()
    gc.freeze()  # the children share these pages: no collection of them copies them
    return time.process_time() - cpu0


def serve(*, socket_path: str | Path, say: Callable[[str], None] = print) -> int:
    """Listen on ``socket_path``, warm up, serve until SIGINT/SIGTERM/SIGHUP (then stop the children); 0."""
    single_threaded(os.environ)  # as every process the hand starts (before numpy)
    server, me = _Server(Path(socket_path), say), os.getpid()
    server.bind()
    try:
        say(f"node_server: listening on {server.path}; importing the nodes and loading their kernels ...")
        cpu = warm(say)
        say(f"node_server: ready ({cpu:.1f} s of CPU to import and load; pid {me})")
        server.loop()
    finally:
        if os.getpid() == me:  # not in a child on its way out
            server.path.unlink(missing_ok=True)
    say(f"node_server: stopped; {server.served} node processes served, {server.refused} requests refused")
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line."""
    ap = argparse.ArgumentParser(prog="python -m pen_hand.ros.node_server", description=__doc__.splitlines()[0])
    ap.add_argument("--socket", required=True, help="the Unix socket to listen on (its folder is created)")
    args = ap.parse_args(argv)
    try:
        return serve(socket_path=args.socket, say=lambda text: print(text, flush=True))
    except ChildExit as child:  # a node forked from the server has ended: as python -m would end
        if child.outcome is None:
            return 0
        raise child.outcome from None  # SystemExit's code; else a traceback and 1, or death by SIGINT


if __name__ == "__main__":
    raise SystemExit(main())
