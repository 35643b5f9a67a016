"""Period detection beyond the eye: Poincaré sections and a period classifier.

The study (section 6.3, Figures 6.4-6.6) argues periodicity and period
doubling from parametric plots.  Here the argument is made numerically: the
forced system is sampled once per forcing period T = 2π/ω after transients (a
stroboscopic Poincaré section); a period-p orbit returns to the same point
every p samples.  Noise-free but sampled-data control (the controller runs at
100 Hz, incommensurate with T) blurs exact returns, so returns are judged
against a tolerance relative to the signal's own range.

Pure numpy; no simulation here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = [
    "CATEGORIES",
    "PeriodResult",
    "poincare_times",
    "poincare_section",
    "classify_period",
    "classify_signal",
    "subharmonic_ratio",
]

#: category names, in the order the bifurcation diagram lists them
CATEGORIES = ("period-1", "period-2", "higher", "aperiodic", "lost", "undetermined")


@dataclass
class PeriodResult:
    """Outcome of :func:`classify_period`.

    Attributes
    ----------
    category : str
        One of :data:`CATEGORIES`: ``period-1``, ``period-2``, ``higher``
        (period 3..``max_period``), ``aperiodic`` (no period up to
        ``max_period`` within tolerance), ``lost`` (the pen left the grasp),
        ``undetermined`` (too few samples to tell).
    period : int or None
        The smallest period p (in forcing periods) that returns within tolerance.
    mismatch : list of float
        For p = 1..max_period, the largest return distance max_n |x_{n+p} - x_n|
        relative to the scale (with ``drift``: the largest half second
        difference at lag p); ``mismatch[p-1] <= tol`` means period p fits.
    scale : float
        What distances are measured against (range of the signal).
    n_samples : int
        Poincaré samples used.
    """

    category: str
    period: int | None = None
    mismatch: list = field(default_factory=list)
    scale: float = 0.0
    n_samples: int = 0

    @property
    def label(self) -> str:
        """The category, with the period spelled out for ``higher`` (``period-3``, ...)."""
        if self.category == "higher":
            return f"period-{self.period}"
        return self.category

    def to_dict(self) -> dict:
        """The fields and the :attr:`label` as a plain dict (a sweep row's ``period``)."""
        d = asdict(self)
        d["label"] = self.label
        return d


def poincare_times(omega: float, t_start: float, t_end: float, phase: float = 0.0) -> np.ndarray:
    """Stroboscopic sampling instants t_n = (2π n + phase)/ω in [t_start, t_end].

    Parameters
    ----------
    omega : float
        Forcing frequency ω of q_r = A sin(ω t) [rad/s], > 0.
    t_start, t_end : float
        Window (after transients) [s].
    phase : float
        Phase of the section within the forcing cycle [rad].
    """
    if not omega > 0:
        raise ValueError(f"omega = {omega!r}: the Poincaré section needs a forcing frequency > 0")
    period = 2.0 * math.pi / omega
    n0 = math.ceil((t_start - phase / omega) / period - 1e-9)
    n1 = math.floor((t_end - phase / omega) / period + 1e-9)
    if n1 < n0:
        return np.zeros(0)
    return (np.arange(n0, n1 + 1) * period) + phase / omega


def poincare_section(
    t: np.ndarray, signals: np.ndarray, omega: float, t_start: float, t_end: float | None = None, phase: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """One sample per forcing period of one or more signals, by linear interpolation.

    Parameters
    ----------
    t : (n,) array
        Sample times, increasing [s].
    signals : (n,) or (n, m) array
        The signals (e.g. q, or columns q, q̇/ω).
    omega, t_start, t_end, phase
        See :func:`poincare_times`; ``t_end`` defaults to the last sample time.

    Returns
    -------
    times : (k,) array
    samples : (k,) or (k, m) array
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(signals, dtype=float)
    if t.size == 0:
        return np.zeros(0), x[:0]
    t_end = t[-1] if t_end is None else min(t_end, t[-1])
    ts = poincare_times(omega, max(t_start, t[0]), t_end, phase)
    if x.ndim == 1:
        return ts, np.interp(ts, t, x)
    return ts, np.column_stack([np.interp(ts, t, x[:, j]) for j in range(x.shape[1])])


def classify_period(
    samples: np.ndarray,
    scale: float | None = None,
    tol: float = 0.05,
    max_period: int = 8,
    min_returns: int = 3,
    lost: bool = False,
    drift: bool = False,
) -> PeriodResult:
    """Classify a Poincaré sequence as period-1, period-2, higher, aperiodic, lost.

    A period p fits when every sample returns within ``tol·scale`` after p
    samples, over at least ``min_returns`` returns (so p needs
    ``p + min_returns`` samples).  The smallest fitting p is reported; a
    period-2 orbit is never called period-4.  Vector samples (k, m) use the
    largest component distance, each component scaled by its own range.

    With ``drift``, a period p fits when the samples return after p periods
    up to a slowly varying offset: the test is on the second difference at
    lag p, ``|x_{n+2p} - 2 x_{n+p} + x_n| / 2 <= tol·scale``, which is zero
    for a period-p orbit riding on a linear drift (and small for any drift
    slow against p forcing periods); it needs ``2p + min_returns`` samples.
    The halving keeps the noise of the test equal to that of the plain one
    for independent sample errors (variance 6σ²/4 against 2σ²).

    Parameters
    ----------
    samples : (k,) or (k, m) array
        Poincaré samples after transients (oldest first).
    scale : float or (m,) array, optional
        Distance scale per component; default: the samples' own range
        (max - min), floored at 1e-12.  Pass the continuous signal's range to
        judge returns against the oscillation's size (recommended: a period-1
        orbit has a near-zero sample range).
    tol : float
        Relative return tolerance.
    max_period : int
        Largest period looked for; none fitting up to it = ``aperiodic``.
    min_returns : int
        Returns required to accept a period.
    lost : bool
        The run ended with the pen out of the grasp: category ``lost``.
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    if lost:
        return PeriodResult("lost", n_samples=n)
    if scale is None:
        sc = np.ptp(x, axis=0) if n else np.ones(x.shape[1])
    else:
        sc = np.broadcast_to(np.asarray(scale, dtype=float), (x.shape[1],)).copy()
    sc = np.maximum(sc, 1e-12)
    if n < 1 + min_returns or not np.all(np.isfinite(x)):
        return PeriodResult("undetermined", n_samples=n, scale=float(np.max(sc)))
    z = x / sc
    mismatch = []
    found = None
    for p in range(1, max_period + 1):
        lag = 2 * p if drift else p
        if n - lag < min_returns:
            break
        if drift:
            d = 0.5 * float(np.max(np.abs(z[2 * p :] - 2.0 * z[p:-p] + z[: -2 * p])))
        else:
            d = float(np.max(np.abs(z[p:] - z[:-p])))
        mismatch.append(d)
        if found is None and d <= tol:
            found = p
    if found is None:
        # too short to have tried every period up to max_period: cannot call it aperiodic
        cat = "aperiodic" if len(mismatch) == max_period else "undetermined"
        return PeriodResult(cat, None, mismatch, float(np.max(sc)), n)
    cat = {1: "period-1", 2: "period-2"}.get(found, "higher")
    return PeriodResult(cat, found, mismatch, float(np.max(sc)), n)


def classify_signal(
    t: np.ndarray,
    q: np.ndarray,
    omega: float,
    t_start: float,
    t_end: float | None = None,
    lost: bool = False,
    tol: float = 0.05,
    max_period: int = 8,
    rate: np.ndarray | None = None,
    drift: bool = False,
) -> tuple[PeriodResult, np.ndarray, np.ndarray]:
    """Poincaré-section a continuous signal and classify it.

    Distances are relative to the continuous signal's range over the window
    (so a period-1 orbit, whose section is one point, is judged against the
    size of its oscillation, not against its own tiny scatter).  When
    ``rate`` (e.g. q̇) is given, the section is two-dimensional (q, q̇): two
    branches that cross in q but not in q̇ stay apart.  ``drift`` selects the
    drift-tolerant test of :func:`classify_period`.

    Returns
    -------
    result : PeriodResult
    times : (k,) array
        Section instants.
    samples : (k,) or (k, 2) array
        Section samples (q, or q and q̇).
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    t_end_ = t[-1] if (t_end is None and t.size) else (t_end if t_end is not None else 0.0)
    win = (t >= t_start) & (t <= t_end_)
    if rate is None:
        sig = q
        scale = np.ptp(q[win]) if win.any() else 1.0
    else:
        sig = np.column_stack([q, np.asarray(rate, dtype=float)])
        scale = np.ptp(sig[win], axis=0) if win.any() else np.ones(2)
    times, samples = poincare_section(t, sig, omega, t_start, t_end_)
    res = classify_period(samples, scale=scale, tol=tol, max_period=max_period, lost=lost, drift=drift)
    return res, times, samples


def subharmonic_ratio(t: np.ndarray, q: np.ndarray, omega: float, t_start: float) -> dict:
    """The spectral period-doubling measure: the amplitude of q at ω/2 against ω.

    The window is the longest stretch ending at the last sample that holds a
    whole, even number of forcing periods after ``t_start`` (so that ω/2 and
    ω are both exact harmonics of it and do not leak into each other); q's
    mean and linear trend over the window are removed first (a slow drift of
    the pen's mean angle is not a subharmonic).  The amplitude at ν is
    ``(2/T_w) |∫ q(t) e^{-iνt} dt|`` (trapezoid rule on the samples).

    Returns
    -------
    dict
        ``ratio`` = a(ω/2) / a(ω) (NaN when the window is shorter than two
        periods or a(ω) is 0), ``amp_half`` and ``amp_forcing`` [rad], and
        ``periods``: how many forcing periods the window holds.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    nan = {"ratio": math.nan, "amp_half": math.nan, "amp_forcing": math.nan, "periods": 0}
    if not omega > 0 or t.size < 8:
        return nan
    period = 2.0 * math.pi / omega
    t_end = float(t[-1])
    n_per = 2 * int(math.floor((t_end - max(t_start, float(t[0]))) / (2.0 * period) + 1e-9))
    if n_per < 2:
        return nan
    win = t >= t_end - n_per * period - 1e-12
    tw, qw = t[win], q[win]
    if tw.size < 8 or not np.all(np.isfinite(qw)):
        return nan
    qw = qw - np.polyval(np.polyfit(tw - tw[0], qw, 1), tw - tw[0])
    span = float(tw[-1] - tw[0])

    def amp(nu: float) -> float:
        return float(2.0 / span * abs(np.trapezoid(qw * np.exp(-1j * nu * tw), tw)))

    a_half, a_forcing = amp(0.5 * omega), amp(omega)
    ratio = a_half / a_forcing if a_forcing > 0 else math.nan
    return {"ratio": ratio, "amp_half": a_half, "amp_forcing": a_forcing, "periods": n_per}
