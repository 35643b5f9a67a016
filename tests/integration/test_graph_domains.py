"""Parallel runs never share a domain (issue 11, item 3): real graph runs started within 50 ms of each
other reserve different ROS_DOMAIN_IDs (pen_hand.ros.domain.reserve_domain_id) and each is the solo,
in-process run bit for bit."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]

N_RUNS = 2
DURATION = 1.0


def test_runs_started_together_get_different_domains_and_stay_exact(graph_run_factory, budget, tmp_path, monkeypatch):
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    # two graphs (ten processes) on a 2-core machine stall a healthy stage past the default 2.5 s now
    # and then; this test is about domains, so the hang watchdog is given the machine's measured pace
    monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", f"{max(10.0, 4 * budget.connect()):.1f}")

    t0 = time.monotonic()
    runs = [
        graph_run_factory(
            "--duration", str(DURATION), "--out", str(tmp_path / f"run{i}"), "--set", f"reference.frequency={12 + i}"
        )
        for i in range(N_RUNS)
    ]
    assert time.monotonic() - t0 < 0.05 * N_RUNS  # launched together (each Popen a few ms)
    ids = [r.domain_id(timeout=budget.connect()) for r in runs]
    assert len(set(ids)) == N_RUNS, ids
    for r in runs:
        assert r.wait(timeout=budget.run(DURATION) * N_RUNS) == 0, r.output
    for i in range(N_RUNS):
        out = tmp_path / f"run{i}"
        ref = inprocess.run(bag.load_run_config(out), record_rate_hz=None)
        traj = bag.trajectory_from_bag(out)
        assert len(traj.t) == len(ref.t) == int(DURATION * 100)
        assert np.array_equal(traj.truth["pen_angle"], ref.truth["pen_angle"]), i
        assert np.array_equal(traj.command["wrist_torque"], ref.command["wrist_torque"]), i
