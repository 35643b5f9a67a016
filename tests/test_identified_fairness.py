"""pen_common.ros.identified's taking thread takes from its ready subscriptions in turn: one flooded topic
does not keep another's samples waiting in DDS until the flood is drained.  The taking is bounded by the
queue's room, so with a slow consumer the subscription taken from first gets all of it; before, the first
in the wait set always went first (the recorder's ``/sim`` samples waited seconds behind a ``/clock``
flood, and the watchdog, which sees through the recorder, blamed an idle node).  Real rclpy, one context."""

from __future__ import annotations

import time

from locked_node import locked_taker

from pen_common.ros import identified

#: samples waiting on the flooded topic when the other one's sample arrives
BACKLOG = 5 * identified.QUEUE_MAX


def test_a_sample_behind_a_flood_on_another_topic_is_delivered_within_three_queues(monkeypatch):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    with locked_taker("fair_probe", monkeypatch) as (ctx, node, taker):
        qos = QoSProfile(depth=2 * BACKLOG, reliability=ReliabilityPolicy.RELIABLE)
        order: list[str] = []
        # the flooded topic first in the wait set: the one that used to be taken from first every time
        flooded = taker.subscribe(String, "/fair_flooded", qos, lambda msg, gid: order.append("flooded"))
        taker.subscribe(String, "/fair_other", qos, lambda msg, gid: order.append("other"))
        pubs = [node.create_publisher(String, t, qos) for t in ("/fair_flooded", "/fair_other")]
        deadline = time.monotonic() + 30.0
        while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        # no executor yet: nothing is called back; the thread fills its queue and leaves the rest in DDS
        for _ in range(BACKLOG):
            pubs[0].publish(String(data="f"))
        while sum(n for _, _, n in flooded.sequence.values()) < identified.QUEUE_MAX:
            assert time.monotonic() < deadline, "the taking thread did not fill its queue"
            time.sleep(0.01)
        pubs[1].publish(String(data="o"))  # in the reader's history at once (one participant: no transport)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)  # never spun: the callbacks run on the taking thread, under the lock
        while "other" not in order and time.monotonic() < deadline:
            time.sleep(0.01)
        assert "other" in order, f"the other topic's sample never came ({len(order)} flooded ones did)"
        # the queue taken before the sample came, at most one more queue's worth before its turn, and
        # the rest of the batch it is taken in (a batch is delivered in the order received); first in
        # the wait set every time, the flood went first until drained: at BACKLOG
        assert order.index("other") < 3 * identified.QUEUE_MAX, order.index("other")
