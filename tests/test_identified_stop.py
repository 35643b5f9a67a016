"""pen_common.ros.identified's taking thread stops at once when its subscriptions are destroyed: a guard
condition wakes its wait, which otherwise ends only after WAIT_SLICE_S (0.1 s, per taker of every node,
at every run's end: about half of a run's node stop time).  Real rclpy, one context, no message sent."""

from __future__ import annotations

import time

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
