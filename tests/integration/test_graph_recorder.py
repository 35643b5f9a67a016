"""The recorder is a process of its own: in real time a recorder that falls behind never fails a run.

One real-time run whose recorder process (``pen_hand``) is stopped (SIGSTOP) for longer than the
10 s of history the writers keep for it, then resumed: ``pen_sim`` completes the run, the run
exits 0 with no failure, its outcome is ``pen_sim``'s own end-of-run report, and what the
recorder could not take is counted (``recorder_dropped``: with what the bag holds, exactly the
samples ``pen_sim`` reported; the other stages' topics by their publishers' sequence numbers), said in one
line, and in the recorder's end-of-recording report.
The bag is readable and gives the summary's figures again. Real processes over DDS on loopback.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

from .conftest import alive

pytestmark = [pytest.mark.integration, pytest.mark.slow]

STOP_AFTER_S = 1.0  # wall seconds of stepping before the recorder is stopped
HOLD_S = 12.0  # how long it stays stopped: more than the writers' history (1000 samples at 100 Hz)
DURATION_S = 16.0  # simulated seconds: the run goes on past the recorder's return
HISTORY = 1000  # graph.DATA_QOS.depth: the samples a writer keeps for a subscriber that is behind


def test_a_recorder_stopped_longer_than_the_history_drops_counts_and_the_run_still_succeeds(
    graph_run_factory, budget, tmp_path
):
    from pen_common.ros import graph
    from pen_hand.ros import bag

    assert graph.DATA_QOS.depth == HISTORY
    out = tmp_path / "lagging"
    run = graph_run_factory("--realtime", "--duration", str(DURATION_S), "--out", str(out))
    run.wait_for("graph connected", timeout=budget.connect())
    pid = run.pids()[graph.RECORDER]
    time.sleep(STOP_AFTER_S)
    os.kill(pid, signal.SIGSTOP)
    t_stop = time.time_ns()
    try:
        time.sleep(HOLD_S)
    finally:
        t_cont = time.time_ns()
        os.kill(pid, signal.SIGCONT)
    code = run.wait(timeout=budget.run(DURATION_S, realtime=True) + HOLD_S)
    assert code == 0, run.output
    assert "FAILED" not in run.output and "Traceback" not in run.output, run.output
    assert not any(alive(p) for p in run.pids().values())

    s = json.loads((out / "summary.json").read_text())
    report = json.loads((out / "logs" / f"{graph.SIM}.outcome.json").read_text())  # pen_sim's own
    assert s["failure"] is None and s["run_complete"], s["failure"]
    assert s["exit_codes"] == {**{n: 0 for n in graph.NODES}, graph.RECORDER: 0}, (s["exit_codes"], s["killed"])
    assert s["killed"] == {}
    # the outcome is pen_sim's
    assert s["samples_simulated"] == report["samples"]
    for key in ("pen_lost", "t_lost", "lost_reason", "fault"):
        assert s[key] == report[key], key
    # every sample pen_sim published is in the bag or counted as dropped, on each of its per-sample topics
    dropped = s["recorder_dropped"]
    for t in graph.TOPICS:
        if t.per_sample and t.publisher == graph.SIM:
            assert s["message_counts"][t.name] + dropped.get(t.name, 0) == report["samples"], (t.name, dropped)
    # pen_sim's samples while the recorder was stopped, by its own timing log: beyond the history, lost
    rows = json.loads((out / "logs" / f"{graph.SIM}.timing.json").read_text())["rows"]
    during = sum(1 for _, marks in rows if t_stop <= marks.get("out", 0) <= t_cont)
    if during > HISTORY + 100:
        assert dropped.get(graph.CLOCK_TOPIC, 0) >= during - HISTORY - 100, (during, dropped)
    # every other stage's topics are counted too, by their publishers' sequence numbers: what is in the bag
    # and what was dropped never exceeds what the node published (its own timing log), and the stop shows
    for node, topics in (
        (graph.SENSORS, ("/joint_states", "/tactile/contacts")),
        (graph.ESTIMATOR, ("/pen/pose_estimate",)),
    ):
        node_rows = json.loads((out / "logs" / f"{node}.timing.json").read_text())["rows"]
        published = sum(1 for _, marks in node_rows if "out" in marks)
        node_during = sum(1 for _, marks in node_rows if t_stop <= marks.get("out", 0) <= t_cont)
        for topic in topics:
            assert s["message_counts"][topic] + dropped.get(topic, 0) <= published, (topic, dropped, published)
            if node_during > HISTORY + 100:
                assert dropped.get(topic, 0) >= node_during - HISTORY - 100, (topic, node_during, dropped)
    if dropped:
        assert "recorder late:" in run.output, run.output
    # the recorder's end-of-recording report says the same; the bag is closed and gives the figures again
    recording = json.loads((out / "recording.json").read_text())
    assert recording["closed"] and recording["bag_closed"] and recording["write_error"] is None, recording
    assert recording["counts"][graph.CLOCK_TOPIC] == s["message_counts"][graph.CLOCK_TOPIC]
    again = bag.summary_from_bag(out)
    assert again["samples"] == s["samples"] and again["q_max"] == s["q_max"]
    print(f"pen_sim: {report['samples']} samples, {during} while the recorder was stopped; dropped {dropped}")
