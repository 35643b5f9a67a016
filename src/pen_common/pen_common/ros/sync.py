"""Matching the messages of one sample across topics, by header stamp (no rclpy)."""

from __future__ import annotations

import collections

__all__ = ["StampSync", "KEEP_PENDING"]

#: partial stamps a sync keeps pending (the oldest is dropped past them): 1.28 s of samples at 100 Hz.  An
#: input that lags the others by more than this completes no row at all (each new stamp pushes out the
#: oldest, the next one to complete); with 8, a controller whose estimates came 80 ms after the
#: perception (a loaded machine, an estimator catching up in real time) went silent
KEEP_PENDING = 128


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

    With ``repeats`` a stamp's message whose input is already filled in that
    stamp's pending row starts the stamp's next row, instead of replacing the
    message: for a bag, whose log order may interleave the topics of two
    samples that stand for the same stamp (a re-delivery logged before another
    topic's first delivery), each topic's messages being in order.
    """

    def __init__(self, n_inputs: int, keep: int = KEEP_PENDING, remember: int = 64, repeats: bool = False):
        self.n = n_inputs
        self.keep = keep
        self.repeats = repeats
        self.pending: dict[int, list] = {}
        #: with ``repeats``: the rows of a pending stamp after its first, in order
        self.later: dict[int, collections.deque[list]] = {}
        self.last_done = -1
        self.dropped = 0
        #: the stamps of the last ``remember`` messages or partial rows dropped (to name them)
        self.dropped_stamps: collections.deque[int] = collections.deque(maxlen=remember)
        self._fresh: collections.deque[int] = collections.deque(maxlen=remember)  # since the last drained()

    def add(self, slot: int, t_ns: int, msg):
        """Message ``msg`` of stamp ``t_ns`` on input ``slot``; the complete row of that stamp, or None."""
        if t_ns < self.last_done:
            self.dropped += 1
            self.dropped_stamps.append(t_ns)
            self._fresh.append(t_ns)
            return None
        row = self.pending.get(t_ns)
        if row is None:
            row = self.pending[t_ns] = [None] * (self.n + 1)
            row[self.n] = 0
            if len(self.pending) > self.keep:
                self._drop(min(self.pending))
        if row[slot] is not None and self.repeats:
            queue = self.later.setdefault(t_ns, collections.deque())
            row = next((r for r in queue if r[slot] is None), None)
            if row is None:
                row = [None] * self.n + [0]
                queue.append(row)
        if row[slot] is None:
            row[self.n] += 1
        row[slot] = msg
        if row[self.n] < self.n:
            return None
        later = self.later.get(t_ns)
        # the stamp's next row is pending now (a later row fills only inputs its first has: it completes after)
        if later:
            self.pending[t_ns] = later.popleft()
            if not later:
                del self.later[t_ns]
        else:
            del self.pending[t_ns]
        for old in [s for s in self.pending if s < t_ns]:
            self._drop(old)
        self.last_done = t_ns
        return row[: self.n]

    def _drop(self, t_ns: int) -> None:
        """Drop the pending rows of stamp ``t_ns``, counted (each row of a repeated stamp once)."""
        del self.pending[t_ns]
        for _ in range(1 + len(self.later.pop(t_ns, ()))):
            self.dropped += 1
            self.dropped_stamps.append(t_ns)
            self._fresh.append(t_ns)

    def drained(self) -> list[int]:
        """The stamps dropped since the last call, in order (a stamp once per message or row dropped)."""
        fresh = list(self._fresh)
        self._fresh.clear()
        return fresh
