"""``pen-hand run`` (without ``--in-process``): the node graph, each node its own OS process.

:func:`run_graph` validates the configuration (nothing starts on a bad one),
creates a fresh run folder (never overwritten), picks a free ``ROS_DOMAIN_ID``
(printed, so ``ros2 topic list`` can join from another shell), confines the
graph to loopback and shared memory (a Fast DDS profile written to the run
folder, ``ROS_STATIC_PEERS`` ignored) unless ``network="subnet"`` opens it
(:mod:`pen_hand.ros.domain`), then

1. starts the recorder node ``pen_hand`` in this process (the ``pen_recorder``
   executable's code, with ``out`` and ``stop_at_end:=false``) and the four nodes
   ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` as
   processes (``python -m <module> --ros-args --params-file <run>/config.yaml``;
   :mod:`pen_hand.ros.processes`), which create their DDS participants
   together (:mod:`pen_hand.ros.barrier`);
2. waits until the graph is connected: every node announces on
   ``/diagnostics`` once all its endpoints are matched, and ``pen_sim``
   steps only after it has seen all of them;
3. runs until ``pen_sim`` reports the end of the run (duration reached, pen
   lost or plant fault; it then exits by itself, code 0, once every
   subscriber has its messages), watching every process: a node that dies, or a
   pipeline stage that stops answering for
   :data:`~pen_hand.ros.watchdog.HANG_TIMEOUT_S`
   (:mod:`pen_hand.ros.watchdog`), is a failure, Ctrl-C an interruption;
4. stops every process (SIGINT, then SIGKILL after
   :data:`~pen_hand.ros.processes.STOP_GRACE_S`), closes the bag (always
   readable), writes ``summary.json`` (:mod:`pen_hand.ros.run_summary`).

This module only composes those parts.

Run folder: ``bag/`` (rosbag2, MCAP), ``config.yaml`` (the resolved
configuration every node read), ``summary.json`` (the in-process summary's
keys computed from the recorded messages, message counts per topic, timing,
failure if any, the graph's endpoints), ``logs/<node>.log``.

Exit code: 0 done, 1 a node died or hung, 2 bad input, 130 Ctrl-C.

Why this file is over 350 lines: it composes the run's parts (domain, processes,
barrier, watchdog, summary: each its own module) in one readable sequence; what is
left here is that sequence and its failure handling.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from pen_common.core.params import Config
from pen_common.core.schema import ConfigError
from pen_common.ros import graph
from pen_hand.core.runfolder import new_run_folder
from pen_hand.ros.barrier import STARTUP_TIMEOUT_S, StartBarrier, limit_hint, startup_timeout_s
from pen_hand.ros.domain import (
    NETWORK_ENV,
    NETWORKS,
    dropped_settings,
    graph_environment,
    reserve_domain_id,
    write_loopback_profile,
)
from pen_hand.ros.processes import NodeProcesses, allow_foreign, node_command, scheduling_policy
from pen_hand.ros.run_failure import RunFailure
from pen_hand.ros.run_summary import (
    format_summary,
    minimal_summary,
    release_summary_room,
    reserve_summary_room,
    summarise,
    try_write_summary,
)
from pen_hand.ros.strangers import StrangerWatch
from pen_hand.ros.watchdog import Watchdog, end_wait_over, hang_hint, hang_timeout_s

__all__ = ["STARTUP_TIMEOUT_S", "KEEP_IN_MEMORY_MAX_S", "RunFailure", "Graph", "run_graph"]

KEEP_IN_MEMORY_MAX_S = 600.0  # sim seconds: longer runs are summarised from the bag (memory)


#: niceness the orchestrator's process (the recorder) adds to itself in real time
RECORDER_NICE = 10
#: the failure when pen_sim ended (code 0: a signal from outside) before its end of the run reached the recorder
SIM_GONE = "process exited with code 0 before its end of the run reached the recorder"


class Graph:
    """The processes and the recorder of one run.

    Parameters
    ----------
    folder : Path
        The run folder (``config.yaml`` already written).
    cfg : Config
        The run's configuration.
    realtime : bool
        Pace by the wall clock instead of lockstep.
    stop_after : float
        Simulated seconds (0: until stopped).
    keep_alive : bool
        Run until Ctrl-C.
    quiet : bool
        Print no progress lines.
    progress : bool
        Show a progress bar of the samples recorded (tqdm; not for an unbounded run).
    """

    def __init__(
        self,
        folder: Path,
        cfg: Config,
        realtime: bool,
        stop_after: float,
        keep_alive: bool,
        quiet: bool,
        progress: bool = False,
        rt_priority: int = 0,
    ):
        self.folder = folder
        self.rt_priority = rt_priority if realtime else 0
        self.scheduling: dict[str, str | None] = {}  # per node: the policy it got
        self.progress = progress and stop_after > 0
        self.cfg = cfg
        self.realtime = realtime
        self.stop_after = stop_after
        self.keep_alive = keep_alive
        self.quiet = quiet
        self.processes = NodeProcesses(folder, self.say)
        self.interrupted: str | None = None
        self.graph_endpoints: dict = {}
        self.strangers: StrangerWatch | None = None  # nodes on this run's domain that are not this run's (issue 11)
        self._foreign_checked = 0.0
        self._shm_noted = 0.0  # when the nodes' shared-memory files were last noted (issue 11)
        self.timing: dict = {}
        self.t_launch = time.monotonic()
        self.bar: Any = None  # run(): the progress bar, when asked for
        # set by start(): rclpy and the recorder are imported only when a graph starts
        self.recorder: Any = None
        self.rclpy: Any = None
        #: the Foxglove WebSocket server fed by the recorder (``--foxglove``; pen_hand.ros.foxglove_bridge)
        self.bridge: Any = None

    @property
    def exit_codes(self) -> dict[str, int | None]:
        """Exit code per node, once stopped."""
        return self.processes.exit_codes

    def say(self, text: str) -> None:
        """Print a progress line (unless quiet)."""
        if not self.quiet:
            print(text, flush=True)

    def start(self, env: dict) -> None:
        """Start the node processes behind the start barrier, then the recorder in this process."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from pen_common.ros.spin import make_executor
        from pen_hand.ros.recorder import Recorder

        config_path = self.folder / "config.yaml"
        barrier = StartBarrier()
        for node in graph.NODES:
            extra_env, fds = barrier.child_side(node)
            proc = self.processes.start(
                node,
                node_command(node, config_path, self.realtime, self.stop_after),
                {**env, **extra_env},
                pass_fds=fds,
                rt_priority=self.rt_priority,
            )
            self.scheduling[node] = scheduling_policy(proc.pid)
            barrier.spawned(node)
        if self.rt_priority and any(p != "fifo" for p in self.scheduling.values()):
            print(
                f"pen-hand: --rt-priority {self.rt_priority}: SCHED_FIFO refused ({self.scheduling}); the nodes "
                "run at normal priority (needs CAP_SYS_NICE or `ulimit -r` >= the priority)",
                file=sys.stderr,
                flush=True,
            )
        if barrier.enabled:
            pids = {n: p.pid for n, p in self.processes.procs.items()}
            barrier.wait(
                timeout=startup_timeout_s(), check=self.processes.check, interrupted=lambda: self.interrupted,
                pids=pids, say=self.say,
            )  # fmt: skip
            barrier.release(self.processes.stdins())
        self.t_go = time.monotonic()  # the graph-connect limit counts from here (a compile may precede it)
        if self.realtime:
            # the recorder does not gate the loop: on a busy machine it yields to the four nodes
            # (raising their priority would need privileges; lowering our own does not)
            try:
                os.nice(RECORDER_NICE)
            except OSError:
                pass
        rclpy.init(args=[], domain_id=int(env["ROS_DOMAIN_ID"]), signal_handler_options=SignalHandlerOptions.NO)
        self.rclpy = rclpy
        # the summary is computed from the recorder's memory, or (unbounded or long runs) from the bag
        keep = not self.keep_alive and self.stop_after <= KEEP_IN_MEMORY_MAX_S
        # the recorder's own executable's parameters, set explicitly: this bag, and the orchestrator ends the run
        args = ["--ros-args", "--params-file", str(config_path)]
        args += ["-p", f"out:={self.folder / 'bag'}", "-p", "stop_at_end:=false"]
        self.recorder = Recorder(keep=keep, quiet=True, cli_args=args)
        self.executor = make_executor()
        self.executor.add_node(self.recorder)
        if self.bridge is not None:
            self.recorder.tap = self.bridge.forward

    def note_foreign_nodes(self) -> None:
        """Say (once each) and keep every node on the domain that is not one of this run's: the domain is
        reserved for the run, so one is a stranger (or the ros2 CLI); its messages are checked and counted
        (:mod:`pen_hand.ros.strangers`: by name, or by participant while DDS has not yet told the name)."""
        if self.strangers is None:
            self.strangers = StrangerWatch(self.recorder, self.say)
        self.strangers.check()

    def capture_endpoints(self) -> None:
        """Note every node's subscriptions and publications as the recorder sees them."""
        self.note_foreign_nodes()
        node = self.recorder
        for name in graph.NODES:
            try:
                subs = node.get_subscriber_names_and_types_by_node(name, "/")
                pubs = node.get_publisher_names_and_types_by_node(name, "/")
            except Exception as exc:  # node not (yet) in the graph cache
                self.graph_endpoints[name] = {"error": str(exc)}
                continue
            self.graph_endpoints[name] = {
                "subscriptions": sorted(t for t, _ in subs),
                "publications": sorted(t for t, _ in pubs),
            }

    def run(self) -> dict:
        """Spin until the end of the run; returns timing figures. Raises RunFailure."""
        rec = self.recorder
        t0 = self.t_launch
        started_at = None
        end_seen_at = None
        last_check = 0.0
        hang_s = hang_timeout_s()  # checked by run_graph before anything started
        watchdog = Watchdog(timeout=hang_s, pids={n: p.pid for n, p in self.processes.procs.items()})
        spin_once = self.executor.spin_once
        bar = None  # the progress bar (closed by close())
        while True:
            spin_once(timeout_sec=0.02)
            now = time.monotonic()
            if now - last_check < 0.05:
                continue
            last_check = now
            if self.interrupted:
                raise KeyboardInterrupt
            if rec.write_error is not None:  # the bag could not be written (a full disk): the run is over
                raise RunFailure(None, recording_stopped(rec))
            # pen_sim exits by itself (code 0) once its final word is delivered
            self.processes.check(may_end=(graph.SIM,))
            if now - self._shm_noted > 0.5:  # what a node owns, while it lives: cleaned if it is killed
                self._shm_noted = now
                self.processes.note_shm()
            sim_gone = self.processes.ended(graph.SIM)
            if sim_gone and rec.run_status is None and rec.silent_for() > hang_s:
                raise RunFailure(graph.SIM, f"{SIM_GONE}; {hang_hint(hang_s)}")
            if started_at is None:
                if rec.started:
                    started_at = now
                    self.timing["startup_s"] = now - t0
                    self.say(
                        f"pen-hand: graph connected, stepping ({'real time' if self.realtime else 'lockstep'}) "
                        f"after {now - t0:.2f} s"
                    )
                    self.capture_endpoints()
                    watchdog.reset(rec.counts, now)
                    if self.progress:
                        from tqdm import tqdm

                        n = int(round(self.stop_after / self.cfg.get("timing.sensor_period")))
                        bar = self.bar = tqdm(total=n, unit="sample", desc="pen-hand graph", leave=False)
                elif rec.run_status is not None:
                    # pen_sim ended the run before its first step: it refused to step (issue 11: a stranger
                    # on the domain at start-up, or two nodes named pen_controller); its fault says why.
                    # It exits by itself once its final word is delivered, as at a normal end
                    end_seen_at = now if end_seen_at is None else end_seen_at
                    if sim_gone or now - end_seen_at > hang_s:
                        self.note_foreign_nodes()
                        return self.timing
                else:
                    self.processes.check_stopped(now)  # a node stopped while the graph connects: named at once
                    if now - self.t_go > startup_timeout_s():
                        missing = ", ".join(rec.unmatched()) or "pen_sim did not start stepping"
                        raise RunFailure(
                            None,
                            f"graph not connected {startup_timeout_s():g} s after the nodes loaded: {missing}; "
                            + limit_hint(),
                        )
                continue
            if now - self._foreign_checked > 1.0:
                self._foreign_checked = now
                self.note_foreign_nodes()
            if bar is not None:
                bar.update(rec.counts[graph.CLOCK_TOPIC] - bar.n)
            if rec.run_status is not None:
                n = (rec.outcome() or {}).get("samples", 0)
                if bar is not None:
                    bar.close()
                    bar = self.bar = None
                if end_seen_at is None:
                    end_seen_at = now
                    self.timing["run_wall_s"] = now - started_at
                    self.say(
                        f"pen-hand: run over after {now - started_at:.2f} s wall ({n} samples); "
                        "waiting until the recorder has every message"
                    )
                if end_wait_over(rec.counts, n, rec.silent_for(), now - end_seen_at):
                    self.note_foreign_nodes()  # a last look: a stranger's name may have come late
                    return self.timing
                continue
            try:
                watchdog.check(rec.counts, now)
            except RunFailure:
                if sim_gone:  # not a hang: the source is gone without its final word
                    raise RunFailure(graph.SIM, f"{SIM_GONE}; {hang_hint(hang_s)}") from None
                raise

    def stop(self, hung: str | None = None) -> None:
        """Stop every process (SIGINT, then SIGKILL; a ``hung`` node SIGKILL at
        once: it may not be able to handle a signal); record exit codes."""
        self.processes.stop(hung=hung)

    def close(self) -> None:
        """Close the progress bar, the recorder (the bag) and shut rclpy down."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        rec = self.recorder
        if rec is not None:
            rec.close()
            try:
                rec.destroy_node()
            except Exception:
                pass
        if self.bridge is not None:
            self.bridge.close()
        if self.rclpy is not None:
            self.rclpy.try_shutdown()


def network_record(network: str, profile: Path | None, shm_removed: list[str]) -> dict:
    """``summary.json``'s ``network``: the mode, the run's Fast DDS profile, the shared-memory files
    its killed nodes left and the orchestrator removed (issue 11)."""
    return {
        "mode": network,
        "profile": str(profile) if profile is not None else None,
        "shm_files_removed": len(shm_removed),
    }


def recording_stopped(recorder) -> str:
    """The failure of a run whose bag could not be written, in one line (path, error, free space)."""
    state = (
        "the bag is closed with what reached it"
        if recorder.bag_closed
        else f"the bag needs: pen-hand bag repair {recorder.bag_path.parent}"
    )
    return f"recording stopped: {recorder.write_error}; {state}"


def _final_failure(
    recorder, failure: RunFailure | None, interrupted: str | None, keep_alive: bool
) -> RunFailure | None:
    """The run's failure once stopped: the bag must hold the simulator's end and every message."""
    if recorder is not None:
        recorder.close()
        if failure is None and recorder.write_error is not None:  # closing the bag failed (a full disk)
            failure = RunFailure(None, recording_stopped(recorder))
        if failure is None and interrupted is None and not recorder.run_status:
            failure = RunFailure(None, "the simulator did not report the end of the run")
        if failure is None and interrupted is None:
            missing = recorder.missing()
            if missing:
                failure = RunFailure(
                    graph.RECORDER,
                    "the bag misses messages the graph published: " + ", ".join(f"{t} {n}" for t, n in missing.items()),
                )
    if interrupted and not keep_alive:
        failure = failure or RunFailure(None, f"interrupted by {interrupted}")
    return failure


def run_graph(
    cfg: Config,
    *,
    duration: float | None = None,
    out: str | Path | None = None,
    realtime: bool = False,
    keep_alive: bool = False,
    quiet: bool = False,
    progress: bool = False,
    print_summary: bool = True,
    foxglove_port: int | None = None,
    network: str = "localhost",
    rt_priority: int = 0,
) -> int:
    """Run the node graph (see the module docstring); returns the exit code.

    Parameters
    ----------
    cfg : Config
        The validated configuration every node reads (written to the run folder).
    duration : float, optional
        Simulated seconds; default ``pen_hand.duration`` of ``cfg``.
    out : path-like, optional
        Run folder (absent or empty); default ``runs/<timestamp>-graph``.
    realtime : bool
        Pace the simulator by the wall clock instead of lockstep.
    keep_alive : bool
        Real time until Ctrl-C (implies ``realtime``).
    quiet : bool
        Print only the JSON summary.
    progress : bool
        Show a progress bar of the recorded samples (not with ``keep_alive``).
    print_summary : bool
        Print the summary at the end (JSON when ``quiet``); False for a caller that
        reads ``summary.json`` and says what it needs itself (``sweep --graph``).
    foxglove_port : int, optional
        Serve every topic over the Foxglove WebSocket protocol on 127.0.0.1 at this port
        (0: any free port; printed) for the run's life (:mod:`pen_hand.ros.foxglove_bridge`).
    network : str
        ``localhost`` (default): every process binds loopback and shared memory only, through the
        Fast DDS profile written to ``<run>/fastdds_profile.xml``; ``ROS_STATIC_PEERS`` is ignored.
        ``subnet``: Fast DDS's defaults, ``ROS_STATIC_PEERS`` honoured (:mod:`pen_hand.ros.domain`).
    rt_priority : int
        Real time only: 0 (default) the nodes run at normal priority; 1-99 they ask for
        ``SCHED_FIFO`` at this priority (refused without the privilege: said, and recorded in
        ``summary.json``'s ``scheduling``) [A-rt-priority].

    Raises
    ------
    ConfigError, RunFolderError
        Bad duration, ``$PEN_HAND_HANG_TIMEOUT`` or run folder, before any process starts.
    """
    from pen_hand.core.inprocess import check_duration

    duration = check_duration(duration) if duration is not None else cfg.get("pen_hand.duration")
    cfg = cfg.with_overrides({"pen_hand.duration": duration})
    try:
        hang_timeout_s()  # a bad $PEN_HAND_HANG_TIMEOUT is refused before any process starts
        startup_timeout_s()  # and a bad $PEN_HAND_STARTUP_TIMEOUT
        allow_foreign()  # and a bad $PEN_HAND_ALLOW_FOREIGN
        if network not in NETWORKS:
            raise ValueError(f"--network {network!r}: allowed: {', '.join(NETWORKS)}")
        if not (isinstance(rt_priority, int) and 0 <= rt_priority <= 99):
            raise ValueError(f"rt_priority = {rt_priority!r}: allowed: an integer 0 (off) to 99")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    bridge = None
    if foxglove_port is not None:  # a taken port is refused (exit 2) before any process starts
        from pen_hand.ros.foxglove_bridge import FoxgloveBridge

        bridge = FoxgloveBridge(cfg, foxglove_port)
    try:
        folder = new_run_folder(out, "graph")
    except BaseException:
        if bridge is not None:
            bridge.close()
        raise
    if keep_alive:
        realtime = True
    stop_after = 0.0 if keep_alive else float(duration)
    cfg.write(folder / "config.yaml")
    reserve_summary_room(folder)  # summary.json fits even when the bag fills the disk (issue 11)

    # held (an exclusive lock) until this run is over, so a parallel run cannot pick the same id
    reservation = reserve_domain_id()
    # where the graph may talk (issue 11): loopback and shared memory unless --network subnet
    profile = write_loopback_profile(folder) if network == "localhost" else None
    ignored = dropped_settings(network)
    env = graph_environment(reservation.domain, network=network, profile=profile)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    # the recorder's participant (this process) reads the same profile: Fast DDS loads it at the first one
    for key in NETWORK_ENV:
        if key in env:
            os.environ[key] = env[key]
        else:
            os.environ.pop(key, None)

    g = Graph(folder, cfg, realtime, stop_after, keep_alive, quiet, progress=progress, rt_priority=rt_priority)
    g.bridge = bridge
    if bridge is not None:
        # said even with --json (on stderr then): a client needs the port, and 0 picks one
        print(
            f"pen-hand: Foxglove WebSocket server on {bridge.url} (Foxglove: Open connection, "
            f"Foxglove WebSocket, {bridge.url}; layout: config/foxglove/pen_hand_layout.json)",
            file=sys.stderr if quiet else sys.stdout,
            flush=True,
        )
    if profile is not None:
        where = f"network localhost: loopback and shared memory only ({profile.name}; --network subnet opens it)"
        watch = f"export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
    else:
        where = f"network subnet: ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
        watch = f"export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}"
    g.say(f"pen-hand: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} {where}  (watch: {watch}; ros2 topic list)")
    if ignored:
        g.say(f"pen-hand: ignored on loopback: {', '.join(ignored)} (--network subnet uses them)")
    g.say(f"pen-hand: run folder {folder}")

    def on_signal(signum, frame):
        g.interrupted = signal.Signals(signum).name

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    failure = None
    interrupted = None
    timing: dict = {}
    g.t_launch = time.monotonic()
    try:
        try:
            g.start(env)
            timing = g.run()
        except KeyboardInterrupt:
            interrupted = g.interrupted or "SIGINT"
        except RunFailure as exc:
            failure = exc
        finally:
            timing = timing or g.timing
            g.stop(hung=failure.node if failure is not None and failure.hung else None)
            # a fault's trace stays in the logs; stopping was clean if every node exited by itself
        summary = None
        summary_unwritten: str | None = None
        g.say("pen-hand: nodes stopped; writing the summary and trajectory.npz from the recorded messages")
        failure = _final_failure(g.recorder, failure, interrupted, keep_alive)
        try:
            if g.recorder is None:
                raise RuntimeError("the graph did not start")
            summary = summarise(
                g.recorder,
                cfg,
                folder=folder,
                realtime=g.realtime,
                keep_alive=keep_alive,
                env=env,
                timing=timing,
                failure=failure,
                interrupted=interrupted,
                exit_codes=g.exit_codes,
                endpoints=g.graph_endpoints,
            )
        except Exception as exc:  # the run's outcome must still be written down
            summary = None
            minimal = minimal_summary(
                exc,
                folder=folder,
                env=env,
                timing=timing,
                failure=failure,
                interrupted=interrupted,
                exit_codes=g.exit_codes,
            )
            summary_unwritten = try_write_summary(folder, minimal)
            print(f"pen-hand: no figures for this run ({minimal['summary_error']})", file=sys.stderr)
            if failure is None and not interrupted:
                failure = RunFailure(None, minimal["summary_error"])
        else:
            summary["foreign_nodes"] = g.strangers.strangers() if g.strangers is not None else []
            summary["network"] = network_record(network, profile, g.processes.shm_removed)
            summary["scheduling"] = {"rt_priority": g.rt_priority, "nodes": g.scheduling}
            summary_unwritten = try_write_summary(folder, summary)
    except BaseException:
        _restore(old)
        raise
    finally:
        g.close()
        reservation.release()
        release_summary_room(folder)
    # our handlers stay until the exit code is decided and said: a Ctrl-C that lands now (after a
    # failure was found, while it is reported) must not replace the first cause (issue 11)
    try:
        if summary is not None and print_summary:
            if quiet:
                print(json.dumps(summary, indent=2, default=str))
            else:
                print(format_summary(summary, not_saved=["summary.json"] if summary_unwritten else []))
        if summary_unwritten is not None:  # a full disk: said, not a traceback (issue 11)
            print(f"pen-hand: summary.json not written: {summary_unwritten}", file=sys.stderr)
        if failure is not None and failure.node is not None:
            print(f"pen-hand: FAILED: node {failure.node}: {failure.reason}", file=sys.stderr)
        elif failure is not None and not interrupted:
            print(f"pen-hand: FAILED: {failure.reason}", file=sys.stderr)
        if interrupted:
            print(f"pen-hand: interrupted ({interrupted}); graph stopped, bag closed: {folder}", file=sys.stderr)
            return 0 if keep_alive else 130
        if failure is not None:
            return 1
        return 1 if summary and summary.get("fault") else 0
    finally:
        _restore(old)


def _restore(handlers) -> None:
    """Put back the signal handlers ``run_graph`` replaced."""
    for s, h in handlers.items():
        signal.signal(s, h)
