"""The node processes of a run: start, watch, stop.

Why this file is over 300 lines: :class:`NodeProcesses` and the per-process settings it applies (priority, death signal, stop signals).

Each node runs as ``python -m <module> --ros-args --params-file <config>`` in
its own session, its output in ``logs/<node>.log``, and dies with the
orchestrator however the orchestrator ends (``PR_SET_PDEATHSIG``).  Stopping
is SIGINT to every process group, then SIGKILL after :data:`STOP_GRACE_S`, or
later while the process still uses CPU (:data:`STOP_BUSY_FACTOR`: hung means hung,
not slow, as for the watchdog); a hung node is SIGKILLed at once (it may not be
able to handle a signal);
before a kill the node is asked where its threads are (:mod:`pen_hand.ros.stacks`).
Once all have ended, the Fast DDS shared-memory files of the ones that died
without removing them are removed (:mod:`pen_hand.ros.shm`: only files whose
lock a node of this run held, and only once no live process holds it).
No rclpy.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from pen_common.ros import graph
from pen_hand.ros import proc_stat, served_process, shm, stacks
from pen_hand.ros.run_failure import RunFailure

__all__ = [
    "timing_log_path",
    "STOP_GRACE_S",
    "set_pdeathsig",
    "prctl",
    "PR_SET_PDEATHSIG",
    "PR_SET_NAME",
    "node_command",
    "recorder_command",
    "ros_arg",
    "describe_exit",
    "log_tail",
    "NodeProcesses",
    "StopGrace",
    "signal_group",
]

#: ``prctl`` options (linux/prctl.h)
PR_SET_PDEATHSIG, PR_SET_NAME = 1, 15

STOP_GRACE_S = 5.0  # SIGINT -> SIGKILL
#: ... unless the process is still using CPU then (tearing down on a busy machine): checked every
#: STOP_BUSY_CHECK_S, killed at STOP_BUSY_FACTOR x the grace at the latest
STOP_BUSY_FACTOR = 3.0
STOP_BUSY_CHECK_S = 1.0


def signal_group(pid: int, sig: int) -> None:
    """Send ``sig`` to the process group ``pid`` leads (every node is started as its group's leader, so
    that its children get it too), or to the process alone once it leads none; nothing if it is gone."""
    try:
        os.killpg(pid, sig)
    except ProcessLookupError:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


def _cpu_s(pid: int) -> float:
    """CPU seconds process ``pid`` has used (0 when it cannot be read: ended)."""
    stat = proc_stat.read(pid)
    return stat.cpu_s if stat is not None else 0.0


class StopGrace:
    """SIGINT -> SIGKILL for one process, the rule in one home: ``grace`` seconds from ``t0``, longer while
    the process still uses CPU (tearing down on a busy machine), checked every :data:`STOP_BUSY_CHECK_S`
    up to :data:`STOP_BUSY_FACTOR` x ``grace``; one that is blocked is killed at the deadline."""

    def __init__(self, pid: int, grace: float, t0: float):
        self.pid, self.t0 = pid, t0
        self.deadline, self.last = t0 + grace, t0 + STOP_BUSY_FACTOR * grace
        self.cpu, self.checked = _cpu_s(pid), t0

    def kill_reason(self, now: float) -> str | None:
        """At or past :attr:`deadline`: why the process is to be killed now, or None (and a later
        :attr:`deadline`) while it used CPU since the last look and the last limit is not reached."""
        used = _cpu_s(self.pid)
        busy = used - self.cpu >= proc_stat.BUSY_CPU_FRACTION * max(now - self.checked, 1e-3)
        if busy and now < self.last:
            self.cpu, self.checked = used, now
            self.deadline = min(self.last, now + STOP_BUSY_CHECK_S)
            return None
        return f"still running {now - self.t0:.1f} s after SIGINT, {'still busy' if busy else 'blocked'}"


def realtime_priority_setter(priority: int):
    """A ``preexec_fn`` part: in the child before ``exec``, ask for ``SCHED_FIFO`` at ``priority``
    (1-99) so the node and every thread it starts (DDS's too) run before normal-priority work,
    as ros2_control's controller manager asks for its loop; a refusal (no CAP_SYS_NICE, rtprio
    limit 0) leaves the normal policy: the parent reads which one the child got
    (:func:`scheduling_policy`)."""

    def set_priority() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError):
            pass

    return set_priority


def scheduling_policy(pid: int) -> str | None:
    """``fifo``, ``rr``, ``other`` (normal), ... of the process ``pid``; None when it cannot be read."""
    try:
        policy = os.sched_getscheduler(pid)
    except (OSError, AttributeError):
        return None
    names = {getattr(os, n): n[6:].lower() for n in dir(os) if n.startswith("SCHED_") and n != "SCHED_RESET_ON_FORK"}
    return names.get(policy, str(policy))


def default_stop_signals() -> None:
    """In a child before ``exec``: SIGINT and SIGTERM back to their default disposition.

    An ignored signal stays ignored across ``exec``, and Python then installs no handler for it:
    started from a shell that ignores SIGINT (a background job of a script, ``nohup``) or from a
    parent that ignores it while it ends a run, a node would not stop on the orchestrator's
    SIGINT and would be killed after the grace, its logs unwritten."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _preexec(rt_priority: int):
    set_priority = realtime_priority_setter(rt_priority) if rt_priority > 0 else None

    def child() -> None:
        set_pdeathsig()
        default_stop_signals()
        if set_priority is not None:
            set_priority()

    return child


def set_pdeathsig() -> None:
    """In a child before ``exec``: SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``).

    SIGKILL, not SIGTERM: a stopped (SIGSTOP) node keeps a SIGTERM pending
    until it is resumed, so it would outlive a killed orchestrator; SIGKILL
    ends it stopped or not (issue 11).  Nothing graceful is lost: the
    orchestrator stops its nodes itself (SIGINT) on every ending it lives
    through; the death signal fires only when it is killed outright.
    Does nothing where libc's ``prctl`` is not available.
    """
    prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _libc_prctl() -> Callable[..., int] | None:
    """libc's ``prctl``, looked up once, in the parent: the child between ``fork`` and ``exec`` (a
    ``preexec_fn``) must neither import nor load a library.  Another thread of the parent may hold
    a module's import lock at the fork, and the child then waits for it forever: a trial that
    imported the summary's modules on a thread while the nodes were spawned hung one run in ten
    in ``import ctypes`` here."""
    try:
        import ctypes

        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except Exception:  # noqa: BLE001 - no ctypes or no glibc: prctl does nothing, as documented
        return None


_PRCTL = _libc_prctl()


def prctl(option: int, arg: int | bytes) -> None:
    """libc's ``prctl(option, arg)``; does nothing where it is not available (no ``ctypes``, no
    glibc): what it sets (a death signal, a name) is a safeguard or a convenience.  Safe in a
    ``preexec_fn``: it imports and loads nothing (:func:`_libc_prctl`)."""
    if _PRCTL is None:
        return
    try:
        _PRCTL(option, arg, 0, 0, 0)
    except Exception:  # noqa: BLE001 - see above
        pass


def node_command(node: str, config_path: Path, realtime: bool, stop_after: float) -> list[str]:
    """The command line of one node process.

    Parameters
    ----------
    node : str
        One of ``pen_common.ros.graph.NODES``.
    config_path : Path
        The run's resolved parameter file.
    realtime : bool
        ``pen_sim`` and ``pen_controller``: pace by the wall clock instead of lockstep.
    stop_after : float
        ``pen_sim`` only: simulated seconds to run (0: until stopped).

    Returns
    -------
    list of str
        ``[python, -m, module, --ros-args, --params-file, config, -p, name:=value, ...]``: the
        run's parameters of :func:`pen_common.ros.graph.run_parameters` (the launch file's too;
        the recorder is the run's, so every node waits for it), then ``timing_log``.
    """
    cmd = [sys.executable, "-m", graph.MODULE[node], "--ros-args", "--params-file", str(config_path)]
    for key, value in graph.run_parameters(node, realtime=realtime, stop_after=stop_after, recorder=True).items():
        cmd += ["-p", f"{key}:={ros_arg(value)}"]
    if node == graph.SIM:
        # the run's domain is reserved: a stranger on it at start-up is refused unless $PEN_HAND_ALLOW_FOREIGN=1
        cmd += ["-p", f"allow_foreign:={ros_arg(allow_foreign())}"]
    # each node notes its samples' wall-clock instants next to its log (pen_common.ros.stage_timing)
    cmd += ["-p", f"timing_log:={ros_arg(timing_log_path(config_path.parent, node))}"]
    return cmd


def recorder_command(config_path: Path, foxglove_port: int | None = None) -> list[str]:
    """The command line of the recorder process (``pen_hand``: :mod:`pen_hand.ros.recorder`).

    Parameters
    ----------
    config_path : Path
        The run's resolved parameter file (``<run>/config.yaml``): the bag goes to ``<run>/bag``,
        the end-of-recording report to ``<run>/recording.json``.
    foxglove_port : int, optional
        Serve the live view on this port (None: no server).

    Returns
    -------
    list of str
        ``[python, -m, pen_hand.ros.recorder, --ros-args, --params-file, config, -p, out:=..., ...]``;
        ``stop_at_end:=false``: the orchestrator ends the run (and stops the recorder last).
    """
    folder = config_path.parent
    cmd = [sys.executable, "-m", graph.MODULE[graph.RECORDER], "--ros-args", "--params-file", str(config_path)]
    cmd += ["-p", f"out:={ros_arg(folder / 'bag')}", "-p", "stop_at_end:=false"]
    cmd += ["-p", f"report:={ros_arg(folder / 'recording.json')}"]
    if foxglove_port is not None:
        cmd += ["-p", f"foxglove_port:={int(foxglove_port)}"]
    return cmd


#: set to 1: in pen-hand run, pen_sim steps even if a node that is not of the run is on the domain when the graph
#: connects (by hand and in the launch file it does by default)
ALLOW_FOREIGN_ENV = "PEN_HAND_ALLOW_FOREIGN"


def allow_foreign() -> bool:
    """``$PEN_HAND_ALLOW_FOREIGN``: 1/true/yes or 0/false/no/unset; anything else raises ValueError."""
    text = os.environ.get(ALLOW_FOREIGN_ENV, "").strip().lower()
    if text in ("", "0", "false", "no"):
        return False
    if text in ("1", "true", "yes"):
        return True
    raise ValueError(f"${ALLOW_FOREIGN_ENV} = {text!r}: allowed: 1 (allow a foreign node at start-up) or 0 (refuse)")


def ros_arg(value: bool | float | str | Path) -> str:
    """A parameter value as ``--ros-args -p name:=value`` writes it (YAML: ``true``, ``2.0``, ``'lockstep'``).

    rcl reads the value as YAML, so a string goes single-quoted: a run folder named ``r #1`` was cut at its
    `` #`` (a comment; the bag went elsewhere), and one holding ``: `` stopped rcl."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    text = str(value)
    if any(ord(c) < 32 for c in text):
        raise ValueError(f"parameter value {text!r}: allowed: text without control characters (line breaks, tabs)")
    return "'" + text.replace("'", "''") + "'"


def timing_log_path(folder: Path, node: str) -> Path:
    """Where ``node`` of the run in ``folder`` writes its per-sample instants."""
    return Path(folder) / "logs" / f"{node}.timing.json"


def describe_exit(code: int) -> str:
    """A process's return code in words.

    Parameters
    ----------
    code : int
        ``Popen.returncode``: negative for a signal.

    Returns
    -------
    str
        ``"killed by signal 9 (SIGKILL)"`` or ``"exited with code 1"``.
    """
    return f"killed by signal {-code} ({signal.Signals(-code).name})" if code < 0 else f"exited with code {code}"


def log_tail(path: Path, limit: int = 300) -> str:
    """The last line of a log file (at most ``limit`` characters), or ``""``.

    Parameters
    ----------
    path : Path
        The log file (missing or unreadable: ``""``).
    limit : int
        Characters kept from the end of the line.

    Returns
    -------
    str
        The line, without its newline.
    """
    try:
        lines = path.read_text(errors="replace").strip().splitlines()
        return lines[-1][-limit:] if lines else ""
    except OSError:
        return ""


class NodeProcesses:
    """The node processes of one run, with their logs in ``<folder>/logs``.

    Parameters
    ----------
    folder : Path
        The run folder.
    say : callable, optional
        Prints a progress line (``pen-hand: started ...``).
    """

    def __init__(self, folder: Path, say: Callable[[str], None] = lambda text: None):
        self.folder = Path(folder)
        self.say = say
        self.procs: dict[str, subprocess.Popen | served_process.ServedProcess] = {}
        self.logs: dict = {}
        self.exit_codes: dict[str, int | None] = {}
        #: per node, the Fast DDS shared-memory segments and ports it owns (noted while it lives)
        self.shm_owned: dict[str, set[str]] = {}
        #: the shared-memory files removed after the run (those its dead nodes left)
        self.shm_removed: list[str] = []
        self._stopped_since: dict[str, float] = {}
        #: the nodes SIGKILLed at stop: why, and the stacks they dumped first (:mod:`pen_hand.ros.stacks`)
        self.killed: dict[str, dict[str, str]] = {}

    def log_path(self, node: str) -> Path:
        """Where the output of ``node`` goes."""
        return self.folder / "logs" / f"{node}.log"

    def start(
        self,
        node: str,
        cmd: list[str],
        env: Mapping[str, str],
        pass_fds: tuple[int, ...] = (),
        rt_priority: int = 0,
    ) -> subprocess.Popen | served_process.ServedProcess:
        """Start ``node`` (own session, stdin a pipe, output to its log); forked by the node server when
        ``env`` names one (:data:`~pen_hand.ros.served_process.NODE_SERVER_ENV`) and it can start ``cmd``.

        Parameters
        ----------
        node : str
            The node's name (log file and messages).
        cmd : list of str
            Its command line (:func:`node_command`).
        env : mapping
            Its whole environment.
        pass_fds : tuple of int
            File descriptors it inherits (the start barrier's pipe).
        rt_priority : int
            0: the normal scheduling policy; 1-99: ask for ``SCHED_FIFO`` at this priority
            (:func:`realtime_priority_setter`; what was granted: :func:`scheduling_policy`).

        Returns
        -------
        subprocess.Popen or ServedProcess
            The started process.
        """
        (self.folder / "logs").mkdir(exist_ok=True)
        log = open(self.log_path(node), "wb")
        self.logs[node] = log
        server = env.get(served_process.NODE_SERVER_ENV)
        if server and served_process.servable(cmd):
            try:
                self.procs[node] = served_process.start(
                    server, cmd, env, stdout=log.fileno(), pass_fds=pass_fds, rt_priority=rt_priority
                )
            except served_process.Refused as why:
                self.say(f"pen-hand: the node server refused {node} ({why}): started as a fresh process")
            else:
                self.say(f"pen-hand: started {node} (pid {self.procs[node].pid}), forked by the node server")
                return self.procs[node]
        self.procs[node] = subprocess.Popen(
            cmd,
            env=dict(env),
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.PIPE,
            pass_fds=pass_fds,
            start_new_session=True,
            preexec_fn=_preexec(rt_priority),
        )
        self.say(f"pen-hand: started {node} (pid {self.procs[node].pid})")
        return self.procs[node]

    def note_shm(self) -> None:
        """Note the Fast DDS shared-memory files each live node owns (:func:`pen_hand.ros.shm.owned_by`)."""
        for node, p in self.procs.items():
            if p.poll() is None:
                self.shm_owned.setdefault(node, set()).update(shm.owned_by(p.pid))

    def stdins(self) -> list:
        """The stdin pipe of every process, in start order."""
        return [p.stdin for p in self.procs.values()]

    def call_off_start(self) -> None:
        """Close every process's stdin: one still waiting at the start barrier reads its end without "go" and
        ends (exit 0) even when its SIGINT was lost (``pen_common.ros.spin.wait_at_start_barrier``); after
        the go the pipes are closed already."""
        for p in self.procs.values():
            if p.stdin is not None and not p.stdin.closed:
                try:
                    p.stdin.close()
                except OSError:  # a node that died with "go" unread
                    pass

    def check(self, may_end: tuple[str, ...] = ()) -> None:
        """Raise :class:`RunFailure` naming the first process that has ended.

        Parameters
        ----------
        may_end : tuple of str
            Nodes that may end by themselves: exit code 0 of one is no failure.

        Raises
        ------
        RunFailure
            With how it ended and the last line of its log.
        """
        for node, p in self.procs.items():
            code = p.poll()
            if code is not None and not (code == 0 and node in may_end):
                tail = log_tail(self.log_path(node))
                raise RunFailure(
                    node, f"process {p.pid} {describe_exit(code)}" + (f"; last log line: {tail}" if tail else "")
                )

    def check_stopped(self, now: float) -> None:
        """Raise :class:`RunFailure` naming a process stopped by a signal (SIGSTOP) for :data:`~pen_hand.ros.proc_stat.STOPPED_FOR_S`:
        while the graph connects, a stopped node would otherwise be seen only when the start-up limit ends."""
        for node, p in self.procs.items():
            stat = proc_stat.read(p.pid)
            if stat is None or not stat.stopped:
                self._stopped_since.pop(node, None)
            elif now - self._stopped_since.setdefault(node, now) > proc_stat.STOPPED_FOR_S:
                raise RunFailure(
                    node, f"process {p.pid} is stopped (state {stat.state}: SIGSTOP?) during start-up", hung=True
                )

    def ended(self, node: str) -> bool:
        """Whether the process of ``node`` has ended with exit code 0."""
        p = self.procs.get(node)
        return p is not None and p.poll() == 0

    def kill(self, node: str, why: str) -> None:
        """SIGKILL ``node``'s process now (see :meth:`_kill`), ``why`` said and kept in :attr:`killed`."""
        p = self.procs.get(node)
        if p is not None:
            self._kill(node, p, why)

    def _kill(self, node: str, p: subprocess.Popen | served_process.ServedProcess, why: str) -> None:
        """SIGKILL ``node``'s process group, having asked it where its threads were (:mod:`pen_hand.ros.stacks`):
        said in one line, the dump kept in :attr:`killed`."""
        if p.poll() is not None:  # it ended by itself meanwhile: not killed
            return
        dump = stacks.dump_stacks(p.pid, self.log_path(node))
        signal_group(p.pid, signal.SIGKILL)
        p.wait()
        frames = stacks.innermost_frames(dump)
        self.killed[node] = {"why": why, "stacks": dump}
        where = (
            "; its main thread in: " + " <- ".join(frames)
            if frames
            else "; it wrote no stack (stopped, past Python's teardown, or not yet spinning)"
        )
        self.say(f"pen-hand: {node} killed ({why}){where} (every thread: {self.log_path(node)})")

    def stop(self, hung: str | None = None, grace: float = STOP_GRACE_S) -> dict[str, int | None]:
        """Call the start off (:meth:`call_off_start`), stop every process and close the logs.

        Parameters
        ----------
        hung : str, optional
            A node that stopped answering: SIGKILL at once instead of SIGINT.
        grace : float
            Seconds from SIGINT to SIGKILL (for all processes together); a process still using CPU then is
            waited for up to :data:`STOP_BUSY_FACTOR` times as long (one blocked is killed at once).

        Returns
        -------
        dict
            Exit code per node (also kept in :attr:`exit_codes`).
        """
        self.note_shm()
        self.call_off_start()
        for node, p in self.procs.items():
            if p.poll() is None:
                if node == hung:
                    self._kill(node, p, "stopped answering")
                    continue
                signal_group(p.pid, signal.SIGINT)
        t0 = time.monotonic()
        graces = {node: StopGrace(p.pid, grace, t0) for node, p in self.procs.items()}
        for node, p in self.procs.items():
            g = graces[node]
            while True:
                try:
                    p.wait(timeout=max(0.0, g.deadline - time.monotonic()))
                    break
                except subprocess.TimeoutExpired:
                    reason = g.kill_reason(time.monotonic())
                    if reason is not None:
                        self._kill(node, p, reason)
                        break
            self.exit_codes[node] = p.returncode
        for log in self.logs.values():
            log.close()
        # what the nodes left: a killed one's, and every other's (their participants outlive them: spin.end_process)
        self.shm_removed = shm.remove_dead(set().union(*self.shm_owned.values()))
        return self.exit_codes
