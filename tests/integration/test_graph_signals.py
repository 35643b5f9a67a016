"""Signals at awkward moments (issue 11, item 8): a stopped node does not outlive a killed
orchestrator, and a Ctrl-C landing after a failure does not replace its exit code."""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

from .conftest import assert_all_end

pytestmark = [pytest.mark.integration, pytest.mark.slow]

LONG = "60"  # s of sim time: the run is still on when the fault is injected


@pytest.mark.parametrize("nodes", ["fresh", "served"])
def test_a_stopped_node_dies_with_a_killed_orchestrator(graph_run_factory, budget, tmp_path, nodes):
    """Fresh nodes end by their death signal (PR_SET_PDEATHSIG); forked ones when the node server sees
    the orchestrator's connection close.  With no server in this session both runs are fresh."""
    from pen_hand.ros.served_process import NODE_SERVER_ENV

    env = {NODE_SERVER_ENV: ""} if nodes == "fresh" else {}
    run = graph_run_factory("--duration", LONG, "--out", str(tmp_path / "stopped"), env=env)
    run.wait_for("graph connected", timeout=budget.connect())
    time.sleep(0.5)
    pids = run.pids()
    assert set(pids) >= {"pen_sim", "pen_estimator"}, run.output
    os.kill(pids["pen_estimator"], signal.SIGSTOP)
    try:
        run.kill()  # SIGKILL: no clean-up of its own; the nodes' death signal must end them all
    finally:
        assert_all_end(pids, budget.bound(10.0))


def test_a_ctrl_c_after_a_failure_keeps_exit_1(graph_run_factory, budget, tmp_path):
    out = tmp_path / "late-ctrl-c"
    run = graph_run_factory("--duration", LONG, "--out", str(out))
    run.wait_for("graph connected", timeout=budget.connect())
    time.sleep(0.5)
    os.kill(run.pids()["pen_controller"], signal.SIGKILL)
    run.wait_for("nodes stopped", timeout=budget.run())  # the failure is known; now it is reported
    sent = 0
    deadline = time.monotonic() + budget.run()
    while run.proc.poll() is None and time.monotonic() < deadline and sent < 2000:
        run.proc.send_signal(signal.SIGINT)  # Ctrl-C after Ctrl-C while it writes and says the failure
        sent += 1
        time.sleep(0.01)
    code = run.wait(timeout=budget.run())
    assert sent > 0, "the run ended before any Ctrl-C: the test proves nothing"
    assert code == 1, (code, run.output)
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["node"] == "pen_controller"
