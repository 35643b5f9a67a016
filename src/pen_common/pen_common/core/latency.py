"""A latency channel: what was sent at one tick arrives some whole ticks later (no rclpy).

Sensory (inbound) and motor (outbound) delays of the hand (study §7.2) are
whole sensor periods: a fixed part plus, optionally, a jitter drawn per item
(uniformly from 0..J extra periods, or from a histogram of extra periods, e.g.
a measured latency histogram) [A-jitter].  The channel delivers in order, the
newest arrival wins: at each tick the consumer gets the newest item that has
arrived, or the one it had (held) when nothing newer arrived; an item
overtaken by a newer one is never delivered.  The first item is taken as
having been there all along (the run starts from rest), so a consumer never
sees nothing.

The draws come from a generator seeded by the channel's own seed, one draw
per item sent, so the in-process loop and the node graph (each owning the same
core) deliver exactly the same items at the same ticks.
"""
from __future__ import annotations

from typing import Any, Generic, TypeVar

import numpy as np

from pen_common.core.sections import Latency

__all__ = ["LatencyLine"]

T = TypeVar("T")


class LatencyLine(Generic[T]):
    """One latency channel (see the module docstring).

    Parameters
    ----------
    spec : Latency
        Fixed samples, jitter kind (``none``, ``uniform``, ``histogram``), the
        uniform bound, the histogram weights and the seed.
    initial : optional
        What the consumer has before anything arrives (a motor channel: the
        zero command).  None: the first item sent is taken as there all along.

    Attributes
    ----------
    held : int
        Ticks at which nothing newer arrived (the consumer kept the last item).
    overtaken : int
        Items never delivered because a newer one arrived first.
    """

    def __init__(self, spec: Latency, initial: T | None = None):
        self.initial = initial
        self.fixed = int(spec.samples)
        self.kind = spec.jitter
        self.jitter_max = int(spec.jitter_max_samples)
        weights = np.asarray(spec.histogram, dtype=float)
        self.weights = weights / weights.sum()
        self.seed = int(spec.seed)
        self.jittered = (self.kind == "uniform" and self.jitter_max > 0) or (
            self.kind == "histogram" and self.weights.size > 1)
        self.reset()

    @property
    def max_delay(self) -> int:
        """The largest delay an item can have [ticks]."""
        if self.kind == "uniform":
            return self.fixed + self.jitter_max
        if self.kind == "histogram":
            return self.fixed + self.weights.size - 1
        return self.fixed

    def reset(self) -> None:
        """Empty the channel and restart the jitter draws from the seed."""
        self.rng = np.random.default_rng(self.seed)
        self.tick = 0
        self._in_flight: list[tuple[int, int, Any]] = []   # (arrival tick, send tick, item)
        self._current: Any = self.initial
        self._current_sent = -1
        self.held = 0
        self.overtaken = 0

    def draw(self) -> int:
        """The delay of the next item [ticks]: the fixed part plus its jitter."""
        if not self.jittered:
            return self.fixed
        if self.kind == "uniform":
            return self.fixed + int(self.rng.integers(0, self.jitter_max + 1))
        return self.fixed + int(self.rng.choice(self.weights.size, p=self.weights))

    def send(self, item: T) -> tuple[T, bool]:
        """Send ``item`` at this tick; returns (the item delivered at this tick, whether it is new).

        Without a delay the item itself is delivered at once.
        """
        k = self.tick
        self.tick += 1
        if self._current is None:
            # the first item: there all along (primed), whatever its delay
            self._current, self._current_sent = item, k
            return item, True
        delay = self.draw()
        if delay == 0 and not self._in_flight:
            self._current, self._current_sent = item, k
            return item, True
        self._in_flight.append((k + delay, k, item))
        arrived = [x for x in self._in_flight if x[0] <= k]
        if arrived:
            self._in_flight = [x for x in self._in_flight if x[0] > k]
            newest = max(arrived, key=lambda x: x[1])
            if newest[1] > self._current_sent:
                self.overtaken += sum(1 for x in arrived if x[1] < newest[1] and x[1] > self._current_sent)
                self._current, self._current_sent = newest[2], newest[1]
                # anything sent before what was just delivered can never be delivered now
                dropped = [x for x in self._in_flight if x[1] < newest[1]]
                self.overtaken += len(dropped)
                self._in_flight = [x for x in self._in_flight if x[1] > newest[1]]
                return self._current, True
        self.held += 1
        return self._current, False
