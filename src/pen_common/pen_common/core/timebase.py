"""Time as the graph counts it: integer nanoseconds (ROS stamps), one home for the conversions.

Every sample and command carries the time it stands for as integer
nanoseconds (``t_ns``); seconds are derived as ``t_ns * 1e-9`` everywhere, the
same expression in every runner so that they compute bit-identical numbers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["NS_PER_S", "ns_to_s", "s_to_ns", "split_ns", "join_ns", "command_age_summary"]

NS_PER_S = 1_000_000_000


def ns_to_s(t_ns: int) -> float:
    """Seconds of integer nanoseconds (``t_ns * 1e-9``, the one expression used everywhere)."""
    return t_ns * 1e-9


def s_to_ns(t: float) -> int:
    """Integer nanoseconds nearest to ``t`` seconds."""
    return int(round(t * 1e9))


def split_ns(t_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a ``builtin_interfaces/Time`` for ``t_ns`` >= 0."""
    return divmod(int(t_ns), NS_PER_S)


def join_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of (sec, nanosec)."""
    return int(sec) * NS_PER_S + int(nanosec)


def command_age_summary(ages_ns, held) -> dict:
    """``command_age_ms_p50``, ``_p99``, ``_max`` of the applied commands' ages, and ``commands_held``."""
    a = np.asarray(ages_ns if ages_ns is not None else [], dtype=float) * 1e-6
    if a.size == 0:
        return {
            "command_age_ms_p50": None,
            "command_age_ms_p99": None,
            "command_age_ms_max": None,
            "commands_held": held,
        }
    return {
        "command_age_ms_p50": float(np.percentile(a, 50)),
        "command_age_ms_p99": float(np.percentile(a, 99)),
        "command_age_ms_max": float(a.max()),
        "commands_held": held,
    }
