"""A node as the graph's nodes are for their taking threads, for the tests of
:mod:`pen_common.ros.identified`: a ``callback_lock`` (the callbacks then run on the taking thread, under
it), in a context of its own on a reserved domain, discovery on this host only."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def locked_node(name: str, monkeypatch) -> Iterator:
    """Yield ``(context, node)``; the context is shut down after (the node's takers first, by the caller)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from pen_common.ros import identified
    from pen_hand.ros.domain import reserve_domain_id

    class Locked(Node):
        def __init__(self, context) -> None:
            self.callback_lock = threading.RLock()
            super().__init__(name, context=context)

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv(identified.DELIVERY_ENV, raising=False)
    with reserve_domain_id() as reservation:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=reservation.domain)
        try:
            yield ctx, Locked(ctx)
        finally:
            rclpy.try_shutdown(context=ctx)


@contextmanager
def locked_taker(name: str, monkeypatch) -> Iterator:
    """:func:`locked_node` with a taking thread of its own: yield ``(context, node, taker)``; the taker is
    destroyed first (a taking thread left at the interpreter's exit aborts it)."""
    from pen_common.ros import identified

    with locked_node(name, monkeypatch) as (ctx, node):
        taker = identified.IdentifiedTaker(node)
        try:
            yield ctx, node, taker
        finally:
            taker.destroy()
