"""Drawing and moving one searched parameter inside its box: the one rule both calibrations use.

:mod:`.calibrate` (the single-score search) and :mod:`.front` (the Pareto
front) sample and perturb their dimensions the same way; the random calls are
made in a fixed order, so a seed always gives the same candidates.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["draw_in", "perturb_in"]


def draw_in(lo: float, hi: float, scale: str, zero_p: float, rng: np.random.Generator) -> float:
    """A value of ``lo..hi``: log-uniform (``scale == "log"``) or uniform; exactly 0 with probability ``zero_p``."""
    if zero_p and rng.random() < zero_p:
        return 0.0
    if scale == "log":
        return float(10 ** rng.uniform(math.log10(lo), math.log10(hi)))
    return float(rng.uniform(lo, hi))


def perturb_in(
    value: float, lo: float, hi: float, scale: str, zero_p: float, rng: np.random.Generator, width: float
) -> float:
    """``value`` moved by a normal step of ``width`` (decades, or a fraction of the box), clipped to it.

    A damping term at exactly 0 (``zero_p`` > 0) stays 0 or is drawn afresh, half and half.
    """
    if value == 0.0 and zero_p:
        return 0.0 if rng.random() < 0.5 else draw_in(lo, hi, scale, zero_p, rng)
    if scale == "log":
        v = value * 10 ** rng.normal(0.0, width)
    else:
        v = value + rng.normal(0.0, width) * (hi - lo)
    return float(min(max(v, lo), hi))
