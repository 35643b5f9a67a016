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

from collections import Counter, deque
from typing import Any, Generic, TypeVar

import numpy as np

from pen_common.core.schema import PLAYOUT_MODES
from pen_common.core.sections import Latency

__all__ = ["Playout", "LatencyLine"]

T = TypeVar("T")


class Playout(Generic[T]):
    """Which of the items that have arrived a consumer takes at a tick (newest first, in order).

    ``mode = "newest"``: the newest item that has arrived (nothing waits).
    ``mode = "adaptive"``: each item is taken ``P`` ticks after the tick it
    was sent at, where ``P`` is the ``quantile`` of the ages (arrival tick
    minus send tick) seen over the last ``window`` ticks (1: the largest): a
    jitter buffer, which turns a jittered delay into a steady one for all but
    the rarest late items (those are skipped: the consumer holds) [A-playout].  With a steady delay both modes deliver
    the same items at the same ticks.

    Parameters
    ----------
    mode : {"newest", "adaptive"}
    window : int
        Ticks of age history that set ``P`` (adaptive only).
    quantile : float
        Which quantile of the ages sets ``P`` (adaptive only), in (0, 1].
    minimum : int
        ``P`` is never below this many ticks (adaptive only): a fixed part of
        the jitter buffer that absorbs short stalls without holding.
    initial : optional
        What the consumer has before anything arrives.

    Attributes
    ----------
    held : int
        Ticks at which nothing newer was taken (the consumer kept the last item).
    overtaken : int
        Items never taken because a newer one was taken first.
    """

    MODES = PLAYOUT_MODES

    def __init__(
        self, mode: str = "newest", window: int = 100, initial: T | None = None, quantile: float = 1.0, minimum: int = 0
    ):
        if mode not in self.MODES:
            raise ValueError(f"playout mode {mode!r}: allowed: {', '.join(self.MODES)}")
        self.mode = mode
        self.window = max(1, int(window))
        self.quantile = float(quantile)
        self.minimum = int(minimum)
        self.initial = initial
        self.reset()

    def reset(self) -> None:
        """Forget every item."""
        self.current: Any = self.initial
        self.current_sent = -1
        self.arrived: list[tuple[int, Any]] = []  # (send tick, item), arrived and not yet taken
        self.ages: deque[tuple[int, int]] = deque()  # (arrival tick, age) of the last window
        self._age_counts: Counter[int] = Counter()  # how many of self.ages have each age
        self._arrivals_ordered = True  # arrival ticks offered in order: expire from the left
        self.playout = 0
        self.held = 0
        self.overtaken = 0

    def offer(self, item: T, sent: int, arrival: int) -> None:
        """``item``, sent at tick ``sent``, arrived at tick ``arrival`` (>= sent)."""
        if sent <= self.current_sent:
            self.overtaken += 1  # older than what the consumer already has
            return
        self.arrived.append((sent, item))
        if self.mode == "adaptive":
            if self.ages and arrival < self.ages[-1][0]:
                self._arrivals_ordered = False
            self.ages.append((arrival, arrival - sent))
            self._age_counts[arrival - sent] += 1

    def take(self, tick: int) -> tuple[T, bool]:
        """(what the consumer has at ``tick``, whether it is new)."""
        if self.mode == "adaptive":
            limit = tick - self.window
            if self._arrivals_ordered:
                while self.ages and self.ages[0][0] <= limit:
                    _, age = self.ages.popleft()
                    self._age_counts[age] -= 1
                    if not self._age_counts[age]:
                        del self._age_counts[age]
            else:
                self.ages = deque(a for a in self.ages if a[0] > limit)
                self._age_counts = Counter(age for _, age in self.ages)
            n = len(self.ages)
            self.playout = 0
            if n:
                # the element a sort of the window's ages would pick at this quantile, found by
                # walking the few distinct ages (whole ticks) instead of sorting every tick
                rank = min(n - 1, int(self.quantile * n + 0.999999) - 1)
                seen = 0
                for age in sorted(self._age_counts):
                    seen += self._age_counts[age]
                    if seen > rank:
                        self.playout = age
                        break
            self.playout = max(self.playout, self.minimum)
        due = tick - self.playout
        eligible = [x for x in self.arrived if x[0] <= due]
        if eligible:
            # the newest stamp; of two with the same stamp (the real-time controller's control clock
            # and its answer to a late sample, for one tick) the one that arrived last
            sent, item = max(reversed(eligible), key=lambda x: x[0])
            self.overtaken += len(eligible) - 1
            self.arrived = [x for x in self.arrived if x[0] > sent]
            self.current, self.current_sent = item, sent
            return item, True
        self.held += 1
        return self.current, False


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

    def __init__(
        self,
        spec: Latency,
        initial: T | None = None,
        playout: str = "newest",
        window: int = 100,
        quantile: float = 1.0,
        minimum: int = 0,
    ):
        self.initial = initial
        self.fixed = int(spec.samples)
        self.kind = spec.jitter
        self.jitter_max = int(spec.jitter_max_samples)
        weights = np.asarray(spec.histogram, dtype=float)
        self.weights = weights / weights.sum()
        self.seed = int(spec.seed)
        self.jittered = (self.kind == "uniform" and self.jitter_max > 0) or (
            self.kind == "histogram" and self.weights.size > 1
        )
        self.buffer: Playout[T] = Playout(playout, window, initial, quantile, minimum)
        # no delay, no jitter and no playout floor: every age is 0, so both playouts deliver each item
        # at the tick it is sent; the general path gives the same without its bookkeeping (the plant
        # sends one item per command)
        self.immediate = not self.jittered and self.fixed == 0 and int(minimum) == 0
        self.reset()

    @property
    def held(self) -> int:
        """Ticks at which nothing newer arrived (the consumer kept the last item)."""
        return self.buffer.held

    @property
    def overtaken(self) -> int:
        """Items never delivered because a newer one was delivered first."""
        return self.buffer.overtaken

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
        self._in_flight: list[tuple[int, int, Any]] = []  # (arrival tick, send tick, item)
        self.buffer.reset()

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
        buf = self.buffer
        if self.immediate:
            buf.current, buf.current_sent = item, k
            return item, True
        if buf.current is None:
            # the first item: there all along (primed), whatever its delay
            buf.offer(item, k, k)
            return buf.take(k)
        self._in_flight.append((k + self.draw(), k, item))
        arrived = [x for x in self._in_flight if x[0] <= k]
        if arrived:
            self._in_flight = [x for x in self._in_flight if x[0] > k]
            for arrival, sent, it in sorted(arrived, key=lambda x: x[1]):
                buf.offer(it, sent, arrival)
        return buf.take(k)
