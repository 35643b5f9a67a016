"""A node's ``/clock`` goes ahead of the samples its taking thread still holds (``first``): after a stall
the backlog is checked against the time now and answered at the tick it is answered in.  Before, the
newest clock was delivered after the backlog (in the order received): a controller answered every queued
sample with the clock of before the stall, and the hand's adaptive play-out took the stall for a command
latency (found by a review).  Real rclpy, one context."""

from __future__ import annotations

import time

from locked_node import locked_taker

#: samples queued (the node not spun: a stall) before the clock's
BACKLOG = 20


def test_a_clock_sample_is_delivered_before_the_samples_queued_before_it(monkeypatch):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    with locked_taker("clock_first_probe", monkeypatch) as (ctx, node, taker):
        qos = QoSProfile(depth=2 * BACKLOG, reliability=ReliabilityPolicy.RELIABLE)
        order: list[str] = []
        data = taker.subscribe(String, "/first_data", qos, lambda msg, gid: order.append(msg.data))
        clock = taker.subscribe(String, "/first_clock", qos, lambda msg, gid: order.append(msg.data), first=True)
        plain = taker.subscribe(String, "/first_plain", qos, lambda msg, gid: order.append(msg.data))
        pubs = [node.create_publisher(String, t, qos) for t in ("/first_data", "/first_clock", "/first_plain")]
        deadline = time.monotonic() + 30.0
        while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < deadline:
            time.sleep(0.01)

        def taken(entry, n: int) -> None:
            while sum(k for _, _, k in entry.sequence.values()) < n:
                assert time.monotonic() < deadline, f"the taking thread did not take {entry.topic}"
                time.sleep(0.005)

        # no executor yet: nothing is called back, the thread queues what it takes (a stalled node)
        for i in range(BACKLOG):
            pubs[0].publish(String(data=f"d{i}"))
        taken(data, BACKLOG)
        pubs[2].publish(String(data="p"))  # a later sample of a subscription not marked first
        taken(plain, 1)
        pubs[1].publish(String(data="clock"))
        taken(clock, 1)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)  # never spun: the callbacks run on the taking thread, under the lock
        while len(order) < BACKLOG + 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        # the clock first, then the rest in the order received
        assert order == ["clock", *(f"d{i}" for i in range(BACKLOG)), "p"], order
