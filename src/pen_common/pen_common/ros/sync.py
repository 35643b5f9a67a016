"""Matching the messages of one sample across topics, by header stamp (no rclpy)."""

from __future__ import annotations

import collections

__all__ = ["StampSync"]


class StampSync:
    """Collects one message per input topic for the same stamp (no rclpy).

    A node whose step needs several topics of one sample (the sensor node
    four, the controller seven) calls :meth:`add` from each subscription's
    callback; it returns the complete tuple once the last one of that stamp
    arrives.  Stamps older than a completed one are dropped (in real-time mode
    a late partial sample is superseded; in lockstep none is ever partial).
    The stamp of the last completed sample may come again: a delayed channel
    re-delivers its newest sample when nothing newer has arrived (the stamp is
    the time the sample stands for), and that is a sample of its own.
    """

    def __init__(self, n_inputs: int, keep: int = 8, remember: int = 64):
        self.n = n_inputs
        self.keep = keep
        self.pending: dict[int, list] = {}
        self.last_done = -1
        self.dropped = 0
        #: the stamps of the last ``remember`` messages or partial rows dropped (to name them)
        self.dropped_stamps: collections.deque[int] = collections.deque(maxlen=remember)

    def add(self, slot: int, t_ns: int, msg):
        """Message ``msg`` of stamp ``t_ns`` on input ``slot``; the complete row of that stamp, or None."""
        if t_ns < self.last_done:
            self.dropped += 1
            self.dropped_stamps.append(t_ns)
            return None
        row = self.pending.get(t_ns)
        if row is None:
            row = self.pending[t_ns] = [None] * (self.n + 1)
            row[self.n] = 0
            if len(self.pending) > self.keep:
                oldest = min(self.pending)
                del self.pending[oldest]
                self.dropped += 1
                self.dropped_stamps.append(oldest)
        if row[slot] is None:
            row[self.n] += 1
        row[slot] = msg
        if row[self.n] < self.n:
            return None
        del self.pending[t_ns]
        for old in [s for s in self.pending if s < t_ns]:
            del self.pending[old]
            self.dropped += 1
            self.dropped_stamps.append(old)
        self.last_done = t_ns
        return row[: self.n]
