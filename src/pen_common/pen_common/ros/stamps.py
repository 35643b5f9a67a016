"""Header stamps of ROS messages <-> integer nanoseconds (the one home of that conversion).

Works for rclpy messages and for the ones ``rosbags`` deserialises alike.
"""

from __future__ import annotations

from collections.abc import Iterable

from pen_common.core.timebase import join_ns, split_ns

__all__ = ["stamp_ns", "time_ns", "set_stamp", "set_stamps"]


def time_ns(stamp) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return join_ns(stamp.sec, stamp.nanosec)


def stamp_ns(msg) -> int:
    """Integer nanoseconds of a stamped message's ``header.stamp``."""
    return time_ns(msg.header.stamp)


def set_stamp(stamp, t_ns: int) -> None:
    """Write ``t_ns`` into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = split_ns(t_ns)


def set_stamps(msgs: Iterable, t_ns: int) -> None:
    """Write ``t_ns`` into the header stamp of every message of ``msgs``."""
    sec, nsec = split_ns(t_ns)
    for m in msgs:
        m.header.stamp.sec = sec
        m.header.stamp.nanosec = nsec
