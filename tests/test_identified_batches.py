"""A taking thread that pauses after each wake-up (the recorder's, ``pause_after_take_s``) takes its
samples in batches, every one of them and in order; one that does not (a node's) calls back each sample as
it comes.  The recorder's thread woke some ten times per lockstep sample before (docs/results.md, "The
recorder's batches").  Real rclpy, one context."""

from __future__ import annotations

import math
import time

import pytest
from locked_node import locked_node

#: samples published, one every SPACING_S
N = 30
SPACING_S = 0.005
#: consecutive callbacks further apart than this belong to two wake-ups [s]
BURST_GAP_S = 0.002


def _callback_times(
    monkeypatch, pause_s: float, spacing_s: float = SPACING_S, raw: bool = False
) -> tuple[list, list[float]]:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from pen_common.ros import identified

    with locked_node("batch_probe", monkeypatch) as (ctx, node):
        taker = identified.IdentifiedTaker(node, pause_s)
        try:
            qos = QoSProfile(depth=2 * N, reliability=ReliabilityPolicy.RELIABLE)
            got: list[str] = []
            at: list[float] = []

            def on(msg, gid) -> None:
                got.append((msg, time.time_ns()) if raw else msg.data)
                at.append(time.monotonic())

            taker.subscribe(String, "/batch_data", qos, on, raw=raw)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)  # never spun: the callbacks run on the taking thread, under the lock
            pub = node.create_publisher(String, "/batch_data", qos)
            deadline = time.monotonic() + 30.0
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
            sent = []
            for i in range(N):
                sent.append(time.time_ns())
                pub.publish(String(data=f"s{i}"))
                if spacing_s:
                    time.sleep(spacing_s)
            while len(got) < N and time.monotonic() < deadline:
                time.sleep(0.01)
            return (list(zip(got, sent)) if raw else got), at
        finally:
            taker.destroy()


def _bursts(at: list[float]) -> int:
    return 1 + sum(1 for a, b in zip(at, at[1:]) if b - a > BURST_GAP_S)


def test_a_pausing_thread_takes_batches_every_sample_in_order(monkeypatch):
    pause = 0.05
    got, at = _callback_times(monkeypatch, pause)
    assert got == [f"s{i}" for i in range(N)]
    # a wake-up's samples are called back together, and the next wake-up comes a whole pause later (on any
    # machine: the pause is a wait of the thread); 0.15 s of publishing make three or four batches
    gaps = [b - a for a, b in zip(at, at[1:]) if b - a > BURST_GAP_S]
    assert all(g >= 0.9 * pause for g in gaps), gaps
    assert _bursts(at) < N, at


def test_a_raw_sample_carries_the_time_dds_received_it_not_the_time_of_its_batch(monkeypatch):
    """The recorder logs each message at this time (its receive-time figures measure the graph, not its pause)."""
    from pen_common.ros.identified import RawSample

    pause = 0.05
    got, at = _callback_times(monkeypatch, pause, raw=True)
    assert len(got) == N and all(isinstance(raw, RawSample) for (raw, _), _ in got)
    late = []
    for (raw, called_ns), sent_ns in got:
        assert sent_ns <= raw.received_ns <= called_ns, (sent_ns, raw.received_ns, called_ns)
        late.append((called_ns - raw.received_ns) * 1e-9)
    # called back up to a pause after it came, where its receive time stays that of its arrival
    assert max(late) > 0.5 * pause > min(late), late


def test_a_backlog_is_taken_without_pauses(monkeypatch):
    """Takes bounded by the queue's room (here 4 samples) mean more samples wait in DDS: no pause until they
    are taken, so a consumer that fell behind catches up at full speed (40 samples at once: ten bounded takes,
    a second of pauses otherwise)."""
    from pen_common.ros import identified

    monkeypatch.setattr(identified, "QUEUE_MAX", 4)
    got, at = _callback_times(monkeypatch, identified.WAIT_SLICE_S, spacing_s=0.0)
    assert got == [f"s{i}" for i in range(N)]
    assert at[-1] - at[0] < 3 * identified.WAIT_SLICE_S, at


def test_a_thread_that_does_not_pause_calls_back_each_sample_as_it_comes(monkeypatch):
    got, at = _callback_times(monkeypatch, 0.0)
    assert got == [f"s{i}" for i in range(N)]
    # 5 ms apart, each taken as it comes (a thread held up by a busy machine takes a few at once)
    assert _bursts(at) >= N / 3, at


@pytest.mark.parametrize("bad", [-0.001, math.nan, math.inf, 0.2])
def test_a_pause_out_of_range_is_refused_naming_it(bad):
    from pen_common.ros import identified

    with pytest.raises(ValueError, match=r"pause_after_take_s = .*allowed: 0 to 0\.1 s"):
        identified.IdentifiedTaker(None, bad)


def test_the_recorder_pauses_and_the_nodes_do_not():
    from pen_common.ros.node_shell import ShellNode
    from pen_hand.ros.recorder import Recorder

    assert ShellNode.TAKE_PAUSE_S == 0.0
    # above 0, below the watchdog's 50 ms report period
    assert 0.0 < Recorder.TAKE_PAUSE_S < 0.05
