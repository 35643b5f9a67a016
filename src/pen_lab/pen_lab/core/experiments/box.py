"""The search space of the calibration: one searched parameter (:class:`SearchDim`) and the one rule
that draws and moves it inside its box.

:mod:`.front` (the Pareto front) and its single-score preset :mod:`.calibrate`
(round 1) search boxes of :class:`SearchDim` and sample and perturb them the
same way; the random calls are made in a fixed order, so a seed always gives
the same candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SearchDim", "draw_in", "perturb_in"]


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


@dataclass(frozen=True)
class SearchDim:
    """One searched parameter.

    ``keys`` maps a controller kind to the configuration key the value goes
    to (a dimension may mean a different key per controller: the predictive
    controller has its own gains); a kind missing from ``keys`` does not use
    the dimension.  ``nominal`` is the unfitted value and ``source`` where it
    comes from; ``lo``..``hi`` the documented physical range; ``zero_p`` the
    chance that a fitted damping term is exactly 0 (the study's D_T = 0).
    """

    name: str
    symbol: str
    keys: dict
    lo: float
    hi: float
    nominal: float
    source: str
    scale: str = "log"
    zero_p: float = 0.0
    unit: str = ""

    def draw(self, rng: np.random.Generator) -> float:
        """A fitted value: log-uniform or uniform in the range (exactly 0 with ``zero_p``)."""
        return draw_in(self.lo, self.hi, self.scale, self.zero_p, rng)

    def perturb(self, value: float, rng: np.random.Generator, width: float) -> float:
        """``value`` moved by a normal step of ``width`` (decades, or a fraction of the range), kept in the range."""
        return perturb_in(value, self.lo, self.hi, self.scale, self.zero_p, rng, width)

    def to_dict(self) -> dict:
        """JSON-ready (the search's record of its box)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}
