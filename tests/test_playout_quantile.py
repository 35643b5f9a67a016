"""The adaptive playout's quantile, kept incrementally, picks what sorting every window would pick."""

from __future__ import annotations

import numpy as np
import pytest

from pen_common.core.latency import Playout


@pytest.mark.parametrize("quantile", [0.5, 0.9, 1.0])
@pytest.mark.parametrize("ordered", [True, False])
def test_incremental_quantile_equals_sorting(quantile, ordered):
    """Against the definition (filter the window, sort every age, index the quantile), tick by tick.

    ``ordered``: arrival ticks offered in order (the in-process loop: the
    fast path); otherwise they go backwards now and then (the slow path).
    """
    rng = np.random.default_rng(3)
    window, minimum = 37, 1
    pl = Playout("adaptive", window=window, quantile=quantile, minimum=minimum, initial=0)
    brute: list[tuple[int, int]] = []
    for tick in range(800):
        for _ in range(int(rng.integers(0, 3))):  # 0-2 items arrive at this tick
            arrival = tick if ordered else tick - int(rng.integers(0, 4))
            age = int(rng.integers(0, 7))
            before = pl.overtaken
            pl.offer(arrival - age, arrival - age, arrival)
            if pl.overtaken == before:  # an item older than the one taken is dropped, age and all
                brute.append((arrival, age))
        pl.take(tick)
        brute = [a for a in brute if a[0] > tick - window]
        ages = sorted(a for _, a in brute)
        want = ages[min(len(ages) - 1, int(quantile * len(ages) + 0.999999) - 1)] if ages else 0
        assert pl.playout == max(want, minimum), tick
    assert pl._arrivals_ordered is ordered
