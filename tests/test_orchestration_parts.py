"""The node-graph orchestrator's parts, each alone and without a ROS graph:
domain choice, process supervision, start barrier, hang detection, summary."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import sys
import time

import pytest

from pen_common.ros import graph
from pen_hand.ros import barrier, domain, processes, run_summary, watchdog
from pen_hand.ros.run_failure import RunFailure, failure_record


# ------------------------------------------------------------------ domain
def test_a_forced_domain_id_wins(monkeypatch):
    monkeypatch.setenv(domain.FORCE_ENV, "42")
    assert domain.pick_domain_id() == 42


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
    for k in range(1, 5):  # all moving
        w.check(counts(k, k, k, k), now=100.0 + k)
    w.check(counts(5, 5, 4, 4), now=105.0)  # estimator stuck at 4 from t = 104 on
    w.check(counts(6, 6, 4, 4), now=106.4)
    with pytest.raises(RunFailure) as err:
        w.check(counts(7, 7, 4, 4), now=106.6)
    assert err.value.node == graph.ESTIMATOR and err.value.hung and err.value.kind == "hung"
    assert "no progress for 2.5 s" in err.value.reason and "pen_estimator 4" in err.value.reason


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
    assert "clock_mode:=realtime" in sim and "stop_after:=2.0" in sim
    est = processes.node_command(graph.ESTIMATOR, cfg, realtime=True, stop_after=2.0)
    assert est[5] == str(cfg) and not any(a.startswith(("clock_mode", "stop_after")) for a in est)
    # every node notes its samples' instants next to its log
    assert est[-2:] == ["-p", f"timing_log:={tmp_path / 'logs' / 'pen_estimator.timing.json'}"]
    ctl = processes.node_command(graph.CONTROLLER, cfg, realtime=False, stop_after=2.0)
    assert "clock_mode:=lockstep" in ctl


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


# ---------------------------------------------------------------- barrier
CHILD = (
    "import os, sys\n"
    "from pen_common.ros.spin import BARRIER_ENV\n"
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


# ---------------------------------------------------------------- summary
def test_tick_latency_pairs_the_kth_clock_with_the_kth_command():
    msgs = [
        (graph.CLOCK_TOPIC, 0, None),
        ("/joint_states", 1_000_000, None),
        (graph.COMMAND_TOPIC, 2_000_000, None),
        (graph.CLOCK_TOPIC, 10_000_000, None),
        (graph.COMMAND_TOPIC, 15_000_000, None),
        (graph.CLOCK_TOPIC, 20_000_000, None),
    ]
    assert run_summary.tick_latencies_ms(msgs) == [2.0, 5.0]
    p50, p99 = run_summary.percentiles([1.0, 2.0, 3.0])
    assert p50 == 2.0 and 2.9 < p99 < 3.0
    assert all(math.isnan(v) for v in run_summary.percentiles([]))


SUMMARY = {
    "mode": "lockstep",
    "duration_sim_s": 2.0,
    "samples": 200,
    "wall_s": 0.9,
    "realtime_factor": 2.22,
    "startup_s": None,
    "q_max": 1.1761,
    "theta_max": 0.9164,
    "tick_latency_ms_p50": 3.0,
    "tick_latency_ms_p99": 10.5,
    "commands_held": 0,
    "fault": None,
    "pen_lost": False,
    "run_folder": "/runs/x",
}


def test_format_summary():
    text = run_summary.format_summary(SUMMARY)
    assert text.splitlines()[0] == (
        "node graph (lockstep): 2.000 s simulated, 200 samples, 0.900 s wall (2.22x real time), start-up 0.00 s"
    )
    assert "q_max     = 1.1761 rad" in text and "p99 10.50 ms" in text
    assert "held" not in text and "LOST" not in text and "fault" not in text
    assert text.splitlines()[-1] == "  saved: /runs/x/bag, trajectory.npz, summary.json, config.yaml"
    lost = run_summary.format_summary(
        {**SUMMARY, "pen_lost": True, "t_lost": 0.13, "lost_reason": "apart", "commands_held": 3, "fault": "NaN state"}
    )
    assert "pen LOST at t = 0.130 s: apart" in lost and "commands held (late): 3" in lost
    assert "plant fault: NaN state" in lost


def test_failure_records_and_the_minimal_summary(tmp_path):
    assert failure_record(None) is None
    assert failure_record(RunFailure("pen_sim", "x")) == {"node": "pen_sim", "reason": "x", "kind": "died"}
    assert failure_record(RunFailure(None, "y"))["kind"] == "run"
    m = run_summary.minimal_summary(
        RuntimeError("boom"),
        folder=tmp_path,
        env={"ROS_DOMAIN_ID": "5"},
        timing={"startup_s": 1.5},
        failure=RunFailure("pen_sim", "x", hung=True),
        interrupted=None,
        exit_codes={"pen_sim": -9},
    )
    assert m == {
        "failure": {"node": "pen_sim", "reason": "x"},
        "interrupted": None,
        "summary_error": "RuntimeError: boom",
        "exit_codes": {"pen_sim": -9},
        "startup_s": 1.5,
        "ros_domain_id": 5,
        "run_folder": str(tmp_path),
    }
    run_summary.write_summary(tmp_path, m)
    assert (tmp_path / "summary.json").read_text().endswith("}\n")


def test_hang_timeout_comes_from_the_environment_and_is_checked(monkeypatch):
    import pytest

    from pen_hand.ros.watchdog import HANG_TIMEOUT_S, hang_timeout_s

    monkeypatch.delenv("PEN_HAND_HANG_TIMEOUT", raising=False)
    assert hang_timeout_s() == HANG_TIMEOUT_S
    monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", "12.5")
    assert hang_timeout_s() == 12.5
    for bad in ("0", "-1", "nan", "soon"):
        monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", bad)
        with pytest.raises(ValueError, match="PEN_HAND_HANG_TIMEOUT"):
            hang_timeout_s()


def test_the_controller_s_notes_are_summarised_in_ms(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    rows = [
        [k * 10_000_000, {"command_stamp": k * 10_000_000, "motor_latency_ns": lat}]
        for k, lat in enumerate([50_000_000, 30_000_000, 30_000_000, 40_000_000])
    ]
    (logs / "pen_controller.timing.json").write_text(json.dumps({"node": "pen_controller", "rows": rows}))
    notes = run_summary.controller_notes_ms(tmp_path)
    assert notes == {"motor_latency": {"p50": 35.0, "min": 30.0, "max": 50.0, "last": 40.0, "n": 4}}
    # a controller that notes nothing, or a node that wrote no file: nothing, no error
    assert run_summary.controller_notes_ms(tmp_path / "nowhere") == {}


def test_a_node_s_scheduling_policy_is_read_back_as_granted():
    import subprocess

    assert processes.scheduling_policy(os.getpid()) == "other"
    probe = "import os; print(os.sched_getscheduler(0) == os.SCHED_FIFO)"
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read(); " + probe],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        preexec_fn=processes.realtime_priority_setter(10),
    )
    seen = processes.scheduling_policy(child.pid)  # what the parent reports in summary.json
    out, _ = child.communicate("", timeout=60)
    # granted (CAP_SYS_NICE, as root here) or refused (an ordinary user): the report says which
    assert seen in ("fifo", "other")
    assert (seen == "fifo") == (out.strip() == "True")
