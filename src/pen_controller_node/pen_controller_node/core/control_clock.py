"""When the real-time controller commands without a new sample: its control clock (no rclpy).

[A-control-clock] A controller that only answers arriving samples stops commanding when the
sensing pipeline stalls, and the hand holds one torque for the whole stall.  The real-time
``pen_controller`` node also ticks every sensor period on its own clock; :func:`bridge_due`
decides at each tick whether to command from the newest sample it has (the in-process loop
commands at every tick, so it needs no such rule).
"""

from __future__ import annotations

__all__ = ["bridge_due"]


def bridge_due(
    now_ns: int,
    *,
    last_answered_ns: int | None,
    last_command_ns: int | None,
    newest_sample_ns: int | None,
    period_ns: int,
    max_age_ns: int,
) -> bool:
    """Whether the tick ``now_ns`` needs a command from the newest sample.

    Yes when a sample has been answered before (the run has started), none was answered in the
    last 1.5 periods (a sample late by less than half a period is still answered by itself),
    this tick has no command yet, and the newest sample is at most ``max_age_ns`` old (beyond,
    the hand holds: a prediction that long is a guess).
    """
    if last_answered_ns is None or last_command_ns is None or newest_sample_ns is None or max_age_ns <= 0:
        return False
    return (
        now_ns - last_answered_ns >= 3 * period_ns // 2
        and now_ns - last_command_ns >= period_ns // 2
        and now_ns - newest_sample_ns <= max_age_ns
    )
