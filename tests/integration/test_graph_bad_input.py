"""The graph run against an unlucky user: a closed terminal (SIGHUP), a HOME where ROS 2 cannot log,
a forced domain another run holds.  Real processes, no mocks."""

from __future__ import annotations

import json
import signal
import time

import pytest

from .conftest import alive, forcible_domain

pytestmark = [pytest.mark.integration, pytest.mark.slow]

LONG = "60"  # s of sim time: the run is still on when the signal comes


def _bag_messages(run_dir) -> int:
    from rosbags.rosbag2 import Reader

    with Reader(run_dir / "bag") as reader:
        return sum(1 for _ in reader.messages())


def test_sighup_ends_a_run_like_ctrl_c_with_a_summary(graph_run_factory, budget, tmp_path):
    """The terminal closed: every node stopped cleanly, the bag closed and readable, summary.json
    written with ``interrupted: SIGHUP``, exit 129 (128 + SIGHUP), as a shell reports it.  Started as
    from a terminal (SIGHUP not ignored): under ``nohup`` the run keeps ignoring it, by design
    (``tests/test_bad_input.py``), and this test once failed on a suite started under ``nohup``."""
    out = tmp_path / "hung-up"
    run = graph_run_factory("--duration", LONG, "--out", str(out), hangup=True)
    run.wait_for("graph connected", timeout=budget.connect())
    time.sleep(0.5)
    pids = run.pids()
    run.proc.send_signal(signal.SIGHUP)
    code = run.wait(timeout=budget.run())
    assert code == 128 + signal.SIGHUP, (code, run.output)
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] == "SIGHUP" and s["failure"]["node"] is None, s["failure"]
    assert set(s["exit_codes"].values()) == {0}, (s["exit_codes"], s.get("killed"))
    assert _bag_messages(out) == sum(s["message_counts"].values())
    assert not any(alive(p) for p in pids.values())


def test_a_home_where_ros_cannot_log_does_not_stop_the_run(graph_run_factory, budget, tmp_path):
    """HOME=/proc: rcl's default log folder (~/.ros/log) cannot be made; the run's processes log
    into the run folder instead (ROS_LOG_DIR, when the user has not set it) and the run succeeds."""
    out = tmp_path / "homeless"
    run = graph_run_factory("--duration", "0.3", "--out", str(out), env={"HOME": "/proc", "ROS_LOG_DIR": ""})
    code = run.wait(timeout=budget.run(0.3))
    assert code == 0, run.output
    assert "failed to initialize logging" not in run.output
    assert any((out / "logs" / "ros").iterdir()), "the ROS log files belong in the run folder"


def test_a_forced_domain_another_run_holds_is_refused(graph_run_factory, budget, tmp_path):
    """Two runs forced onto one ROS_DOMAIN_ID would cross-talk: the second is refused, one line, exit 2,
    while the first goes on."""
    domain = forcible_domain()  # free, and no run of make test's other workers picks it
    forced = {"PEN_HAND_DOMAIN_ID": str(domain)}
    first = graph_run_factory("--duration", LONG, "--out", str(tmp_path / "first"), env=forced)
    first.wait_for(f"ROS_DOMAIN_ID={domain}", timeout=budget.connect())
    second = graph_run_factory("--duration", "0.3", "--out", str(tmp_path / "second"), env=forced)
    code = second.wait(timeout=budget.connect())
    assert code == 2, second.output
    errors = [line for line in second.lines if line.startswith("pen-hand: error:")]
    assert len(errors) == 1 and f"PEN_HAND_DOMAIN_ID={domain}" in errors[0] and "another" in errors[0], second.output
    assert "Traceback" not in second.output
    assert first.proc.poll() is None, first.output
    first.proc.send_signal(signal.SIGINT)
    assert first.wait(timeout=budget.run()) == 130, first.output
