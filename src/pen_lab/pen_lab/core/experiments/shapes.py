"""Shape measures of parametric plots (study section 6.3).

The study calls the q–q̇ portraits of Figure 6.4 "square": the pen rolls at a
nearly constant rate (a flat edge in q̇) and reverses abruptly in the twisting
phase (a vertical edge).  :func:`squareness` puts a number on it: the area
the loop encloses over one forcing period, as a fraction of its bounding box.
A sinusoid (ellipse) gives π/4 ≈ 0.785, a triangle wave in q (rectangle) 1.0,
a figure-eight or a V shape (Figure 6.6) much less.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ELLIPSE_SQUARENESS", "loop_area", "reversals", "squareness", "window"]

#: squareness of an ellipse (a sinusoidal q): π/4
ELLIPSE_SQUARENESS = math.pi / 4.0


def loop_area(x: np.ndarray, y: np.ndarray) -> float:
    """Signed area enclosed by the polygon (x_i, y_i), closed back to its start (shoelace)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 3:
        return 0.0
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def reversals(rate: np.ndarray, dead_band: float = 0.05) -> int:
    """Sign changes of ``rate`` around the closed cycle, ignoring values within
    ``dead_band`` of its largest magnitude (numerical wiggles at a turning point)."""
    r = np.asarray(rate, dtype=float)
    if r.size == 0:
        return 0
    big = np.abs(r) > dead_band * np.max(np.abs(r))
    sg = np.sign(r[big])
    if sg.size < 2:
        return 0
    return int(np.sum(sg != np.roll(sg, 1)))


def squareness(x: np.ndarray, y: np.ndarray) -> float:
    """|area| of the closed loop (x, y) over its bounding-box area, in [0, 1].

    Pass exactly one period of the orbit (one forcing period for period-1),
    x = q and y = q̇.  A square portrait is one simple loop: q turns back
    exactly twice, so q̇ changes sign twice.  A loop whose q̇ changes sign more
    often (lobes, a figure-eight, period doubling) is not square and scores 0:
    its shoelace area would mean nothing.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    box = float(np.ptp(x) * np.ptp(y)) if x.size else 0.0
    if box <= 0.0 or not math.isfinite(box):
        return 0.0
    if reversals(y) > 2:
        return 0.0
    return min(1.0, abs(loop_area(x, y)) / box)


def window(t: np.ndarray, t_end: float, length: float) -> np.ndarray:
    """Boolean mask of the samples in [t_end - length, t_end]."""
    t = np.asarray(t, dtype=float)
    return (t >= t_end - length - 1e-12) & (t <= t_end + 1e-12)
