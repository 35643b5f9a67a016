"""The node-graph orchestrator's parts, each alone and without a ROS graph:
domain choice, process supervision, start barrier, hang detection (the summary: tests/test_run_steps.py)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest
from busy_child import BUSY_FOR

from pen_common.ros import graph
from pen_hand.ros import barrier, domain, processes, stacks, watchdog
from pen_hand.ros.run_failure import RunFailure


# ------------------------------------------------------------------ domain
def test_a_forced_domain_id_wins(monkeypatch, tmp_path):
    # locks of its own: another suite or run on this host may hold domain 42 in the shared folder
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    monkeypatch.setenv(domain.FORCE_ENV, "42")
    with domain.reserve_domain_id() as forced:  # released: a forced id held by another is refused
        assert forced.domain == 42


@pytest.mark.parametrize("value", ["233", "-1"])
def test_a_forced_domain_id_out_of_range_is_refused(monkeypatch, value):
    monkeypatch.setenv(domain.FORCE_ENV, value)
    with pytest.raises(ValueError, match=domain.FORCE_ENV):
        domain.pick_domain_id()


def test_the_picked_domain_is_free_and_derived_from_the_pid(monkeypatch):
    monkeypatch.delenv(domain.FORCE_ENV, raising=False)
    d = domain.pick_domain_id()
    assert 1 <= d <= 100 and not domain.domain_in_use(d)
    monkeypatch.setattr(domain.os, "getpid", lambda: 1000 + 36)  # 1 + 1036 % 100 = 37, if free
    # the first id from 37 on that no run holds (its lock) and no participant uses (its ports):
    # 37 itself unless parallel runs on this host hold a few
    assert (domain.pick_domain_id() - 37) % 100 < 10


def test_a_domain_whose_discovery_port_is_taken_is_in_use_and_skipped(monkeypatch):
    monkeypatch.delenv(domain.FORCE_ENV, raising=False)
    d = 1 + (4321 + 55) % 100
    if domain.domain_in_use(d):
        pytest.skip(f"domain {d} is in use on this host already")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("", 7400 + 250 * d + 10 + 2 * 3))  # participant 3's unicast discovery port
    try:
        assert domain.domain_in_use(d)
        monkeypatch.setattr(domain.os, "getpid", lambda: 4321 + 55)
        assert domain.pick_domain_id() != d
    finally:
        s.close()
    assert not domain.domain_in_use(d)


def test_graph_environment():
    env = domain.graph_environment(7, {"ROS_LOCALHOST_ONLY": "1", "KEEP": "x"})
    assert env == {
        "ROS_DOMAIN_ID": "7",
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",  # no profile: ROS's own range only
        "KEEP": "x",
        "PYTHONUNBUFFERED": "1",
        **domain.SINGLE_THREADED,
    }
    # the default network is localhost whatever the environment says; subnet is the opt-in
    assert (
        domain.graph_environment(7, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        == "LOCALHOST"
    )
    subnet = domain.graph_environment(7, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, network="subnet")
    assert subnet["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


# --------------------------------------------------------------- watchdog
def counts(sim: int, sensors: int, estimator: int, controller: int) -> dict[str, int]:
    per_node = dict(zip(graph.NODES, (sim, sensors, estimator, controller)))
    return {t.name: per_node.get(t.publisher, 0) for t in graph.TOPICS}


def test_stages_are_the_pipeline_in_order():
    assert [node for node, _ in watchdog.STAGES] == list(graph.NODES)
    assert dict(watchdog.STAGES)[graph.CONTROLLER] == (
        graph.COMMAND_TOPIC,
        graph.STAMPED_COMMAND_TOPIC,
        graph.REFERENCE_TOPIC,
    )
    assert graph.DIAGNOSTICS_TOPIC not in dict(watchdog.STAGES)[graph.SIM]  # not one per sample


def test_a_stage_has_finished_the_fewest_of_its_outputs():
    c = counts(10, 10, 10, 10)
    c["/pen/twist_estimate"] = 8
    assert watchdog.stage_count(c, dict(watchdog.STAGES)[graph.ESTIMATOR]) == 8


@pytest.mark.parametrize(
    "fake, blamed",
    [
        ((10, 10, 10, 10), graph.SIM),  # all level: the source stopped
        ((10, 9, 9, 9), graph.SENSORS),
        ((10, 10, 9, 9), graph.ESTIMATOR),
        ((10, 10, 10, 9), graph.CONTROLLER),
        ((10, 10, 9, 8), graph.ESTIMATOR),  # the first one behind its input
    ],
)
def test_the_hung_stage_is_the_first_behind_its_input(fake, blamed):
    assert watchdog.hung_stage(counts(*fake)) == blamed


def test_the_watchdog_fires_only_after_the_timeout_without_progress():
    w = watchdog.Watchdog(timeout=2.5)
    w.reset(counts(0, 0, 0, 0), now=100.0)
    for k in range(1, 41):  # all moving, a sample every 0.1 s
        w.check(counts(k, k, k, k), now=100.0 + 0.1 * k)
    w.check(counts(41, 41, 40, 40), now=104.1)  # estimator stuck at 40 from t = 104 on
    for k in range(42, 66):
        w.check(counts(k, k, 40, 40), now=100.0 + 0.1 * k)  # up to 106.5: 2.5 s
    with pytest.raises(RunFailure) as err:
        w.check(counts(67, 67, 40, 40), now=106.7)
    assert err.value.node == graph.ESTIMATOR and err.value.hung and err.value.kind == "hung"
    assert "no progress for 2.7 s" in err.value.reason and "pen_estimator 40" in err.value.reason
    assert "set PEN_HAND_HANG_TIMEOUT (seconds; now 2.5)" in err.value.reason


def test_the_hang_limit_follows_the_runs_pace_and_a_paused_watcher_blames_no_one():
    w = watchdog.Watchdog(timeout=2.5)
    w.reset(counts(0, 0, 0, 0), now=0.0)
    for i in range(1, 21):  # checked every 50 ms, a gap of 0.95 s between two samples: the limit becomes 4.75 s
        w.check(counts(1 if i < 20 else 2, 1 if i < 20 else 2, 1 if i < 20 else 2, 1 if i < 20 else 2), now=0.05 * i)
    assert w.limit_s == pytest.approx(watchdog.PACE_FACTOR * 0.95)
    for i in range(1, 60):
        w.check(counts(2, 2, 2, 2), now=1.0 + 0.05 * i)  # 3 s of silence: within the limit
    w.check(counts(2, 2, 2, 2), now=30.0)  # the watcher itself did not run for 26 s: not counted
    w.check(counts(2, 2, 2, 2), now=30.05)
    with pytest.raises(RunFailure):
        for i in range(1, 200):
            w.check(counts(2, 2, 2, 2), now=30.0 + 0.05 * i)


def test_a_slow_process_is_waited_for_a_stopped_or_blocked_one_is_hung():
    import signal
    import subprocess
    import sys
    import time

    busy = subprocess.Popen([sys.executable, "-c", BUSY_FOR + "busy_for(30)"])
    idle = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:

        def watch(pid: int) -> watchdog.Watchdog:
            w = watchdog.Watchdog(timeout=0.5, pids={graph.SIM: pid})
            t0 = time.monotonic()
            w.reset(counts(5, 5, 5, 5), now=t0)
            return w

        def silent_for(w: watchdog.Watchdog, seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                w.check(counts(5, 5, 5, 5), now=time.monotonic())  # all level: pen_sim is blamed
                time.sleep(0.05)

        w = watch(busy.pid)
        silent_for(w, 1.5)  # busy: slow, not hung (past the 0.5 s limit)
        assert graph.SIM in w.slow
        # a first check only after the limit (a busy orchestrator) judges by the CPU used since the reset
        w = watch(busy.pid)
        time.sleep(0.8)  # the check's clock says 0.8 s even if the sleep overran (a gap > 1 s is a paused watcher)
        w.check(counts(5, 5, 5, 5), now=w.last_check + 0.8)
        assert graph.SIM in w.slow
        busy.send_signal(signal.SIGSTOP)  # stopped before the idle check: it would use CPU through it
        with pytest.raises(RunFailure, match="stopped"):
            silent_for(watch(busy.pid), 3.0)
        with pytest.raises(RunFailure, match="blocked, not busy") as err:
            silent_for(watch(idle.pid), 3.0)
        assert err.value.node == graph.SIM and err.value.hung
    finally:
        for p in (busy, idle):
            p.kill()
            p.wait()


def test_an_idle_stage_is_waited_for_while_the_recorder_that_counts_is_busy(monkeypatch):
    # the counts are the recorder's: behind a flood (CI, 2026-12-25) it saw no sample for seconds while the
    # graph, idle, had finished them; an idle stage is then unseen, not hung, for up to SLOW_MAX_FACTOR limits
    import subprocess
    import time

    # the recorder behind a flood takes all the CPU it gets: a whole core here, for the test's 2 s (a
    # half-core child's share over a limit this short fell under the 5 % once in 18 runs at load 11)
    spin = "print('up', flush=True)\nimport time\nend = time.monotonic() + 60\nwhile time.monotonic() < end: pass"
    busy = subprocess.Popen([sys.executable, "-c", spin], stdout=subprocess.PIPE)
    idle = subprocess.Popen(
        [sys.executable, "-c", "print('up', flush=True); import time; time.sleep(60)"], stdout=subprocess.PIPE
    )
    try:
        for p in (busy, idle):  # both past their start-up (the idle one's would count as busy)
            assert p.stdout is not None and p.stdout.readline() == b"up\n"
        limit = 0.4
        monkeypatch.setattr(watchdog, "SLOW_MAX_FACTOR", 4.0)  # (10 limits: a longer test, the same rule)
        w = watchdog.Watchdog(timeout=limit, pids={graph.SIM: idle.pid, graph.RECORDER: busy.pid}, eyes=graph.RECORDER)
        t0 = time.monotonic()
        w.reset(counts(5, 5, 5, 5), now=t0)
        with pytest.raises(RunFailure, match="blocked, not busy") as err:
            while time.monotonic() < t0 + 30:
                w.check(counts(5, 5, 5, 5), now=time.monotonic())  # all level: pen_sim is blamed
                time.sleep(0.05)
        waited = time.monotonic() - t0
        assert (
            graph.RECORDER in w.slow
            and err.value.node == graph.SIM
            and "the recorder (pen_hand), busy" in str(err.value)
        )
        assert waited >= watchdog.SLOW_MAX_FACTOR * limit, waited
        # the recorder idle too: blamed at the limit
        w = watchdog.Watchdog(timeout=limit, pids={graph.SIM: idle.pid, graph.RECORDER: idle.pid}, eyes=graph.RECORDER)
        t0 = time.monotonic()
        w.reset(counts(5, 5, 5, 5), now=t0)
        with pytest.raises(RunFailure, match="blocked, not busy"):
            while time.monotonic() < t0 + 30:
                w.check(counts(5, 5, 5, 5), now=time.monotonic())
                time.sleep(0.05)
        assert time.monotonic() - t0 < watchdog.SLOW_MAX_FACTOR * limit and graph.RECORDER not in w.slow
        # the recorder busy but seeing the upstream stages move (a real-time run goes on around a hung
        # controller): not behind, so the idle controller is blamed at the limit
        pids = {graph.CONTROLLER: idle.pid, graph.RECORDER: busy.pid}
        w = watchdog.Watchdog(timeout=limit, pids=pids, eyes=graph.RECORDER)
        t0 = time.monotonic()
        w.reset(counts(5, 5, 5, 5), now=t0)
        k = 5
        with pytest.raises(RunFailure, match="blocked, not busy") as err:
            while time.monotonic() < t0 + 30:
                k += 1
                w.check(counts(k, k, k, 5), now=time.monotonic())
                time.sleep(0.05)
        assert err.value.node == graph.CONTROLLER and "the recorder" not in str(err.value), err.value
        assert time.monotonic() - t0 < watchdog.SLOW_MAX_FACTOR * limit and graph.RECORDER not in w.slow
    finally:
        for p in (busy, idle):
            p.kill()
            p.wait()


def test_end_wait_is_over_when_complete_silent_or_too_long():
    assert watchdog.end_wait_over(counts(5, 5, 5, 5), 5, silent_s=0.0, waited_s=0.0)
    assert not watchdog.end_wait_over(counts(5, 5, 5, 4), 5, silent_s=0.5, waited_s=1.0)
    assert watchdog.end_wait_over(counts(5, 5, 5, 4), 5, silent_s=watchdog.END_GRACE_S + 0.1, waited_s=1.0)
    assert watchdog.end_wait_over(counts(5, 5, 5, 4), 5, silent_s=0.0, waited_s=watchdog.END_WAIT_MAX_S + 1)


# -------------------------------------------------------------- processes
def test_node_command_passes_the_parameter_file_and_the_sim_its_clock(tmp_path):
    cfg = tmp_path / "config.yaml"
    sim = processes.node_command(graph.SIM, cfg, realtime=True, stop_after=2.0)
    assert sim[:3] == [sys.executable, "-m", graph.MODULE[graph.SIM]]
    assert sim[3:6] == ["--ros-args", "--params-file", str(cfg)]
    assert "clock_mode:='realtime'" in sim and "stop_after:=2.0" in sim
    est = processes.node_command(graph.ESTIMATOR, cfg, realtime=True, stop_after=2.0)
    assert est[5] == str(cfg) and not any(a.startswith(("clock_mode", "stop_after")) for a in est)
    # every node notes its samples' instants next to its log
    assert est[-2:] == ["-p", f"timing_log:='{tmp_path / 'logs' / 'pen_estimator.timing.json'}'"]
    ctl = processes.node_command(graph.CONTROLLER, cfg, realtime=False, stop_after=2.0)
    assert "clock_mode:='lockstep'" in ctl


def test_exit_codes_and_log_tails_in_words(tmp_path):
    assert processes.describe_exit(-signal.SIGKILL) == "killed by signal 9 (SIGKILL)"
    assert processes.describe_exit(3) == "exited with code 3"
    log = tmp_path / "n.log"
    assert processes.log_tail(log) == ""
    log.write_text("first\n" + "x" * 400 + "\n\n")
    assert processes.log_tail(log) == "x" * 300


def test_a_process_that_ends_is_named_and_stop_reports_every_exit_code(tmp_path):
    procs = processes.NodeProcesses(tmp_path)
    procs.start("sleeper", [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(30)"], {})
    procs.start("quitter", [sys.executable, "-c", "print('bye'); raise SystemExit(4)"], {})
    procs.procs["quitter"].wait(timeout=30)
    # a SIGINT that lands before the child has exec'd Python is caught by the parent's inherited
    # handler and lost (then only the grace's SIGKILL ends it): wait until the sleeper runs
    deadline = time.monotonic() + 60
    while "up" not in procs.log_path("sleeper").read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    with pytest.raises(RunFailure) as err:
        procs.check()
    assert err.value.node == "quitter" and "exited with code 4; last log line: bye" in err.value.reason
    t0 = time.monotonic()
    codes = procs.stop()
    assert time.monotonic() - t0 < processes.STOP_GRACE_S
    assert codes == {"sleeper": -signal.SIGINT, "quitter": 4}


def test_a_node_stops_on_sigint_even_when_its_parent_ignores_it(tmp_path):
    # an ignored signal is inherited across exec (a background job of a script ignores SIGINT):
    # the node must still stop on the orchestrator's SIGINT, not be killed after the grace
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        procs = processes.NodeProcesses(tmp_path)
        procs.start("sleeper", [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(30)"], {})
    finally:
        signal.signal(signal.SIGINT, previous)
    deadline = time.monotonic() + 60
    while "up" not in procs.log_path("sleeper").read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    t0 = time.monotonic()
    assert procs.stop() == {"sleeper": -signal.SIGINT}
    assert time.monotonic() - t0 < processes.STOP_GRACE_S


STUCK = (
    "import faulthandler, signal, threading, time\n"
    "faulthandler.register(signal.SIGUSR1, all_threads=True)\n"  # as every node does (spin.py)
    "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "threading.Thread(target=time.sleep, args=(60,), daemon=True).start()\n"
    "def stuck_in_teardown():\n"
    "    print('up', flush=True)\n"
    "    time.sleep(60)\n"
    "stuck_in_teardown()\n"
)


def test_a_node_still_running_after_the_grace_is_killed_and_says_where_it_was(tmp_path):
    said: list[str] = []
    procs = processes.NodeProcesses(tmp_path, say=said.append)
    procs.start("stuck", [sys.executable, "-c", STUCK], {})
    deadline = time.monotonic() + 60
    while "up" not in procs.log_path("stuck").read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    t0 = time.monotonic()
    assert procs.stop(grace=0.5) == {"stuck": -signal.SIGKILL}
    assert time.monotonic() - t0 < 0.5 + 2 * stacks.DUMP_WAIT_S + 5.0  # the grace, the dump, the kill
    killed = procs.killed["stuck"]
    # the seconds are when the kill was decided: the grace, or a little later on a busy machine (wait's polling)
    m = re.fullmatch(r"still running (\d+\.\d) s after SIGINT, blocked", killed["why"])
    assert m is not None and 0.5 <= float(m.group(1)) < 0.5 + 5.0, killed["why"]
    # every thread's stack is in its log, and the line names the main thread's innermost frames
    threads = [t for t in killed["stacks"].splitlines() if t.startswith(("Thread 0x", "Current thread 0x"))]
    assert len(threads) == 2 and "stuck_in_teardown" in killed["stacks"], killed["stacks"]
    line = [t for t in said if t.startswith("pen-hand: stuck killed")][0]
    assert "in stuck_in_teardown" in line and str(procs.log_path("stuck")) in line, line
    assert "stuck_in_teardown" in procs.log_path("stuck").read_text()


BUSY_TEARDOWN = BUSY_FOR + (
    "import signal, sys, time\n"
    "def on_int(*_):\n"  # a teardown that uses CPU for argv[1] seconds of wall time, then ends
    "    busy_for(float(sys.argv[1]))\n"
    "    raise SystemExit(0)\n"
    "signal.signal(signal.SIGINT, on_int)\n"
    "print('up', flush=True)\n"
    "time.sleep(60)\n"
)
GRACE = 1.0  # the test's grace: the busy limit is STOP_BUSY_FACTOR times it (3 s), 1.5 s past the busy 1.5 s


@pytest.mark.parametrize("busy_s, killed", [(1.5, False), (60.0, True)])
def test_a_teardown_still_using_cpu_is_waited_for_up_to_three_graces(tmp_path, busy_s, killed):
    procs = processes.NodeProcesses(tmp_path)
    procs.start("busy", [sys.executable, "-c", BUSY_TEARDOWN, str(busy_s)], {})
    deadline = time.monotonic() + 60
    while "up" not in procs.log_path("busy").read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    t0 = time.monotonic()
    codes = procs.stop(grace=GRACE)
    took = time.monotonic() - t0
    last = processes.STOP_BUSY_FACTOR * GRACE
    if killed:  # busy past STOP_BUSY_FACTOR graces: killed, saying so
        assert codes == {"busy": -signal.SIGKILL} and procs.killed["busy"]["why"].endswith("after SIGINT, still busy")
        assert last <= took < last + 5.0, took
    else:  # past the grace, but using CPU all along: waited for, and it ended by itself
        assert codes == {"busy": 0} and procs.killed == {}, procs.killed
        assert GRACE < took, took


def test_a_process_without_the_dump_handler_is_not_sent_the_signal(tmp_path):
    # SIGUSR1's default action ends a process: one still importing (no faulthandler yet) is not asked
    p = subprocess.Popen(
        [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(30)"], stdout=subprocess.PIPE
    )
    log = tmp_path / "its.log"
    log.write_text("")
    try:
        assert p.stdout.readline().strip() == b"up"
        assert not stacks.catches(p.pid, stacks.DUMP_SIGNAL)
        assert stacks.dump_stacks(p.pid, log) == ""
        with pytest.raises(subprocess.TimeoutExpired):  # not ended by SIGUSR1's default action: never sent
            p.wait(timeout=0.5)
    finally:
        p.kill()
        p.wait()
    # and one that registered it (as every node does) is seen to catch it
    q = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import faulthandler, signal, time; faulthandler.register(signal.SIGUSR1); "
            "print('up', flush=True); time.sleep(30)",
        ],
        stdout=subprocess.PIPE,
    )
    try:
        assert q.stdout.readline().strip() == b"up"
        assert stacks.catches(q.pid, stacks.DUMP_SIGNAL)
    finally:
        q.kill()
        q.wait()


def test_innermost_frames_reads_the_last_block_of_a_dump_innermost_first():
    dump = (
        "Thread 0x1 (most recent call first):\n"
        '  File "t.py", line 3 in worker\n\n'
        "Current thread 0x2 (most recent call first):\n"
        '  File "m.py", line 9 in inner\n'
        '  File "m.py", line 2 in <module>\n'
    )
    assert stacks.innermost_frames(dump, n=1) == ['File "m.py", line 9 in inner']
    assert stacks.innermost_frames("") == []


# ---------------------------------------------------------------- barrier
CHILD = (
    "import os, sys\n"
    "from pen_common.core.environment import BARRIER_ENV\n"
    "fd = int(os.environ[BARRIER_ENV]); os.write(fd, b'imported\\n'); os.close(fd)\n"
    "print(sys.stdin.readline().strip())\n"
)


def test_the_barrier_waits_for_every_node_then_says_go(tmp_path):
    procs = processes.NodeProcesses(tmp_path)
    b = barrier.StartBarrier(enabled=True)
    for node in ("a", "b"):
        env, fds = b.child_side(node)
        procs.start(node, [sys.executable, "-c", CHILD], {**os.environ, **env}, pass_fds=fds)
        b.spawned(node)
    b.wait(timeout=60, check=procs.check, interrupted=lambda: False)
    assert not b.waiting
    b.release(procs.stdins())
    for node, p in procs.procs.items():
        assert p.wait(timeout=30) == 0
        assert procs.log_path(node).read_text().strip() == "go"
    procs.stop()


def test_a_node_that_never_arrives_at_the_barrier_is_named(tmp_path):
    procs = processes.NodeProcesses(tmp_path)
    b = barrier.StartBarrier(enabled=True)
    env, fds = b.child_side("late")
    procs.start("late", [sys.executable, "-c", "import time; time.sleep(30)"], env, pass_fds=fds)
    b.spawned("late")
    with pytest.raises(RunFailure, match="late: did not start within 0.2 s"):
        b.wait(timeout=0.2, check=procs.check, interrupted=lambda: False)
    with pytest.raises(KeyboardInterrupt):
        b.wait(timeout=10, check=procs.check, interrupted=lambda: "SIGINT")
    procs.stop()


def test_a_disabled_barrier_does_nothing():
    b = barrier.StartBarrier(enabled=False)
    assert b.child_side("a") == ({}, ())
    b.spawned("a")
    b.release([None])


@pytest.mark.parametrize("text", ["/tmp/r #1/bag", "/tmp/a: b/bag", "it's", "[1, 2]", "true", "0.5", "~", "x'#:y"])
def test_a_string_parameter_reaches_the_node_as_given(text):
    """rcl reads ``-p name:=value`` as YAML: a run folder named ``r #1`` was cut at its `` #`` (the bag went to
    ``/tmp/r``), one holding ``: `` stopped rcl, a word such as ``true`` became a bool (found by a review)."""
    from pathlib import Path

    import yaml

    from pen_hand.ros.processes import ros_arg

    assert yaml.safe_load(ros_arg(text)) == text
    assert yaml.safe_load(ros_arg(Path(text))) == text
    assert ros_arg(True) == "true" and ros_arg(2.0) == "2.0"
    with pytest.raises(ValueError, match="control characters"):
        ros_arg("a\nb")
