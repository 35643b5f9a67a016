"""Faults of the node graph: a node killed or hung mid-run, Ctrl-C, bad input.

Every time: the other processes stop within a bounded time, the bag is closed
and readable (rosbags and the mcap package), summary.json says what
happened, the exit code says it too, and no process is left behind.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import time

import pytest

from pen_hand.ros import shm

from .conftest import FIRST_RUN_TIMEOUT_S, PacingMonitor, alive

pytestmark = pytest.mark.integration

LONG = "60"  # s of sim time: the run is still on when the fault is injected
#: how long a port file left by the killed node may stand unlocked while another run's participant takes it over [s],
#: on a quiet machine (scaled by the run's budget)
TAKE_OVER_S = 5.0
#: a refusal starts no graph, so there is nothing to scale: wait until the command exits (it returns then)
REFUSAL_TIMEOUT_S = FIRST_RUN_TIMEOUT_S


def _bag_is_readable(run_dir):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    bag = run_dir / "bag"
    with Reader(bag) as reader:
        n_rosbags = sum(1 for _ in reader.messages())
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as fh:
        n_mcap = sum(1 for _ in make_reader(fh).iter_messages())
    assert n_rosbags == n_mcap > 0
    return n_mcap


def _shm_left(base):
    return any((shm.SHM_DIR / name).exists() for name in sum(shm.files_of(base), []))


def _shm_held(base):
    """Whether a live process holds the lock of a shared-memory segment or port now."""
    for name in shm.files_of(base)[0]:
        try:
            with open(shm.SHM_DIR / name, "rb") as fh:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except FileNotFoundError:
            continue
        except OSError:
            return True
    return False


def _left_over(owned):
    """The segments and ports of ``owned`` with a file left that no live process holds the lock of."""
    return [base for base in owned if _shm_left(base) and not _shm_held(base)]


def _wait_stepping(run, budget):
    run.wait_for("graph connected", timeout=budget.connect())
    time.sleep(0.5)  # well into the run
    return run.pids()


@pytest.mark.slow
def test_a_killed_node_stops_the_graph_and_is_named(graph_run_factory, budget, tmp_path):
    out = tmp_path / "killed"
    run = graph_run_factory("--duration", LONG, "--out", str(out))
    pids = _wait_stepping(run, budget)
    # the Fast DDS shared-memory segment and ports the node owns (issue 11: a killed node's are removed)
    owned = shm.owned_by(pids["pen_controller"])
    t_kill = time.monotonic()
    os.kill(pids["pen_controller"], signal.SIGKILL)
    code = run.wait(timeout=budget.run())
    elapsed = time.monotonic() - t_kill
    assert code == 1, run.output
    assert "pen_controller" in run.output and "FAILED" in run.output
    assert elapsed < budget.bound(10.0), (elapsed, budget)
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["node"] == "pen_controller" and s["failure"]["kind"] == "died"
    assert "SIGKILL" in s["failure"]["reason"]
    assert s["exit_codes"]["pen_controller"] == -signal.SIGKILL
    assert all(c == 0 for n, c in s["exit_codes"].items() if n != "pen_controller"), s["exit_codes"]
    assert 0 < s["samples"] < 6000
    assert _bag_is_readable(out) == sum(s["message_counts"].values())
    assert not any(alive(pid) for pid in pids.values())
    assert owned, "the node held no Fast DDS shared-memory lock"
    # all gone, but for a port number another live participant (another run) has taken meanwhile
    left = _left_over(owned)
    if "PYTEST_XDIST_WORKER" in os.environ:
        # beside make test's other workers, a participant of another run that takes over the dead node's port
        # creates its files one by one: seen once, `fastrtps_port7001` there and its lock not yet. A leak stays;
        # a take-over is locked within moments
        deadline = time.monotonic() + budget.probe(TAKE_OVER_S)  # scaled with the machine's measured pace
        while left and time.monotonic() < deadline:
            time.sleep(0.05)
            left = _left_over(owned)
    assert left == [], (left, s["network"])
    # removed by the orchestrator; beside make test's other workers, a participant of another run that starts
    # meanwhile may clean the dead node's files first (Fast DDS takes over a dead process's ports), leaving
    # the orchestrator none to remove: so that part is asserted when no other run can be there
    if "PYTEST_XDIST_WORKER" not in os.environ:
        assert s["network"]["shm_files_removed"] > 0, s["network"]


@pytest.mark.slow
def test_a_hung_node_is_detected_and_named(graph_run_factory, budget, tmp_path):
    out = tmp_path / "hung"
    run = graph_run_factory("--duration", LONG, "--out", str(out))
    pids = _wait_stepping(run, budget)
    t_stop = time.monotonic()
    os.kill(pids["pen_estimator"], signal.SIGSTOP)
    code = run.wait(timeout=budget.run())
    elapsed = time.monotonic() - t_stop
    assert code == 1, run.output
    assert "pen_estimator" in run.output
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["node"] == "pen_estimator" and s["failure"]["kind"] == "hung"
    # killed as hung; a stopped process cannot write its stacks, and says so
    assert s["killed"] == {"pen_estimator": {"why": "stopped answering", "main_thread": []}}, s["killed"]
    assert "pen-hand: pen_estimator killed (stopped answering); it wrote no stack" in run.output, run.output
    assert elapsed < budget.bound(10.0), (elapsed, budget)
    _bag_is_readable(out)
    assert not any(alive(pid) for pid in pids.values())


@pytest.mark.slow
def test_ctrl_c_stops_everything_with_exit_130(graph_run_factory, budget, tmp_path):
    out = tmp_path / "interrupted"
    run = graph_run_factory("--duration", LONG, "--out", str(out))
    pids = _wait_stepping(run, budget)
    t_int = time.monotonic()
    run.proc.send_signal(signal.SIGINT)
    code = run.wait(timeout=budget.run())
    assert code == 130, run.output
    assert time.monotonic() - t_int < budget.bound(10.0), budget
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] == "SIGINT" and s["failure"]["node"] is None
    assert set(s["exit_codes"].values()) == {0}, (s["exit_codes"], s.get("killed"))  # every node stopped cleanly
    # not over, but pen_sim's counts are there: from the report it wrote as it stopped
    assert s["run_complete"] is False and s["outcome_source"] == "pen_sim report when stopped", s
    report = json.loads((out / "logs" / "pen_sim.stopped.json").read_text())
    assert report["samples"] >= s["samples"] > 0 and report["stopped"] == "SIGINT before the run's end", report
    assert s["commands_rejected"] == s["commands_invalid"] == s["commands_foreign"] == 0, s
    assert s["second_controllers"] == [] and s["commands_held"] == 0, s
    assert _bag_is_readable(out) == sum(s["message_counts"].values())
    assert not any(alive(pid) for pid in pids.values())


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "reference.frequency=-1"], "reference.frequency"),
        (["--set", "no_such.parameter=1"], "no_such.parameter"),
        (["--config", "/nonexistent/pen_hand.yaml"], "does not exist"),
        (["--duration", "-2"], "duration"),
    ],
)
def test_bad_input_is_refused_before_any_process_starts(graph_run_factory, tmp_path, args, needle):
    out = tmp_path / "never"
    run = graph_run_factory(*args, "--out", str(out))
    code = run.wait(timeout=REFUSAL_TIMEOUT_S)
    assert code == 2, run.output
    assert needle in run.output
    assert "started" not in run.output and not out.exists()


def test_corrupt_config_is_refused(graph_run_factory, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("pen_sim: {ros__parameters: [1, 2\n")
    run = graph_run_factory("--config", str(bad), "--out", str(tmp_path / "never"))
    assert run.wait(timeout=REFUSAL_TIMEOUT_S) == 2
    assert "not valid YAML" in run.output and "started" not in run.output


def test_a_run_folder_is_never_overwritten(graph_run_factory, tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    run = graph_run_factory("--out", str(out))
    assert run.wait(timeout=REFUSAL_TIMEOUT_S) == 2
    assert "never overwritten" in run.output and "started" not in run.output
    assert (out / "summary.json").read_text() == "{}"


@pytest.mark.slow
@pytest.mark.exclusive  # its pacing check skips when another test shares the machine
def test_keep_alive_runs_in_real_time_until_ctrl_c(graph_run_factory, budget, tmp_path):
    out = tmp_path / "alive"
    run = graph_run_factory("--keep-alive", "--out", str(out))
    pids = _wait_stepping(run, budget)
    with PacingMonitor() as machine:
        time.sleep(1.5)
    run.proc.send_signal(signal.SIGINT)
    code = run.wait(timeout=budget.run())
    assert code == 0, run.output  # Ctrl-C is how a keep-alive run ends
    s = json.loads((out / "summary.json").read_text())
    assert s["keep_alive"] and s["mode"] == "realtime" and s["summary_source"] == "bag (rosbags)"
    # (late commands under load may cost the pen in real time; that ends the run, not a failure)
    assert s["failure"] is None
    assert not any(alive(pid) for pid in pids.values())
    # pen_sim's counts are there: from the report it wrote as it stopped (or its own end, the pen lost)
    assert s["commands_rejected"] is not None and s["commands_held"] is not None, s
    # (the pen lost in the very tick of the Ctrl-C: pen_sim stopped before its own end took the report)
    ended = ("recorded", "pen_sim report", "pen_sim report when stopped")
    ended = ended if s["pen_lost"] else ended[2:]
    assert s["outcome_source"] in ended, s
    # paced by the wall clock: about 100 samples per second (lockstep would be ~3x more); this
    # measures real time, so only where the machine gave it
    if machine.verdict():
        pytest.skip(f"pacing not checked: {machine.verdict()}")
    assert (100 <= s["samples"] or s["pen_lost"]) and s["samples"] <= 100 * (2.0 + 1.5), s["samples"]


@pytest.mark.slow
def test_a_node_dying_at_start_up_is_named(graph_run_factory, budget, tmp_path):
    """Fault injection without mocks: a sitecustomize makes the estimator's
    process exit while it starts (as a broken install would)."""
    inject = tmp_path / "inject"
    inject.mkdir()
    (inject / "sitecustomize.py").write_text(
        "import sys\n"
        "if 'pen_estimator_node.ros.estimator_node' in ' '.join(getattr(sys, 'orig_argv', [])):\n"
        "    raise SystemExit('injected start-up failure')\n"
    )
    out = tmp_path / "dead_on_arrival"
    env = {"PYTHONPATH": os.pathsep.join(filter(None, [str(inject), os.environ.get("PYTHONPATH")]))}
    run = graph_run_factory("--duration", "1", "--out", str(out), env=env)
    assert run.wait(timeout=budget.run(1.0)) == 1, run.output
    assert "FAILED: node pen_estimator" in run.output
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["node"] == "pen_estimator"
    assert not any(alive(pid) for pid in run.pids().values())


@pytest.mark.slow
def test_a_node_stopped_during_start_up_is_named_at_once(graph_run_factory, budget, tmp_path):
    """SIGSTOP of a node while the graph starts: named (stopped) within seconds, not at the start-up limit."""
    out = tmp_path / "stopped"
    run = graph_run_factory("--duration", LONG, "--out", str(out), env={"PEN_HAND_STARTUP_TIMEOUT": "600"})
    pid = int(run.wait_for(r"started pen_estimator \(pid (\d+)\)", budget.connect()).group(1))
    t_stop = time.monotonic()
    os.kill(pid, signal.SIGSTOP)
    try:
        code = run.wait(timeout=budget.run())
    finally:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    elapsed = time.monotonic() - t_stop
    assert code == 1, run.output
    assert "pen_estimator" in run.output and "stopped" in run.output, run.output
    assert elapsed < budget.bound(10.0) < 600, (elapsed, budget)
    # SIGKILLed at once as hung (a stopped process cannot act on SIGINT: the 5 s grace is not waited out)
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["node"] == "pen_estimator" and "is stopped" in s["failure"]["reason"], s["failure"]
    assert s["killed"] == {"pen_estimator": {"why": "stopped answering", "main_thread": []}}, s["killed"]


#: how long the orchestrator and the recorder are suspended: more than twice the hang limit (2.5 s)
PAUSE_S = 6.0
#: the nodes are stopped this long before the watcher and after it (a machine freezing and thawing raggedly):
#: long enough for the orchestrator to read the last counts before its pause, far within the hang limit
EDGE_S = 0.4


@pytest.mark.slow
def test_a_paused_orchestrator_blames_no_healthy_node(graph_run_factory, budget, tmp_path):
    """The whole run frozen for longer than the hang limit, raggedly (a machine that swapped or slept): the nodes
    stop first, then the orchestrator and the recorder; the orchestrator and the recorder come back first and
    the nodes a moment later.  The orchestrator's first checks after its pause see counts that have not moved
    for longer than the limit and ``pen_sim`` stopped: only the watchdog's rule that its own pause is nobody's
    silence (:data:`pen_hand.ros.watchdog.WATCHER_PAUSE_S`) keeps it from blaming a node that ran within the
    limit of every instant it watched.  (Without that rule this run fails with ``pen_sim: stopped answering``;
    the orchestrator alone paused proves nothing: the nodes run on and the counts have moved on its return.)"""
    from pen_common.ros import graph
    from pen_hand.ros import watchdog

    assert PAUSE_S > 2 * watchdog.HANG_TIMEOUT_S and PAUSE_S > watchdog.WATCHER_PAUSE_S
    assert 2 * EDGE_S < watchdog.HANG_TIMEOUT_S
    out = tmp_path / "paused"
    run = graph_run_factory("--realtime", "--duration", "8", "--out", str(out))
    pids = _wait_stepping(run, budget)
    nodes = [pids[n] for n in graph.NODES]
    for pid in nodes:
        os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(EDGE_S)  # the orchestrator reads the counts that will not move (a pause, not a wait)
        run.proc.send_signal(signal.SIGSTOP)
        os.kill(pids[graph.RECORDER], signal.SIGSTOP)
        time.sleep(PAUSE_S)
        os.kill(pids[graph.RECORDER], signal.SIGCONT)
        run.proc.send_signal(signal.SIGCONT)
        time.sleep(EDGE_S)  # the orchestrator watches again while the nodes are still stopped
    finally:
        for pid in (*nodes, pids[graph.RECORDER]):
            os.kill(pid, signal.SIGCONT)
        run.proc.send_signal(signal.SIGCONT)
    code = run.wait(timeout=budget.run(8.0, realtime=True) + PAUSE_S)
    assert "stopped answering" not in run.output, run.output
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"] is None, s["failure"]
    assert code == 0, run.output
