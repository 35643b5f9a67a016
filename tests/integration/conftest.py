"""Helpers of the node-graph tests: real processes over DDS on loopback, no mocks.

Why this file is over 300 lines: the fixtures every graph-test file shares (the run, its time budget, the machine's pacing, the probe) live together.

Each graph run gets its own ROS_DOMAIN_ID (the orchestrator picks a free one
from its pid and prints it), discovery is limited to localhost.

Time-outs are not guesses: the session's first graph run (the lockstep run,
:func:`lockstep`) is timed, and every wait of the other tests is derived from
it (:class:`Budget`), so a machine whose cores are busy with other work gets
proportionally longer waits.  A test that must measure real time (pacing,
latency) watches the machine while it runs (:class:`PacingMonitor`) and skips,
saying why, when the machine could not give real time.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]

#: launch -> "graph connected" of a 2 s lockstep run on this 2-core machine, other work running (measured: 3.9-4.3 s)
REFERENCE_CONNECT_S = 4.0
#: every derived wait is this many times the measured figure (generous: the load may grow after the measurement)
FACTOR = 8.0
#: no wait is shorter than this
FLOOR_S = 30.0
#: the session's first (measuring) run may take this long before anything is known about the machine
FIRST_RUN_TIMEOUT_S = 300.0
LOCKSTEP_DURATION = 2.0


def _hangup_default() -> None:
    """In the child before exec: SIGHUP at its default action (a disposition survives exec only if ignored)."""
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


class GraphRun:
    """``python -m pen_hand run ...`` as a child process, its output collected by a thread."""

    def __init__(self, *args: str, env: dict | None = None, hangup: bool = False):
        """``hangup``: start it with SIGHUP at its default action, as a process of a terminal has it
        (a harness started under ``nohup`` has it ignored, which the run rightly keeps)."""
        full_env = dict(os.environ)
        full_env.update(env or {})
        full_env["PYTHONUNBUFFERED"] = "1"
        self.args = [sys.executable, "-m", "pen_hand", "run", *args]
        self.t_launch = time.monotonic()
        self.seen: dict[str, float] = {}  # pattern -> monotonic time wait_for first matched it
        self.proc = subprocess.Popen(
            self.args,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            cwd=REPO,
            env=full_env,
            text=True,
            preexec_fn=_hangup_default if hangup else None,
        )
        self.lines: list[str] = []
        self.times: list[float] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.times.append(time.monotonic())
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, pattern: str, timeout: float) -> re.Match:
        """The first output line matching ``pattern`` (its arrival time in :attr:`seen`)."""
        deadline = time.monotonic() + timeout
        rx = re.compile(pattern)
        while time.monotonic() < deadline:
            for i, line in enumerate(list(self.lines)):
                m = rx.search(line)
                if m:
                    self.seen.setdefault(pattern, self.times[i])
                    return m
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        raise AssertionError(f"'{pattern}' not seen within {timeout:.1f} s; output:\n{self.output}")

    def since_launch(self, pattern: str) -> float | None:
        """Seconds from launch to the first line matching ``pattern`` (None: not seen)."""
        rx = re.compile(pattern)
        for t, line in zip(list(self.times), list(self.lines)):
            if rx.search(line):
                return t - self.t_launch
        return None

    def pids(self) -> dict[str, int]:
        return {
            m.group(1): int(m.group(2))
            for m in (re.search(r"started (\w+) \(pid (\d+)\)", line) for line in list(self.lines))
            if m
        }

    def domain_id(self, timeout: float) -> int:
        return int(self.wait_for(r"ROS_DOMAIN_ID=(\d+)", timeout).group(1))

    def wait(self, timeout: float) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        self._reader.join(timeout=5)
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def interrupt(self, timeout: float) -> int:
        """Ctrl-C: how a test ends a long run once it has seen what it waited for; the exit code."""
        self.proc.send_signal(signal.SIGINT)
        return self.wait(timeout=timeout)


#: a run that a test ends with Ctrl-C once it has seen what it needs [s of sim time]: longer than any wait
LONG_RUN = "600"


def assert_cut_run_is_the_in_process_run(out: Path, groups=("truth", "perception", "estimate", "command")) -> int:
    """A lockstep run ended by Ctrl-C: every sample of its bag but the last (whose command the cut may have
    lost) is the in-process run's, bit for bit, group by group.  Returns how many samples that is."""
    import numpy as np

    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    traj = bag.trajectory_from_bag(out)
    n = len(traj.t) - 1
    assert n > 0, "the run was cut before its first sample"
    cfg = bag.load_run_config(out)
    cfg = cfg.with_overrides({"pen_hand.duration": (n + 1) * cfg.get("timing.sensor_period")})
    ref = inprocess.run(cfg, record_rate_hz=None)
    assert np.array_equal(traj.t[:n], ref.t[:n])
    for group in groups:
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a[:n], getattr(traj, group)[name][:n], equal_nan=True), (group, name)
    return n


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (``/proc/PID/stat``, as the orchestrator reads it)."""
    from pen_hand.ros import proc_stat

    return proc_stat.alive(pid)


def assert_all_end(pids: dict[str, int], within_s: float) -> None:
    """Every process of ``pids`` ends within ``within_s`` (polled), or the test fails naming the living.

    Whatever still lives then is killed, by its pid: the run's own processes only, never by name."""
    try:
        deadline = time.monotonic() + within_s
        while time.monotonic() < deadline and any(alive(p) for p in pids.values()):
            time.sleep(0.05)
        assert not any(alive(p) for p in pids.values()), {n: alive(p) for n, p in pids.items()}
    finally:
        for p in pids.values():
            if alive(p):
                os.kill(p, signal.SIGKILL)


#: where :func:`forcible_domain` looks: above the 1..100 that runs pick for themselves (pen_hand.ros.domain)
FORCIBLE_DOMAINS = range(101, 233)


def forcible_domain() -> int:
    """A ROS_DOMAIN_ID for a test to force on a run (``$PEN_HAND_DOMAIN_ID``): free now (no lock held, no port
    in use) and outside the range runs pick from, so that a run of make test's other workers, picking its own,
    cannot take it between this check and the forced run's lock; the start is derived from the pid."""
    from pen_hand.ros.domain import _try_lock, domain_in_use

    n = len(FORCIBLE_DOMAINS)
    for i in range(n):
        domain = FORCIBLE_DOMAINS[(os.getpid() + i) % n]
        fd = _try_lock(domain)
        if fd is None:
            continue
        os.close(fd)  # released: the run forced onto it takes the lock
        if not domain_in_use(domain):
            return domain
    pytest.fail(f"no free ROS_DOMAIN_ID in {FORCIBLE_DOMAINS.start}..{FORCIBLE_DOMAINS.stop - 1}")


@contextmanager
def probe_context(domain_id: int) -> Iterator:
    """An rclpy context of a test's probe on ``domain_id``, discovery limited to localhost while it lives.

    The probe's participant should exist before the graph's: one that joins a running graph is
    discovered only at Fast DDS's next periodic announcement (~3 s)."""
    import rclpy  # here, not at the top: the graph-run tests of this folder need no rclpy in the test process

    old = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)
        if old is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = old


def call_service(spin, client, request, timeout: float, resend_s: float = 1.0):
    """The service's answer, asked as a user would: again every ``resend_s`` until one comes, for at most
    ``timeout`` once the server is seen (and that wait is at most ``timeout`` too).

    ``spin(seconds)`` runs the probe's executor.  A request can go unanswered: the server waits at most
    100 ms for the client's response reader to match before it sends (ros2/rmw_fastrtps#390), and
    discovery on a busy machine takes longer.  Asking once and waiting the whole time-out lost a run
    that ended meanwhile (CI, 2026-12-24: a 10 s wait in a 6 s real-time run); a later answer to an
    earlier request is as good (the requests here are reads, or sets of the same value)."""
    assert client.wait_for_service(timeout_sec=timeout), f"{client.srv_name}: no server in {timeout:g} s"
    t0 = time.monotonic()
    deadline = t0 + timeout
    pending = []
    while time.monotonic() < deadline:
        pending.append(client.call_async(request))
        resend_at = min(deadline, time.monotonic() + resend_s)
        while time.monotonic() < resend_at:
            spin(0.02)
            for future in pending:
                if future.done():
                    for other in pending:
                        if other is not future and not other.done():
                            client.remove_pending_request(other)
                    return future.result()
    for future in pending:
        client.remove_pending_request(future)
    raise AssertionError(
        f"{client.srv_name}: no answer to {len(pending)} requests in {time.monotonic() - t0:.1f} s "
        f"(one every {resend_s:g} s)"
    )


@dataclass(frozen=True)
class Budget:
    """Waits derived from one measured graph run (the session's lockstep run).

    ``launch_s``: ``pen-hand run`` started -> its first line (imports, config);
    ``connect_s``: started -> "graph connected"; ``wall_per_sim_s``: lockstep
    wall seconds per simulated second; ``tail_s``: end of the run -> process
    exited (stop, summary).
    """

    launch_s: float
    connect_s: float
    wall_per_sim_s: float
    tail_s: float

    @property
    def scale(self) -> float:
        """How much slower than the reference machine the graph started (at least 1)."""
        return max(1.0, self.connect_s / REFERENCE_CONNECT_S)

    def connect(self) -> float:
        """Wait for "graph connected": a generous multiple of the measured start-up, and
        never shorter than the orchestrator's own start-up limit (it gives up by itself then)."""
        from pen_hand.ros.orchestrator import STARTUP_TIMEOUT_S

        return max(FLOOR_S, FACTOR * self.connect_s, FACTOR * self.launch_s + STARTUP_TIMEOUT_S)

    def run(self, sim_s: float = 0.0, realtime: bool = False) -> float:
        """Wait for a whole run of ``sim_s`` simulated seconds to exit."""
        pace = max(1.0, self.wall_per_sim_s) if realtime else self.wall_per_sim_s
        return self.connect() + FACTOR * (sim_s * pace + self.tail_s)

    def bound(self, seconds: float) -> float:
        """A duration the product promises on the reference machine, scaled to this one's load."""
        return seconds * self.scale

    def probe(self, seconds: float) -> float:
        """A time-out of a live probe (discovery, a service call): ``seconds`` scaled, generously."""
        return max(seconds, seconds * self.scale * 2)


@pytest.fixture(scope="session")
def lockstep(tmp_path_factory):
    """One real lockstep run of the session (four processes + recorder), shared by every test that reads it."""
    # compile (and cache, numba cache=True) the plant kernel and the forward model here first: on a fresh
    # clone a node would otherwise compile them itself, minutes on a busy machine, inside the graph's start-up
    from pen_common.core.params import load_config
    from pen_hand.core import inprocess

    for kind in ("study", "predictive"):
        inprocess.run(load_config(overrides={"pen_controller.kind": kind}), duration=0.05, record_rate_hz=None)
    out = tmp_path_factory.mktemp("graph") / "run"
    # fresh node processes, not the node server's (tests/conftest.py): the session's waits (budget) are
    # derived from this run's start-up, and a test whose nodes start fresh must not be held to a served one's
    from pen_hand.ros.served_process import NODE_SERVER_ENV

    run = GraphRun("--duration", str(LOCKSTEP_DURATION), "--out", str(out), env={NODE_SERVER_ENV: ""})
    try:
        code = run.wait(timeout=FIRST_RUN_TIMEOUT_S)
        t_exit = time.monotonic()
    finally:
        run.kill()
    summary = json.loads((out / "summary.json").read_text())
    return {"code": code, "out": out, "run": run, "summary": summary, "t_exit": t_exit}


@pytest.fixture(scope="session")
def budget(lockstep) -> Budget:
    """The session's waits, from the lockstep run's measured start-up."""
    run, s = lockstep["run"], lockstep["summary"]
    launch = run.since_launch(r"ROS_DOMAIN_ID=") or 0.0
    connect = run.since_launch("graph connected")
    if connect is None:  # the measuring run failed: its own test says why; wait as if slow
        return Budget(launch_s=launch, connect_s=FIRST_RUN_TIMEOUT_S / FACTOR, wall_per_sim_s=10.0, tail_s=10.0)
    run_wall = s.get("run_wall_s") or LOCKSTEP_DURATION
    tail = max(0.0, lockstep["t_exit"] - run.t_launch - connect - run_wall)
    return Budget(launch_s=launch, connect_s=connect, wall_per_sim_s=run_wall / LOCKSTEP_DURATION, tail_s=tail)


class PacingMonitor:
    """Watches whether the machine gives real time while a test measures it.

    A thread of this (otherwise waiting) process sleeps :attr:`PERIOD_S` again
    and again and notes how late it wakes; where the kernel reports CPU
    pressure (``/proc/pressure/cpu``), the share of the time some task waited
    for a CPU is noted too.  :meth:`verdict` is None when real time was
    available, else the reason to skip.
    """

    PERIOD_S = 0.005
    MAX_P99_LATE_MS = 5.0  # wake-ups later than this (1 in 100) and a 10 ms tick cannot be kept
    MAX_CPU_PRESSURE = 0.9  # some task waited for a CPU 90 % of the time: the graph's own load is far less

    def __init__(self):
        self.late_ms: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    @staticmethod
    def _pressure_us() -> float | None:
        try:
            with open("/proc/pressure/cpu") as fh:
                return float(fh.readline().split("total=")[1])
        except (OSError, IndexError, ValueError):
            return None

    def _watch(self) -> None:
        while not self._stop.is_set():
            t = time.monotonic()
            time.sleep(self.PERIOD_S)
            self.late_ms.append((time.monotonic() - t - self.PERIOD_S) * 1e3)

    def __enter__(self) -> PacingMonitor:
        self._t0, self._p0 = time.monotonic(), self._pressure_us()
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        p1 = self._pressure_us()
        wall = time.monotonic() - self._t0
        self.pressure = None if p1 is None or self._p0 is None else (p1 - self._p0) * 1e-6 / wall

    def verdict(self) -> str | None:
        late = sorted(self.late_ms)
        p99 = late[int(0.99 * (len(late) - 1))] if late else 0.0
        reasons = []
        if p99 > self.MAX_P99_LATE_MS:
            reasons.append(f"p99 wake-up lateness {p99:.1f} ms > {self.MAX_P99_LATE_MS:g} ms")
        if self.pressure is not None and self.pressure > self.MAX_CPU_PRESSURE:
            reasons.append(f"CPU pressure {self.pressure:.0%} > {self.MAX_CPU_PRESSURE:.0%}")
        return (
            "the machine could not give real time while the graph ran (" + "; ".join(reasons) + ")" if reasons else None
        )


@pytest.fixture
def graph_run_factory():
    runs: list[GraphRun] = []

    def make(*args: str, **kw) -> GraphRun:
        run = GraphRun(*args, **kw)
        runs.append(run)
        return run

    yield make
    for run in runs:
        run.kill()


class BackgroundSpin:
    """A test's stranger node spun on a thread of its own until :meth:`close` (its ``rclpy``, ``ctx`` and
    ``executor`` attributes set first): the stranger tests' one spinning loop."""

    rclpy: Any
    ctx: Any
    executor: Any

    def start_spinning(self) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutting down
                break

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.rclpy.try_shutdown(context=self.ctx)
