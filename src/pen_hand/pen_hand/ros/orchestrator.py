"""``pen-hand run`` (without ``--in-process``): the node graph, each node its own OS process.

:func:`run_graph` validates the configuration (nothing starts on a bad one),
creates a fresh run folder (never overwritten), picks a free ``ROS_DOMAIN_ID``
(printed, so ``ros2 topic list`` can join from another shell), sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the environment already
says otherwise, then

1. starts the recorder node ``pen_hand`` in this process and the four nodes
   ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` as
   processes (``python -m <module> --ros-args --params-file <run>/config.yaml``);
2. waits until the graph is connected: every node announces on
   ``/diagnostics`` once all its endpoints are matched, and ``pen_sim``
   steps only after it has seen all of them;
3. runs until ``pen_sim`` reports the end of the run (duration reached, pen
   lost or plant fault), watching every process: a node that dies, or a
   pipeline stage that stops answering for :data:`HANG_TIMEOUT_S`, is a
   failure, Ctrl-C an interruption;
4. stops every process (SIGINT, then SIGKILL after :data:`STOP_GRACE_S`),
   closes the bag (always readable), writes ``summary.json``.

Run folder: ``bag/`` (rosbag2, MCAP), ``config.yaml`` (the resolved
configuration every node read), ``summary.json`` (the in-process summary's
keys computed from the recorded messages, message counts per topic, timing,
failure if any, the graph's endpoints), ``logs/<node>.log``.

Exit code: 0 done, 1 a node died or hung, 2 bad input, 130 Ctrl-C.
"""
from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from pen_common.ros import graph
from pen_common.core.params import Config
from pen_hand.core.runfolder import new_run_folder

HANG_TIMEOUT_S = 2.5      # a pipeline stage silent this long (while the run is on) has hung
STARTUP_TIMEOUT_S = 60.0  # processes up and graph connected within this
STOP_GRACE_S = 5.0        # SIGINT -> SIGKILL
KEEP_IN_MEMORY_MAX_S = 600.0  # sim seconds: longer runs are summarised from the bag (memory)
END_WAIT_MAX_S = 60.0     # after the end of the run, wait at most this long for the recorder to catch up
END_GRACE_S = 1.0         # ... or until no message has arrived for this long
#: pipeline stages, in order: a stage has finished a sample once all its per-sample topics are out
STAGES = tuple((node, tuple(t.name for t in graph.published_by(node) if t.per_sample))
               for node in graph.NODES)


class RunFailure(RuntimeError):
    """A node died or hung (``node``), or the graph could not run (``node`` None)."""

    def __init__(self, node: str | None, reason: str, hung: bool = False):
        super().__init__(f"{node}: {reason}" if node else reason)
        self.node = node
        self.reason = reason
        self.hung = hung


# ------------------------------------------------------------------ setup
def _port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def domain_in_use(domain: int) -> bool:
    """True when a DDS participant of ``domain`` runs on this host (the RTPS
    well-known unicast discovery ports 7410 + 250 d + 2 i are taken)."""
    base = 7400 + 250 * domain + 10
    return not all(_port_free(base + 2 * i) for i in range(8))


def pick_domain_id() -> int:
    """A free ROS_DOMAIN_ID in 1..100 (``$PEN_HAND_DOMAIN_ID`` if set), derived from the pid."""
    forced = os.environ.get("PEN_HAND_DOMAIN_ID")
    if forced:
        value = int(forced)
        if not 0 <= value <= 232:
            raise ValueError(f"PEN_HAND_DOMAIN_ID = {forced!r}: allowed: 0..232")
        return value
    start = os.getpid() % 100
    for i in range(100):
        d = 1 + (start + i) % 100
        if not domain_in_use(d):
            return d
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 on this host")


def _set_pdeathsig() -> None:
    # a node dies with the orchestrator, however the orchestrator ends
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except Exception:
        pass


def node_command(node: str, config_path: Path, realtime: bool, stop_after: float) -> list[str]:
    cmd = [sys.executable, "-m", graph.MODULE[node], "--ros-args", "--params-file", str(config_path)]
    if node == graph.SIM:
        cmd += ["-p", f"clock_mode:={'realtime' if realtime else 'lockstep'}", "-p", f"stop_after:={stop_after!r}"]
    return cmd


# -------------------------------------------------------------------- run
class Graph:
    """The processes and the recorder of one run."""

    def __init__(self, folder: Path, cfg, realtime: bool, stop_after: float, keep_alive: bool, quiet: bool):
        self.folder = folder
        self.cfg = cfg
        self.realtime = realtime
        self.stop_after = stop_after
        self.keep_alive = keep_alive
        self.quiet = quiet
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs = {}
        self.interrupted = None
        self.exit_codes: dict[str, int | None] = {}
        self.graph_endpoints: dict = {}
        self.timing: dict = {}

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, flush=True)

    def start(self, env: dict) -> None:
        import rclpy
        from pen_common.ros.node_shell import make_executor
        from rclpy.signals import SignalHandlerOptions
        from pen_hand.ros.recorder import Recorder

        from pen_common.ros.node_shell import BARRIER_ENV

        config_path = self.folder / "config.yaml"
        (self.folder / "logs").mkdir(exist_ok=True)
        use_barrier = os.environ.get("PEN_HAND_START_BARRIER", "1") != "0"   # "0": for the benchmark's comparison
        barrier = {}
        for node in graph.NODES:
            log = open(self.folder / "logs" / f"{node}.log", "wb")
            self.logs[node] = log
            child_env = dict(env)
            fds = ()
            if use_barrier:
                read_end, write_end = os.pipe()
                child_env[BARRIER_ENV] = str(write_end)
                fds = (write_end,)
            self.procs[node] = subprocess.Popen(
                node_command(node, config_path, self.realtime, self.stop_after), env=child_env,
                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.PIPE, pass_fds=fds,
                start_new_session=True, preexec_fn=_set_pdeathsig)
            if use_barrier:
                os.close(write_end)
                barrier[node] = read_end
            self.say(f"pen-hand: started {node} (pid {self.procs[node].pid})")
        if use_barrier:
            self._start_barrier(barrier)
        rclpy.init(args=[], domain_id=int(env["ROS_DOMAIN_ID"]), signal_handler_options=SignalHandlerOptions.NO)
        self.rclpy = rclpy
        # the summary is computed from the recorder's memory, or (unbounded or long runs) from the bag
        keep = not self.keep_alive and self.stop_after <= KEEP_IN_MEMORY_MAX_S
        self.recorder = Recorder(self.folder / "bag", keep=keep,
                                 cli_args=["--ros-args", "--params-file", str(config_path)])
        self.executor = make_executor()
        self.executor.add_node(self.recorder)

    def _start_barrier(self, barrier: dict) -> None:
        """Wait until every node has imported its modules, then let all create
        their DDS participants at once (see node_shell.wait_at_start_barrier)."""
        import select
        waiting = dict(barrier)
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while waiting:
            if self.interrupted:
                raise KeyboardInterrupt
            self.check_processes()
            if time.monotonic() > deadline:
                raise RunFailure(sorted(waiting)[0], f"did not start within {STARTUP_TIMEOUT_S:g} s")
            ready, _, _ = select.select(list(waiting.values()), [], [], 0.05)
            for node in [n for n, fd in waiting.items() if fd in ready]:
                os.read(waiting[node], 64)
                os.close(waiting.pop(node))
        for p in self.procs.values():
            try:
                p.stdin.write(b"go\n")
                p.stdin.close()
            except OSError:
                pass

    def check_processes(self) -> None:
        for node, p in self.procs.items():
            code = p.poll()
            if code is not None:
                how = f"killed by signal {-code} ({signal.Signals(-code).name})" if code < 0 else f"exited with code {code}"
                tail = self._log_tail(node)
                raise RunFailure(node, f"process {p.pid} {how}" + (f"; last log line: {tail}" if tail else ""))

    def _log_tail(self, node: str) -> str:
        try:
            lines = (self.folder / "logs" / f"{node}.log").read_text(errors="replace").strip().splitlines()
            return lines[-1][-300:] if lines else ""
        except OSError:
            return ""

    def stage_count(self, topics: tuple) -> int:
        """Samples a stage has finished: the fewest messages among its outputs."""
        return min(self.recorder.counts[t] for t in topics)

    def hung_stage(self) -> str:
        """The first pipeline stage that finished fewer samples than its input (else pen_sim)."""
        upstream = None
        for node, topics in STAGES:
            c = self.stage_count(topics)
            if upstream is not None and c < upstream:
                return node
            upstream = c
        return graph.SIM

    def capture_endpoints(self) -> None:
        node = self.recorder
        for name in graph.NODES:
            try:
                subs = node.get_subscriber_names_and_types_by_node(name, "/")
                pubs = node.get_publisher_names_and_types_by_node(name, "/")
            except Exception as exc:   # node not (yet) in the graph cache
                self.graph_endpoints[name] = {"error": str(exc)}
                continue
            self.graph_endpoints[name] = {"subscriptions": sorted(t for t, _ in subs),
                                          "publications": sorted(t for t, _ in pubs)}

    def run(self) -> dict:
        """Spin until the end of the run; returns timing figures. Raises RunFailure."""
        rec = self.recorder
        t0 = self.t_launch
        started_at = None
        end_seen_at = None
        last_check = 0.0
        progress = {node: (0, time.monotonic()) for node, _ in STAGES}
        spin_once = self.executor.spin_once
        while True:
            spin_once(timeout_sec=0.02)
            now = time.monotonic()
            if now - last_check < 0.05:
                continue
            last_check = now
            if self.interrupted:
                raise KeyboardInterrupt
            self.check_processes()
            if started_at is None:
                if rec.started:
                    started_at = now
                    self.timing["startup_s"] = now - t0
                    self.say(f"pen-hand: graph connected, stepping ({'real time' if self.realtime else 'lockstep'}) "
                             f"after {now - t0:.2f} s")
                    self.capture_endpoints()
                    progress = {node: (self.stage_count(topics), now) for node, topics in STAGES}
                elif now - t0 > STARTUP_TIMEOUT_S:
                    missing = ", ".join(rec.unmatched()) or "pen_sim did not start stepping"
                    raise RunFailure(None, f"graph not connected after {STARTUP_TIMEOUT_S:g} s: {missing}")
                continue
            if rec.run_status is not None:
                if end_seen_at is None:
                    end_seen_at = now
                    self.timing["run_wall_s"] = now - started_at
                outcome = rec.outcome() or {}
                n = outcome.get("samples", 0)
                complete = all(rec.counts[t.name] >= n for t in graph.TOPICS if t.per_sample)
                # a loaded machine can leave the recorder behind the graph: wait while it catches up
                silent = rec.silent_for()
                if complete or silent > END_GRACE_S or now - end_seen_at > END_WAIT_MAX_S:
                    return self.timing
                continue
            for node, topics in STAGES:
                c = self.stage_count(topics)
                if c != progress[node][0]:
                    progress[node] = (c, now)
            stalled = min(progress[node][1] for node, _ in STAGES)
            if now - stalled > HANG_TIMEOUT_S:
                node = self.hung_stage()
                raise RunFailure(node, f"stopped answering: no progress for {HANG_TIMEOUT_S:g} s "
                                       f"(samples finished: " + ", ".join(f"{n} {self.stage_count(t)}" for n, t in STAGES) + ")",
                                 hung=True)

    def stop(self, hung: str | None = None) -> None:
        """Stop every process (SIGINT, then SIGKILL; a ``hung`` node SIGKILL at
        once: it may not be able to handle a signal); record exit codes."""
        for node, p in self.procs.items():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL if node == hung else signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + STOP_GRACE_S
        for node, p in self.procs.items():
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
            self.exit_codes[node] = p.returncode
        for log in self.logs.values():
            log.close()

    def close(self) -> None:
        rec = getattr(self, "recorder", None)
        if rec is not None:
            rec.close()
            try:
                rec.destroy_node()
            except Exception:
                pass
        if getattr(self, "rclpy", None) is not None:
            self.rclpy.try_shutdown()


def _percentiles(values: list[float]) -> tuple[float, float]:
    if not values:
        return math.nan, math.nan
    import numpy as np
    a = np.asarray(values)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def tick_latencies_ms(messages) -> list[float]:
    """Per sample: receive time of its /clock to receive time of its command [ms]."""
    clocks = [t for topic, t, _ in messages if topic == graph.CLOCK_TOPIC]
    commands = [t for topic, t, _ in messages if topic == graph.COMMAND_TOPIC]
    return [(c - k) * 1e-6 for k, c in zip(clocks, commands)]


def _summarise(g: Graph, cfg, timing: dict, failure: RunFailure | None, interrupted: str | None) -> dict:
    from pen_hand.ros import bag

    rec = g.recorder
    if rec.keep:
        from rclpy.serialization import deserialize_message
        from pen_common.ros.node_shell import message_class
        classes = {t.name: message_class(t.type) for t in graph.TOPICS}
        classes.update({name: message_class(type_name) for name, type_name in graph.INFRASTRUCTURE_TOPICS})
        raw = rec.messages
        decoded = [(topic, t, deserialize_message(data, classes[topic])) for topic, t, data in raw]
        source = "recorder memory (rclpy)"
    else:
        decoded = list(bag.read_messages(g.folder / "bag"))
        source = "bag (rosbags)"
    traj, counts, extras = bag.trajectory_from_messages(decoded, cfg, outcome=rec.outcome())   # None: from the messages
    summary = bag.summary_of(traj, counts, extras["outcome"])
    p50, p99 = _percentiles(tick_latencies_ms(decoded))
    summary.update({
        "mode": "realtime" if g.realtime else "lockstep",
        "keep_alive": g.keep_alive,
        "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]),
        "discovery_range": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"),
        "startup_s": timing.get("startup_s"),
        "run_wall_s": timing.get("run_wall_s"),
        "tick_latency_ms_p50": p50,
        "tick_latency_ms_p99": p99,
        "summary_source": source,
        "run_complete": rec.run_status is not None,
        "failure": None if failure is None else {"node": failure.node, "reason": failure.reason,
                                                 "kind": "hung" if failure.hung else "died" if failure.node else "run"},
        "interrupted": interrupted,
        "exit_codes": g.exit_codes,
        "graph": g.graph_endpoints,
        "run_folder": str(g.folder),
    })
    return summary


def format_summary(s: dict) -> str:
    lines = [f"node graph ({s['mode']}): {s['duration_sim_s']:.3f} s simulated, {s['samples']} samples, "
             f"{s['wall_s']:.3f} s wall ({s['realtime_factor']:.2f}x real time), start-up {s['startup_s'] or 0:.2f} s",
             f"  q_max     = {s['q_max']:.4f} rad   (max |pen angle|, 100 Hz samples)",
             f"  theta_max = {s['theta_max']:.4f} rad   (max |wrist angle|)",
             f"  tick latency p50 {s['tick_latency_ms_p50']:.2f} ms, p99 {s['tick_latency_ms_p99']:.2f} ms"]
    if s.get("commands_held"):
        lines.append(f"  commands held (late): {s['commands_held']}")
    if s.get("fault"):
        lines.append(f"  plant fault: {s['fault']}")
    if s.get("pen_lost"):
        lines.append(f"  pen LOST at t = {s['t_lost']:.3f} s: {s['lost_reason']}")
    lines.append(f"  saved: {s['run_folder']}/bag, summary.json, config.yaml")
    return "\n".join(lines)


def run_graph(cfg: Config, *, duration: float | None = None, out: str | Path | None = None,
              realtime: bool = False, keep_alive: bool = False, quiet: bool = False) -> int:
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

    Raises
    ------
    ConfigError, RunFolderError
        Bad duration or run folder, before any process starts.
    """
    from pen_hand.core.inprocess import check_duration

    duration = check_duration(duration) if duration is not None else cfg.get("pen_hand.duration")
    cfg = cfg.with_overrides({"pen_hand.duration": duration})
    folder = new_run_folder(out, "graph")
    if keep_alive:
        realtime = True
    stop_after = 0.0 if keep_alive else float(duration)
    cfg.write(folder / "config.yaml")

    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(pick_domain_id())
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    os.environ.pop("ROS_LOCALHOST_ONLY", None)

    g = Graph(folder, cfg, realtime, stop_after, keep_alive, quiet)
    g.say(f"pen-hand: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']}  "
          f"(watch: export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; ros2 topic list)")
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
        recorder = getattr(g, "recorder", None)
        if recorder is not None:
            recorder.close()
            if failure is None and interrupted is None and not recorder.run_status:
                failure = RunFailure(None, "the simulator did not report the end of the run")
            if failure is None and interrupted is None:
                missing = recorder.missing()
                if missing:
                    failure = RunFailure(graph.RECORDER, "the bag misses messages the graph published: " +
                                         ", ".join(f"{t} {n}" for t, n in missing.items()))
        if interrupted and not keep_alive:
            failure = failure or RunFailure(None, f"interrupted by {interrupted}")
        try:
            if recorder is None:
                raise RuntimeError("the graph did not start")
            summary = _summarise(g, cfg, timing, failure, interrupted)
        except Exception as exc:     # the run's outcome must still be written down
            summary = None
            minimal = {"failure": None if failure is None else {"node": failure.node, "reason": failure.reason},
                       "interrupted": interrupted, "summary_error": f"{type(exc).__name__}: {exc}",
                       "exit_codes": g.exit_codes, "startup_s": timing.get("startup_s"),
                       "ros_domain_id": int(env["ROS_DOMAIN_ID"]), "run_folder": str(folder)}
            (folder / "summary.json").write_text(json.dumps(minimal, indent=2, default=str) + "\n")
            print(f"pen-hand: no figures for this run ({minimal['summary_error']})", file=sys.stderr)
            if failure is None and not interrupted:
                failure = RunFailure(None, minimal["summary_error"])
        else:
            (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    finally:
        g.close()
        for s, h in old.items():
            signal.signal(s, h)
    if summary is not None:
        if quiet:
            print(json.dumps(summary, indent=2, default=str))
        else:
            print(format_summary(summary))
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
