"""The linearised resonance of study section 6.1, eq 6.6.

    ω_r = sqrt( 2 K (d + w/2 - δ) δ^a / I_z,p )                      (6.6)

with K the contact stiffness k of eq 2.2 (2e5), d the fingertip radius
(8.89 mm), w the pen's width (8 mm), a the contact exponent (1.5), I_z,p the
pen's inertia (Table 1) and δ the mean penetration.  The study evaluates it for
δ between 6e-5 and 8e-5 m and finds 18.3-22.7 rad/s; here δ is the simulated
mean penetration at each forcing frequency, set beside the simulated peak of
q_max.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["STUDY_DELTA_BAND", "resonant_frequency", "resonant_frequency_cfg", "study_band", "peak", "self_consistent"]

#: the study's penetration band [m] (section 6.1; it quotes 18.3-22.7 rad/s for it, see :func:`study_band`)
STUDY_DELTA_BAND = (6e-5, 8e-5)


def resonant_frequency(
    delta, stiffness: float, tip_radius: float, pen_width: float, exponent: float, pen_inertia: float
):
    """ω_r of eq 6.6 [rad/s] for penetration ``delta`` [m] (scalar or array).

    NaN where δ is not positive or not finite (no contact, no restoring torque).
    """
    d = np.asarray(delta, dtype=float)
    arm = tip_radius + 0.5 * pen_width - d
    with np.errstate(invalid="ignore"):
        val = 2.0 * stiffness * arm * np.where(d > 0, d, np.nan) ** exponent / pen_inertia
        out = np.sqrt(np.where(val > 0, val, np.nan))
    return float(out) if out.ndim == 0 else out


def resonant_frequency_cfg(cfg, delta):
    """eq 6.6 with the geometry and contact law of a :class:`~pen_common.core.params.Config`."""
    world, contact = cfg.world, cfg.sim.contact
    return resonant_frequency(
        delta, contact.stiffness, world.finger.tip_radius, world.pen.width, contact.exponent, world.pen.inertia
    )


def study_band(cfg=None) -> tuple[float, float]:
    """eq 6.6 at the study's δ band, with the study's values (or ``cfg``'s)."""
    if cfg is None:
        f = [resonant_frequency(d, 2e5, 8.89e-3, 8e-3, 1.5, 7.0999e-6) for d in STUDY_DELTA_BAND]
    else:
        f = [resonant_frequency_cfg(cfg, d) for d in STUDY_DELTA_BAND]
    return float(f[0]), float(f[1])


def peak(omegas, values, held=None) -> tuple[float, float]:
    """(ω, value) of the largest value, among held points if ``held`` is given.

    NaN, NaN when there is none.
    """
    w = np.asarray(omegas, dtype=float)
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    if held is not None:
        ok &= np.asarray(held, dtype=bool)
    if not ok.any():
        return math.nan, math.nan
    i = int(np.argmax(np.where(ok, v, -np.inf)))
    return float(w[i]), float(v[i])


def self_consistent(omegas, omega_r) -> list[float]:
    """Forcing frequencies where the curve ω_r(δ̄(ω)) crosses ω_r = ω
    (linear interpolation between grid points)."""
    w = np.asarray(omegas, dtype=float)
    r = np.asarray(omega_r, dtype=float)
    out = []
    diff = r - w
    for i in range(len(w) - 1):
        a, b = diff[i], diff[i + 1]
        if not (np.isfinite(a) and np.isfinite(b)):
            continue
        if a == 0:
            out.append(float(w[i]))
        elif a * b < 0:
            out.append(float(w[i] + (w[i + 1] - w[i]) * a / (a - b)))
    return out
