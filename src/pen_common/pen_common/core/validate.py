"""What a node accepts from the wire: the checks every received message passes (no rclpy).

Whatever arrives over DDS is untrusted: a participant of the same domain may
publish on any topic, and a message may come from a faulty node.  The nodes
decode a message into plain values and call these checks before any value
reaches a core; a message that fails is refused with the reason, counted by
topic (:class:`Rejections`), warned about at most once per
:data:`WARN_EVERY_S` per topic, reported on ``/diagnostics`` and otherwise
ignored: the node keeps running (docs/model.md, "What the hand accepts").

* an effort command (``/hand_effort_controller/commands`` and its stamped
  twin): exactly the three joints in order, finite efforts, each within the
  hand's effort limit (``pen_sim.hand.effort_limit.*``).  A command beyond
  the limit is refused, not clamped: the hand holds its last good command,
  as a servo driver refuses a goal beyond its limit (Dynamixel's "data range
  error") [A-effort-limit].
* a perceived sample (``/joint_states``, ``/fingertip/*/wrench``,
  ``/tactile/contacts``): a valid stamp no further ahead of the node's clock
  than :data:`FUTURE_SLACK_NS`, the expected number of values, finite joint
  values and forces (the tactile angle and rate are NaN when a contact is not
  felt, by the interface's convention, and may be).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from pen_common.core.records import JOINT_NAMES

__all__ = [
    "InvalidMessage",
    "WARN_EVERY_S",
    "FUTURE_SLACK_NS",
    "check_efforts",
    "check_stamp",
    "check_finite",
    "check_joint_state",
    "Rejections",
]

#: a refusal is warned about at most once per this many seconds per topic (the count is always kept)
WARN_EVERY_S = 1.0
#: a perceived sample may be stamped at most this far ahead of the receiving node's clock [ns]
#: (a sample is stamped when sensed, never after the clock that paced it; 1 s absorbs any lag of /clock)
FUTURE_SLACK_NS = 1_000_000_000


class InvalidMessage(ValueError):
    """A received message is malformed, non-finite or out of the accepted range (the text says which)."""


def check_efforts(
    efforts: Sequence[float], limits: tuple[float, float, float] | None = None, names: Sequence[str] = ()
) -> tuple[float, float, float]:
    """The three efforts [T, F, F'] of a command, checked (InvalidMessage naming the fault otherwise).

    ``names``: the joint names the message lists (empty: the ros2_control
    array, which has none); ``limits``: the largest magnitude of each effort
    (None: no limit).
    """
    if len(names) and tuple(names) != JOINT_NAMES:
        raise InvalidMessage(f"command names joints {list(names)}; expected {list(JOINT_NAMES)}")
    if len(efforts) != 3:
        raise InvalidMessage(f"command must have 3 efforts (wrist, upper finger, lower finger), got {len(efforts)}")
    values = (float(efforts[0]), float(efforts[1]), float(efforts[2]))
    if (
        limits is not None
        and abs(values[0]) <= limits[0]
        and abs(values[1]) <= limits[1]
        and abs(values[2]) <= limits[2]
    ):
        return values  # finite and within the limits (NaN fails every comparison): the common case, checked once
    for name, v in zip(JOINT_NAMES, values):
        if not math.isfinite(v):
            raise InvalidMessage(f"command has a non-finite effort {v!r} for {name}")
    if limits is not None:
        for name, v, lim in zip(JOINT_NAMES, values, limits):
            if abs(v) > lim:
                raise InvalidMessage(f"command effort {v:g} for {name} beyond the hand's limit {lim:g}")
    return values


def check_stamp(sec: int, nanosec: int, now_ns: int | None = None) -> int:
    """The stamp (sec, nanosec) as integer ns, checked: not negative, nanosec < 1e9, and (given the
    receiver's clock ``now_ns``) not more than :data:`FUTURE_SLACK_NS` ahead of it."""
    if sec < 0 or not 0 <= nanosec < 1_000_000_000:
        raise InvalidMessage(f"invalid stamp sec={sec} nanosec={nanosec}")
    t_ns = int(sec) * 1_000_000_000 + int(nanosec)
    if now_ns is not None and t_ns > now_ns + FUTURE_SLACK_NS:
        raise InvalidMessage(f"stamp {t_ns * 1e-9:.3f} s is ahead of the clock ({now_ns * 1e-9:.3f} s)")
    return t_ns


def check_finite(what: str, values: Sequence[float]) -> None:
    """InvalidMessage when one of ``values`` is NaN or infinite."""
    for v in values:
        if not math.isfinite(float(v)):
            raise InvalidMessage(f"{what} has a non-finite value {float(v)!r}")


def check_joint_state(
    what: str, names: Sequence[str], expected: Sequence[str], arrays: Sequence[Sequence[float]], finite: bool
) -> None:
    """A ``JointState`` of the joints ``expected``: the names (when listed) and every array of that
    length; ``finite``: every value finite (else NaN allowed, inf never)."""
    if len(names) and tuple(names) != tuple(expected):
        raise InvalidMessage(f"{what} names joints {list(names)}; expected {list(expected)}")
    for arr in arrays:
        if len(arr) != len(expected):
            raise InvalidMessage(f"{what} must have {len(expected)} values per field, got {len(arr)}")
        for v in arr:
            v = float(v)
            if math.isinf(v) or (finite and math.isnan(v)):
                raise InvalidMessage(f"{what} has a non-finite value {v!r}")


@dataclass
class Rejections:
    """Refused messages, counted by topic, with the rate limit of their warnings.

    :meth:`note` counts one refusal and returns the warning to log now, or
    None when one was logged for that topic less than :data:`WARN_EVERY_S`
    ago (the next one says how many were not logged).
    """

    warn_every_s: float = WARN_EVERY_S
    counts: dict[str, int] = field(default_factory=dict)
    last: dict[str, dict[str, str]] = field(default_factory=dict)  # topic -> reason, publisher of the last one
    _warned_at: dict[str, float] = field(default_factory=dict)
    _unlogged: dict[str, int] = field(default_factory=dict)

    def note(self, topic: str, reason: str, publisher: str, now_s: float, n: int = 1) -> str | None:
        """Count ``n`` refusals of ``topic`` (one reason, one publisher); the warning to log now, or None."""
        self.counts[topic] = self.counts.get(topic, 0) + n
        self.last[topic] = {"reason": reason, "publisher": publisher}
        t = self._warned_at.get(topic)
        if t is not None and now_s - t < self.warn_every_s:
            self._unlogged[topic] = self._unlogged.get(topic, 0) + n
            return None
        self._warned_at[topic] = now_s
        quiet = self._unlogged.pop(topic, 0) + n - 1
        more = f" ({quiet} more since the last warning)" if quiet else ""
        src = f" from {publisher}" if publisher else ""
        return f"{topic}: message{src} refused: {reason}{more}"

    @property
    def total(self) -> int:
        return sum(self.counts.values())
