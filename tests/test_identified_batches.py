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


def _callback_times(monkeypatch, pause_s: float) -> tuple[list[str], list[float]]:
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
                got.append(msg.data)
                at.append(time.monotonic())

            taker.subscribe(String, "/batch_data", qos, on)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)  # never spun: the callbacks run on the taking thread, under the lock
            pub = node.create_publisher(String, "/batch_data", qos)
            deadline = time.monotonic() + 30.0
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
            for i in range(N):
                pub.publish(String(data=f"s{i}"))
                time.sleep(SPACING_S)
            while len(got) < N and time.monotonic() < deadline:
                time.sleep(0.01)
            return got, at
        finally:
            taker.destroy()


def _bursts(at: list[float]) -> int:
    return 1 + sum(1 for a, b in zip(at, at[1:]) if b - a > BURST_GAP_S)


def test_a_pausing_thread_takes_batches_every_sample_in_order(monkeypatch):
    pause = 0.05
    got, at = _callback_times(monkeypatch, pause)
    assert got == [f"s{i}" for i in range(N)]
    # 0.15 s of publishing: about three wake-ups (a late publisher on a busy machine only merges batches)
    assert _bursts(at) <= N * SPACING_S / pause + 3, at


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
