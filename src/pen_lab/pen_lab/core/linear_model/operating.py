"""Operating point of the linear loop model: the held grasp and its rolling stiffness.

The static grasp of a horizontal pen (eqs 2.1, 5.1 and 5.3 in balance), the
contacts' rotational stiffness ``k_c`` and eq 6.6's frequency, the wrist
inertia about the grasp, and the characteristic polynomial of the ideal angle
loop (study sections 5 and 6.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pen_lab.core.linear_model.params import Gains, LoopParameters

__all__ = [
    "OperatingPoint",
    "operating_point",
    "rolling_stiffness",
    "eq66_frequency",
    "wrist_inertia",
    "ideal_characteristic_polynomial",
]


@dataclass(frozen=True)
class OperatingPoint:
    """The held grasp: penetrations [m], finger positions [m], pen sag [m], forces [N]."""

    delta_upper: float
    delta_lower: float
    r_upper: float
    r_lower: float
    pen_y: float
    force_upper: float
    force_lower: float

    @property
    def mean_penetration(self) -> float:
        return 0.5 * (self.delta_upper + self.delta_lower)


def operating_point(
    params: LoopParameters, gains: Gains, mean_penetration: float | None = None, gravity: bool = True
) -> OperatingPoint:
    """Static grasp of a horizontal pen, eqs 2.1, 5.1 and 5.3 in balance.

    Parameters
    ----------
    params : LoopParameters
    gains : Gains
    mean_penetration : float, optional
        Impose δ̄ [m] instead of solving ``k δ^a = K_p,δ (δ_r - δ)`` for it.
    gravity : bool
        Split δ̄ so that ``F_n' - F_n = m_p g``; else both equal δ̄.

    Returns
    -------
    OperatingPoint
    """
    p = params
    wp = p.pen_mass * p.gravity if gravity else 0.0

    def split(dbar):
        # F_l - F_u = m_p g with (δ_u + δ_l)/2 = dbar
        if wp == 0.0:
            return dbar, dbar

        def f(e):
            return p.normal_force(dbar + e) - p.normal_force(dbar - e) - wp

        e = brentq(f, 0.0, dbar * (1 - 1e-12), xtol=1e-20, rtol=1e-14) if f(dbar * (1 - 1e-12)) > 0 else dbar
        return dbar - e, dbar + e

    if mean_penetration is None:

        def h(dbar):
            du, dl = split(dbar)
            return p.normal_force(du) + p.normal_force(dl) - 2.0 * gains.grasp_gain * (gains.penetration_ref - dbar)

        mean_penetration = brentq(h, 1e-12, gains.penetration_ref, xtol=1e-20, rtol=1e-14)
    du, dl = split(mean_penetration)
    c0 = -(p.pen_mass + 2 * p.finger_mass) * p.gravity / (2 * p.servo_stiffness) if gravity else 0.0
    # δ_u = reach - (r_u - p_y), δ_l = reach - (r_l + p_y), r_u - r_l = 2 c0
    py = c0 + 0.5 * (du - dl)
    ru = p.reach - du + py
    rl = p.reach - dl - py
    return OperatingPoint(du, dl, ru, rl, py, p.normal_force(du), p.normal_force(dl))


def rolling_stiffness(params: LoopParameters, delta: float) -> float:
    """k_c = 2 k δ^a (d + w/2 - δ) [N m/rad]: the contacts' restoring torque per rad of α (eq 6.6's numerator).

    Parameters
    ----------
    params : LoopParameters
    delta : float
        Penetration δ [m] of each contact.

    Returns
    -------
    float
        k_c [N m/rad].
    """
    return 2.0 * params.normal_force(delta) * (params.reach - delta)


def eq66_frequency(params: LoopParameters, delta: float) -> float:
    """ω_r of eq 6.6 [rad/s]: the pen on a wrist held still, sqrt(k_c / I_p).

    Parameters
    ----------
    params : LoopParameters
    delta : float
        Penetration δ [m] of each contact.

    Returns
    -------
    float
        ω_r [rad/s].
    """
    return math.sqrt(rolling_stiffness(params, delta) / params.pen_inertia)


def wrist_inertia(p: LoopParameters, op: OperatingPoint) -> float:
    """I_w = I_b + 2 I_f + m_f (r² + r'²) [kg m²]: the wrist with its two fingers at the operating point.

    Parameters
    ----------
    p : LoopParameters
    op : OperatingPoint
        Gives the finger positions r, r'.

    Returns
    -------
    float
        I_w [kg m²].
    """
    return p.base_inertia + 2 * p.finger_inertia + p.finger_mass * (op.r_upper**2 + op.r_lower**2)


def ideal_characteristic_polynomial(params: LoopParameters, gains: Gains, delta: float | None = None) -> np.ndarray:
    """Coefficients (highest power first) of the ideal angle loop, continuous, no delay.

    ``I_w I_p s⁴ + 0 s³ + (I_w + I_p) k_c s² + D_T k_c s + K_T k_c``, with
    k_c from :func:`rolling_stiffness` at δ (default: the gravity-free
    operating point).  Wrist damping D_θ, if set, adds ``D_θ (I_p s³ + k_c s)``.

    Parameters
    ----------
    params : LoopParameters
    gains : Gains
    delta : float, optional
        Mean penetration δ [m]; default the gravity-free operating point's.

    Returns
    -------
    ndarray, shape (5,)
        Polynomial coefficients, highest power first.
    """
    if delta is None:
        delta = operating_point(params, gains, gravity=False).mean_penetration
    op = operating_point(params, gains, mean_penetration=delta, gravity=False)
    kc = rolling_stiffness(params, delta)
    iw, ip = wrist_inertia(params, op), params.pen_inertia
    dth = gains.wrist_damping
    kth = gains.wrist_stiffness
    return np.array(
        [iw * ip, dth * ip, (iw + ip) * kc + kth * ip, (gains.damping + dth) * kc, (gains.stiffness + kth) * kc]
    )
