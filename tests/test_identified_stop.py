"""pen_common.ros.identified's taking thread stops at once when its subscriptions are destroyed: a guard
condition wakes its wait, which otherwise ends only after WAIT_SLICE_S (0.1 s, per taker of every node,
at every run's end: about half of a run's node stop time); once held (a node's end), it calls nothing
back; a callback may destroy its own taker.  Real rclpy, one context."""

from __future__ import annotations

import time

from locked_node import locked_node

from pen_common.ros import identified

#: the taker's wait, made long here so that only the wake-up can end it in time [s]
LONG_WAIT_S = 6.0


def test_destroy_wakes_the_taking_thread_inside_its_wait(monkeypatch):
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from pen_hand.ros.domain import reserve_domain_id

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setattr(identified, "WAIT_SLICE_S", LONG_WAIT_S)
    with reserve_domain_id() as reservation:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=reservation.domain)
        try:
            node = rclpy.create_node("listener", context=ctx)
            sub = identified.IdentifiedSubscription(node, JointState, "/stop_probe", QoSProfile(depth=10), print)
            time.sleep(0.5)  # the thread is inside its first wait, LONG_WAIT_S long
            thread = sub._taker._thread
            assert thread is not None and thread.is_alive()
            t0 = time.monotonic()
            sub.destroy()
            took = time.monotonic() - t0
            # without the wake-up: the rest of the wait, 5.5 s; with it, milliseconds (a busy machine: well under 3 s)
            assert not thread.is_alive() and took < LONG_WAIT_S / 2, took
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)


def test_held_delivery_calls_nothing_back_and_a_callback_destroying_its_own_taker_returns(monkeypatch):
    # a node with a callback lock: its samples are called back on the taking thread; after hold_delivery
    # (the spin loop's first step at a node's end) none is, however many arrive; and a callback that destroys
    # its own subscription (pen_sim's start timer does, from the executor's thread) does not hang on a join
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from std_msgs.msg import String

    with locked_node("held_probe", monkeypatch) as (ctx, node):
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)  # never spun: the callbacks run on the taking thread
        got: list[str] = []
        threads: set[bool] = set()

        def on_sample(msg, gid: str) -> None:
            threads.add(threading.get_ident() == threading.main_thread().ident)
            got.append(msg.data)

        qos = QoSProfile(depth=50)
        pub = node.create_publisher(String, "/held_probe", qos)
        sub = identified.IdentifiedSubscription(node, String, "/held_probe", qos, on_sample)
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        for i in range(5):
            pub.publish(String(data=str(i)))
        while len(got) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert got == ["0", "1", "2", "3", "4"] and threads == {False}, (got, threads)
        # a callback that destroys its own taker
        done = threading.Event()

        def destroy_own(msg, gid: str) -> None:
            own.destroy()
            done.set()

        own = identified.IdentifiedSubscription(node, String, "/held_probe_own", qos, destroy_own)
        pub2 = node.create_publisher(String, "/held_probe_own", qos)
        while pub2.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        pub2.publish(String(data="x"))
        assert done.wait(30.0), "the callback that destroyed its own taker did not return"
        identified.hold_delivery(node)
        for i in range(5, 10):
            pub.publish(String(data=str(i)))
        # the taking thread takes them (its publishers' sequence numbers count every sample taken)
        while sum(taken for _, _, taken in sub._entry.sequence.values()) < 10 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sum(taken for _, _, taken in sub._entry.sequence.values()) == 10, sub._entry.sequence
        assert got == ["0", "1", "2", "3", "4"], got

        sub.destroy()
        node.destroy_node()
