"""The life of one node graph: its processes (the recorder one of them), from start to stop.

:class:`Graph` goes through four phases (:class:`Phase`), one method each:

* :meth:`Graph.start` (``starting``): the four node processes and the recorder's
  (:mod:`pen_hand.ros.recorder`, with the nodes' priority) behind the start barrier
  (:mod:`pen_hand.ros.barrier`); until the recorder has the first ``/clock``
  (:meth:`Graph._starting`: the graph is connected), or the
  simulator refused to step (its final word before a step), or
  the start-up limit passed (``$PEN_HAND_STARTUP_TIMEOUT``, :func:`~pen_hand.ros.barrier.startup_timeout_s`,
  counted from the barrier's release);
* :meth:`Graph._stepping`: ``pen_sim`` steps; the watchdog (:mod:`pen_hand.ros.watchdog`)
  names a stage that stops answering, until the simulator's final word (recorded, or its own
  end-of-run report: :func:`~pen_hand.ros.recorder_link.sim_outcome`);
* :meth:`Graph._draining`: until the recorder holds every message
  (:func:`~pen_hand.ros.watchdog.end_wait_over`);
* :meth:`Graph.stop` (``stopping``): the four nodes stopped, then the recorder (SIGINT, then SIGKILL),
  whose last status is its end-of-recording report.

What the recorder knows reaches this process on a pipe (:class:`~pen_hand.ros.recorder_link.RecorderLink`):
this process holds no DDS participant and no message.
:meth:`Graph.live` runs the four and returns :class:`Ended` (failure,
or interruption; the times in :attr:`Graph.timing`); every phase also watches what may end a run at any time
(:meth:`Graph._watch`: a signal, a bag that cannot be written, a node or the recorder that died).

Why this file is over 300 lines: the four phases share the recorder, the processes and
the clock of one run; one class with one method per phase reads in the order they happen.
"""

from __future__ import annotations

import enum
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from pen_common.core.params import Config
from pen_common.core.sources import merge_strangers
from pen_common.ros import graph
from pen_hand.ros import stacks
from pen_hand.ros.barrier import STARTUP_TIMEOUT_S, StartBarrier, limit_hint, startup_timeout_s
from pen_hand.ros.domain import PROFILES_ENV, write_loopback_profile
from pen_hand.ros.processes import (
    STOP_GRACE_S,
    NodeProcesses,
    StopGrace,
    node_command,
    recorder_command,
    scheduling_policy,
    signal_group,
)
from pen_hand.ros.recorder_link import RecorderLink
from pen_hand.ros.run_failure import RunFailure, recording_stopped
from pen_hand.ros.run_options import RunOptions
from pen_hand.ros.run_setup import Interrupts, PreparedRun, say_foxglove
from pen_hand.ros.watchdog import Watchdog, end_wait_over, hang_hint, hang_timeout_s

__all__ = ["STARTUP_TIMEOUT_S", "SIM_GONE", "Phase", "Ended", "Graph"]

#: the failure when pen_sim ended (code 0: a signal from outside) with no end of the run (neither recorded nor
#: in its own report)
SIM_GONE = "process exited with code 0 without reporting the end of the run"
#: the real-time recorder's own Fast DDS profile in the run folder (loopback UDP, no shared memory)
RECORDER_PROFILE_FILE = "fastdds_profile_recorder.xml"
#: how often the loop looks at the processes and the recorder's counts [s] (it reads its status in between)
CHECK_PERIOD_S = 0.05
#: how long one wait for the recorder's status lasts [s]
SPIN_TIMEOUT_S = 0.02
#: how often the nodes' shared-memory files are noted (cleaned if a node is killed) [s]
SHM_NOTE_PERIOD_S = 0.5


class Phase(enum.Enum):
    """Where the graph's life is."""

    STARTING = "starting"
    STEPPING = "stepping"
    DRAINING = "draining"
    STOPPING = "stopping"


@dataclass(frozen=True)
class Ended:
    """How the graph's life ended: a failure, or an interruption (the signal's name), or neither."""

    failure: RunFailure | None
    interrupted: str | None


class Graph:
    """The processes of one run, the recorder's among them (see the module docstring).

    Parameters
    ----------
    run : PreparedRun
        Where the run happens (folder with ``config.yaml``, environment, step marks, Foxglove server).
    cfg : Config
        The run's configuration.
    options : RunOptions
        Resolved.
    interrupts : Interrupts
        The signals caught while the run is on.
    """

    def __init__(self, *, run: PreparedRun, cfg: Config, options: RunOptions, interrupts: Interrupts):
        self.run = run
        self.cfg = cfg
        self.options = options
        self.interrupts = interrupts
        self.say = run.say
        self.phase = Phase.STARTING
        self.processes = NodeProcesses(run.folder, run.say)
        #: the recorder's process, apart: stopped after the nodes (it records until they are gone)
        self.recorder_process = NodeProcesses(run.folder, run.say)
        self.scheduling: dict[str, str | None] = {}  # per node (and the recorder): the policy it got
        self.graph_endpoints: dict = {}
        #: nodes on this run's domain that are not this run's (as the recorder saw them), said once each
        self.foreign_nodes: list[str] = []
        #: ``startup_s`` and ``run_wall_s`` as measured (summary.json)
        self.timing: dict[str, float] = {}
        self.hang_s = hang_timeout_s()  # checked by RunOptions.resolved before anything started
        self.watchdog = Watchdog(timeout=self.hang_s)
        self.recorder: RecorderLink | None = None  # start(): the recorder's state, from its process
        self.bar: Any = None  # the progress bar, while stepping (when asked for)
        self._t_launch = self._t_go = self._started_at = 0.0
        self._end_seen_at: float | None = None
        self._sim_gone = False
        self._shm_noted = 0.0
        self._said_foxglove = False

    @property
    def exit_codes(self) -> dict[str, int | None]:
        """Exit code per node (and the recorder's), once stopped."""
        return {**self.processes.exit_codes, **self.recorder_process.exit_codes}

    @property
    def killed(self) -> dict[str, dict]:
        """The processes SIGKILLed at stop: why, and their main thread's innermost frames then
        (:mod:`pen_hand.ros.stacks`; every thread's stack is in the node's log)."""
        both = {**self.processes.killed, **self.recorder_process.killed}
        return {n: {"why": k["why"], "main_thread": stacks.innermost_frames(k["stacks"])} for n, k in both.items()}

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def live(self) -> Ended:
        """Start, step, drain, stop; a failure or an interruption ends it early (the processes stop anyway)."""
        failure = interrupted = None
        try:
            self.start()
            handlers = {Phase.STARTING: self._starting, Phase.STEPPING: self._stepping, Phase.DRAINING: self._draining}
            poll = self._recorder().poll
            last_check = 0.0
            while self.phase is not Phase.STOPPING:
                poll(SPIN_TIMEOUT_S)
                now = time.monotonic()
                if now - last_check < CHECK_PERIOD_S:
                    continue
                last_check = now
                self._watch(now)
                self.phase = handlers[self.phase](now)
            self.run.mark("drained")
        except KeyboardInterrupt:
            interrupted = self.interrupts.signal or "SIGINT"
        except RunFailure as exc:
            failure = exc
        finally:
            self.phase = Phase.STOPPING
            self.stop(hung=failure.node if failure is not None and failure.hung else None)
            # a fault's trace stays in the logs; stopping was clean if every node exited by itself
        return Ended(failure=failure, interrupted=interrupted)

    def start(self) -> None:
        """``starting``: the node processes and the recorder's, behind the start barrier."""
        self._t_launch = time.monotonic()
        options, env = self.options, self.run.env
        config_path = self.run.folder / "config.yaml"
        barrier = StartBarrier()
        self.recorder = link = RecorderLink(self.run.folder)
        port = None
        if self.run.bridge is not None:  # the port was checked free; the recorder's process serves it
            port = self.run.bridge.port
            self.run.bridge.close()
        commands = {node: node_command(node, config_path, options.realtime, options.stop_after) for node in graph.NODES}
        commands[graph.RECORDER] = recorder_command(config_path, port)
        for node, cmd in commands.items():
            extra_env, fds = barrier.child_side(node)
            procs = self.processes
            if node == graph.RECORDER:
                procs, fds = self.recorder_process, (*fds, link.write_fd)
                extra_env = {**extra_env, **link.child_env(), **self._recorder_transport()}
            proc = procs.start(node, cmd, {**env, **extra_env}, pass_fds=fds, rt_priority=options.priority)
            self.scheduling[node] = scheduling_policy(proc.pid)
            barrier.spawned(node)
        link.spawned()
        self.run.mark("spawned")
        if options.priority and any(p != "fifo" for p in self.scheduling.values()):
            print(
                f"pen-hand: --rt-priority {options.priority}: SCHED_FIFO refused ({self.scheduling}); the nodes "
                "run at normal priority (needs CAP_SYS_NICE or `ulimit -r` >= the priority)",
                file=sys.stderr,
                flush=True,
            )
        pids = {n: p.pid for n, p in self.processes.procs.items()}
        recorder = self.recorder_process.procs.get(graph.RECORDER)
        if recorder is not None:
            pids[graph.RECORDER] = recorder.pid
        # CPU progress tells slow from hung; the counts are the recorder's, so its CPU too (behind, or hung)
        self.watchdog = Watchdog(timeout=self.hang_s, pids=pids, eyes=graph.RECORDER)
        if barrier.enabled:
            barrier.wait(
                timeout=startup_timeout_s(),
                check=self._check_processes,
                interrupted=lambda: self.interrupts.signal,
                pids=pids,
                say=self.say,
            )
            barrier.release(self.processes.stdins() + self.recorder_process.stdins())
        self._t_go = time.monotonic()  # the graph-connect limit counts from here (a compile may precede it)
        self.run.mark("released")

    def _recorder_transport(self) -> dict[str, str]:
        """In real time on loopback, the recorder's participant uses loopback UDP only (its own profile,
        ``fastdds_profile_recorder.xml``): a shared-memory reader that falls behind holds its writers'
        buffers and slows them (``pen_sim`` stepped at half its pace while the recorder was stopped); over UDP
        the writers keep their 10 s of history for it and go on (what falls out of it before the recorder
        catches up is lost, and counted). In lockstep it shares the nodes' transports (the graph may be
        paced to the recorder: every message is needed)."""
        if not self.options.realtime or self.run.profile is None:
            return {}
        profile = write_loopback_profile(self.run.folder, RECORDER_PROFILE_FILE, shm=False)
        return {key: str(profile) for key in PROFILES_ENV}

    def _check_processes(self) -> None:
        """A node or the recorder that ended is a failure (pen_sim may end by itself, code 0)."""
        self.processes.check(may_end=(graph.SIM,))
        self.recorder_process.check()

    def _watch(self, now: float) -> None:
        """Every phase: what ends a run at any time (a signal, a bag not written, a node that died)."""
        rec = self._recorder()
        if rec.foxglove_url and not self._said_foxglove:
            self._said_foxglove = True
            say_foxglove(rec.foxglove_url, self.options.quiet)
        if self.interrupts.signal:
            raise KeyboardInterrupt
        if rec.write_error is not None:  # the bag could not be written (a full disk): the run is over
            raise RunFailure(None, recording_stopped(rec))
        # pen_sim exits by itself (code 0) once its final word is delivered
        self._check_processes()
        if now - self._shm_noted > SHM_NOTE_PERIOD_S:  # what a node owns, while it lives: cleaned if it is killed
            self._shm_noted = now
            self.processes.note_shm()
            self.recorder_process.note_shm()
        self._sim_gone = self.processes.ended(graph.SIM)
        if self._sim_gone and rec.run_status is None and rec.silent_for() > self.hang_s:
            raise RunFailure(graph.SIM, f"{SIM_GONE}; {hang_hint(self.hang_s)}")

    def _starting(self, now: float) -> Phase:
        """Until the first ``/clock`` is recorded (or the simulator refused to step)."""
        rec = self._recorder()
        if rec.started:
            self._started_at = now
            self.timing["startup_s"] = now - self._t_launch
            self.run.mark("connected")
            mode = "real time" if self.options.realtime else "lockstep"
            self.say(f"pen-hand: graph connected, stepping ({mode}) after {now - self._t_launch:.2f} s")
            self.note_foreign_nodes()
            self.watchdog.reset(rec.counts, rec.status_mono or now)
            if self.options.progress_bar:
                n = int(round(self.options.stop_after / self.cfg.get("timing.sensor_period")))
                self.bar = tqdm(total=n, unit="sample", desc="pen-hand graph", leave=False)
            return Phase.STEPPING
        if rec.run_status is not None:
            # pen_sim ended the run before its first step: it refused to step (a stranger on the domain
            # at start-up, or two nodes named pen_controller); its fault says why. It exits by itself
            # once its final word is delivered, as at a normal end
            self._end_seen_at = now if self._end_seen_at is None else self._end_seen_at
            if self._sim_gone or now - self._end_seen_at > self.hang_s:
                self.note_foreign_nodes()
                return Phase.STOPPING
        else:
            self.processes.check_stopped(now)  # a node stopped while the graph connects: named at once
            self.recorder_process.check_stopped(now)
            if now - self._t_go > startup_timeout_s():
                missing = ", ".join(rec.unmatched()) or "pen_sim did not start stepping"
                raise RunFailure(
                    None,
                    f"graph not connected {startup_timeout_s():g} s after the nodes loaded: {missing}; " + limit_hint(),
                )
        return Phase.STARTING

    def _stepping(self, now: float) -> Phase:
        """Until the simulator's final word; a stage that stops answering is a failure."""
        rec = self._recorder()
        self.note_foreign_nodes()
        if self.bar is not None:
            self.bar.update(rec.counts[graph.CLOCK_TOPIC] - self.bar.n)
        if rec.run_status is not None:
            self._close_bar()
            self._end_seen_at = now
            self.timing["run_wall_s"] = now - self._started_at
            self.run.mark("final_word")
            n = (rec.outcome() or {}).get("samples", 0)
            self.say(
                f"pen-hand: run over after {now - self._started_at:.2f} s wall ({n} samples); "
                "waiting until the recorder has every message"
            )
            return self._draining(now)
        try:
            # at the time of the recorder's status: a recorder that was late to send (stopped, starved) is a
            # pause of the watcher, not a silence of the nodes (the recorder is the watchdog's eyes)
            self.watchdog.check(rec.counts, rec.status_mono or now)
        except RunFailure:
            if self._sim_gone:  # not a hang: the source is gone without its final word
                raise RunFailure(graph.SIM, f"{SIM_GONE}; {hang_hint(self.hang_s)}") from None
            raise
        return Phase.STEPPING

    def _draining(self, now: float) -> Phase:
        """Until the recorder holds every message (or nothing more comes)."""
        rec = self._recorder()
        self.note_foreign_nodes()
        n = (rec.outcome() or {}).get("samples", 0)
        waited = now - (self._end_seen_at if self._end_seen_at is not None else now)
        if end_wait_over(rec.counts, n, rec.silent_for(), waited):
            self.note_foreign_nodes()  # a last look: a stranger's name may have come late
            return Phase.STOPPING
        return Phase.DRAINING

    def stop(self, hung: str | None = None) -> None:
        """``stopping``: every node process (SIGINT, then SIGKILL; a ``hung`` node, or recorder, SIGKILL at once:
        it may not be able to handle a signal), then the recorder, whose status is read until it has closed the
        bag and said its last (its end-of-recording report); exit codes recorded.  The recorder's start is
        called off first too (:meth:`~pen_hand.ros.processes.NodeProcesses.call_off_start`): it waits at the
        same barrier."""
        self.recorder_process.call_off_start()
        self.processes.stop(hung=hung)
        self.run.mark("nodes_stopped")
        link = self.recorder
        proc = self.recorder_process.procs.get(graph.RECORDER)
        if hung == graph.RECORDER:
            self.recorder_process.kill(graph.RECORDER, "stopped answering")
        elif link is not None and proc is not None:
            if proc.poll() is None:
                signal_group(proc.pid, signal.SIGINT)
            grace = StopGrace(proc.pid, STOP_GRACE_S, time.monotonic())  # as the nodes': longer while it is busy
            while proc.poll() is None:
                now = time.monotonic()
                reason = grace.kill_reason(now) if now >= grace.deadline else None
                if reason is not None:
                    self.recorder_process.kill(graph.RECORDER, reason)
                    break
                link.poll(SPIN_TIMEOUT_S)
            link.poll(0.0)
        self.recorder_process.stop(grace=0.5)  # nothing left to stop but its log, normally: closed
        if link is not None:
            link.poll(0.0)  # what it said before it ended
            link.read_report()
            self.graph_endpoints = link.endpoints
        self.run.mark("stopped")

    def note_foreign_nodes(self) -> None:
        """Say (once each) every node on the domain that is not one of this run's, as the recorder saw it: the
        domain is reserved for the run, so one is a stranger (or the ros2 CLI); its messages are checked and
        counted (:mod:`pen_hand.ros.strangers`: by name, or by participant while DDS has not yet told the name)."""
        self.foreign_nodes, new = merge_strangers(self.foreign_nodes, self._recorder().strangers)
        for who in new:
            self.say(
                f"pen-hand: WARNING: node {who} is not of this run but on its ROS_DOMAIN_ID (foreign_nodes in summary.json)"
            )

    def _recorder(self) -> RecorderLink:
        assert self.recorder is not None, "the graph has not started"
        return self.recorder

    def _close_bar(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def close(self) -> None:
        """Close the progress bar and the recorder's status pipe."""
        self._close_bar()
        if self.recorder is not None:
            self.recorder.close()
