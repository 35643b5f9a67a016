"""Read the series the experiments need out of a run's Trajectory.

:func:`pen_hand.core.inprocess.run` returns a Trajectory whose ``fine`` member
holds high-rate plant rows in the kernel's record layout
(:data:`pen_sim_node.core.kernel.NREC` columns: t, the 12 states, then per finger
active, sticking, F_n, F_t, δ).  This module is the one place that knows that
layout on the experiments' side, so the analyses take plain arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# the kernel's record layout, by name (no numba import needed)
from pen_sim_node.core.layout import NREC, REC

__all__ = ["Fine", "fine_of", "contact_phases"]


@dataclass
class Fine:
    """High-rate plant series of one run (SI units).

    ``penetration_upper``/``_lower`` are δ of each fingertip, meaningful
    where the matching ``active_*`` is true.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    q: np.ndarray
    q_rate: np.ndarray
    theta: np.ndarray
    theta_rate: np.ndarray
    r_upper: np.ndarray
    r_lower: np.ndarray
    active_upper: np.ndarray
    active_lower: np.ndarray
    sticking_upper: np.ndarray
    sticking_lower: np.ndarray
    normal_force_upper: np.ndarray
    normal_force_lower: np.ndarray
    penetration_upper: np.ndarray
    penetration_lower: np.ndarray

    @classmethod
    def from_named(cls, t: np.ndarray, g) -> Fine:
        """From series named as the kernel's record columns and the truth record (``pen_x``, ...,
        ``contact_upper_active``, ...: the same names), sampled at ``t``."""

        def col(name):
            return np.asarray(g[name])

        def flag(name):
            return np.asarray(g[name]).astype(float) > 0.5

        return cls(
            t=t,
            x=col("pen_x"),
            y=col("pen_y"),
            q=col("pen_angle"),
            q_rate=col("pen_rate"),
            theta=col("wrist_angle"),
            theta_rate=col("wrist_rate"),
            r_upper=col("finger_upper"),
            r_lower=col("finger_lower"),
            active_upper=flag("contact_upper_active"),
            active_lower=flag("contact_lower_active"),
            sticking_upper=flag("contact_upper_sticking"),
            sticking_lower=flag("contact_lower_sticking"),
            normal_force_upper=col("contact_upper_normal_force"),
            normal_force_lower=col("contact_lower_normal_force"),
            penetration_upper=col("contact_upper_penetration"),
            penetration_lower=col("contact_lower_penetration"),
        )

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> Fine:
        """From kernel record rows (n, NREC)."""
        r = np.asarray(rows, dtype=float)
        if r.ndim != 2 or r.shape[1] != NREC:
            raise ValueError(f"fine record has shape {r.shape}; expected (n, {NREC})")
        return cls.from_named(r[:, REC["t"]], {name: r[:, j] for name, j in REC.items()})

    def mean_penetration(self, t_start: float = 0.0) -> float:
        """Mean δ over the samples (after ``t_start``) where a contact is active,
        both fingertips pooled; NaN if none (the δ of eq 6.6)."""
        w = self.t >= t_start
        vals = np.concatenate(
            [self.penetration_upper[w & self.active_upper], self.penetration_lower[w & self.active_lower]]
        )
        return float(np.mean(vals)) if vals.size else float("nan")


def fine_of(traj) -> Fine:
    """The :class:`Fine` series of a run.

    Parameters
    ----------
    traj : Trajectory or similar
        ``traj.fine`` is a dict of :data:`pen_hand.core.inprocess.FINE_FIELDS`
        columns (in-process runs), kernel record rows (the imposed-wrist
        runs), or empty / absent with ``traj.truth`` present (node-graph runs:
        the sample-rate truth series).
    """
    f = getattr(traj, "fine", None)
    if (f is None or (isinstance(f, dict) and len(f.get("t", ())) == 0)) and getattr(traj, "truth", None):
        # no high-rate rows (e.g. a node-graph run): the sample-rate truth series, same names
        return Fine.from_named(np.asarray(traj.t, dtype=float), traj.truth)
    if f is None:
        raise ValueError("this trajectory holds no high-rate plant record (run with record_rate_hz > 0)")
    if isinstance(f, dict):
        if "pen_angle" in f:
            return Fine.from_named(np.asarray(f["t"]), f)  # kernel.REC_COLUMNS names
        raise ValueError(
            f"this trajectory's fine record names {sorted(f)[:4]}...; expected pen_hand.core.inprocess.FINE_FIELDS"
        )
    return Fine.from_rows(np.asarray(f))


def contact_phases(traj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples where the pen is felt, in sustained contact, or at a contact event.

    Returns ``(felt, steady, event)`` boolean arrays over the samples: ``felt``
    = the estimator detected the pen; ``steady`` = felt with the same set of
    felt contacts for three samples running (so the finite difference of
    eq 4.3 spans no contact change); ``event`` = felt but not steady (the
    impacts where eq 4.3 misses q̈, Fig 4.3).
    """
    est, per = traj.estimate, traj.perception
    felt = np.asarray(est["detected"], dtype=bool)
    state = np.asarray(per["contact_upper"]).astype(int) * 2 + np.asarray(per["contact_lower"]).astype(int)
    steady = np.zeros_like(felt)
    steady[2:] = (state[2:] == state[1:-1]) & (state[1:-1] == state[:-2])
    steady &= felt
    return felt, steady, felt & ~steady
