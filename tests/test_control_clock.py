"""The real-time controller's control clock [A-control-clock]: when it commands without a new
sample (the rule), and that commanding through a sensing stall is what keeps the pen (in-process)."""

from __future__ import annotations

import pytest

from pen_common.core.params import load_config
from pen_controller_node.core.control_clock import bridge_due
from pen_lab.core.experiments.stalls import one

MS = 1_000_000
PERIOD = 10 * MS


def due(now, answered, command, sample, max_age=300 * MS):
    return bridge_due(
        now,
        last_answered_ns=answered,
        last_command_ns=command,
        newest_sample_ns=sample,
        period_ns=PERIOD,
        max_age_ns=max_age,
    )


def test_a_sample_answered_lately_needs_no_bridge():
    assert not due(1000 * MS, 1000 * MS, 1000 * MS, 1000 * MS)
    assert not due(1010 * MS, 1000 * MS, 1000 * MS, 1000 * MS)  # one period: the next sample may be late


def test_a_silence_of_two_periods_is_bridged_once_per_tick():
    assert due(1020 * MS, 1000 * MS, 1000 * MS, 1000 * MS)
    assert not due(1020 * MS, 1000 * MS, 1020 * MS, 1000 * MS)  # this tick has its bridged command
    assert due(1030 * MS, 1000 * MS, 1020 * MS, 1000 * MS)  # and the next tick gets its own


def test_no_bridge_before_the_run_starts_or_beyond_the_age_limit():
    assert not due(1020 * MS, None, None, 1000 * MS)
    assert not due(1020 * MS, 1000 * MS, 1000 * MS, None)
    assert due(1300 * MS, 1000 * MS, 1290 * MS, 1000 * MS)  # 300 ms old: still bridged
    assert not due(1310 * MS, 1000 * MS, 1300 * MS, 1000 * MS)  # older: the hand holds
    assert not due(1020 * MS, 1000 * MS, 1000 * MS, 1000 * MS, max_age=0)  # 0: off


@pytest.mark.parametrize("stall_ms", [200])
def test_commanding_through_sensing_stalls_keeps_the_pen_where_answering_samples_loses_it(stall_ms):
    # 200 ms of no new sample every 2.37 s from t = 1 s, delay-tolerant controller, 8 s in process
    cfg = load_config(overrides={"pen_controller.kind": "predictive"})
    answering = one(cfg, stall_ms, 2.37, 8.0, "answers samples")
    ticking = one(cfg, stall_ms, 2.37, 8.0, "control clock")
    assert ticking["stalled_samples"] == 3 * stall_ms // 10  # three stalls within the 8 s, all ridden out
    assert answering["pen_lost"], answering
    assert answering["stalled_samples"] >= stall_ms // 10  # lost in or after the first one
    assert not ticking["pen_lost"], ticking
    assert ticking["q_max"] < 1.0  # the stalls barely show (q_max 0.83 rad without them)
