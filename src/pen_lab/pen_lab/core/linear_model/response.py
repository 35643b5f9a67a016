"""Responses and sweeps of the linear loop: the reference response, ω sensitivity, critical slip speed.

The steady-state sampled response of the angle loop to a sinusoidal
reference, poles and delay margins along an ω-dependent operating point, and
the describing-function slip-speed amplitude at which the Coulomb-damped
angle loop is marginal.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from pen_lab.core.linear_model.discrete import (
    discrete_closed_loop,
    discrete_poles,
    most_unstable_pair,
    spectral_radius,
)
from pen_lab.core.linear_model.margins import delay_margin
from pen_lab.core.linear_model.operating import eq66_frequency, rolling_stiffness
from pen_lab.core.linear_model.params import DEFAULT_LINEARISATION, Gains, Linearisation, LoopCase, LoopParameters

__all__ = [
    "reference_response",
    "omega_sensitivity",
    "critical_slip_speed",
]


def reference_response(case: LoopCase, omega: float, amplitude: float = 1.0) -> dict[str, complex]:
    """Steady-state linear response of the angle loop to q_r = A sin ωt (sampled).

    Parameters
    ----------
    case : LoopCase
        As :func:`discrete_closed_loop` (the angle block, whatever its loop says).
    omega : float
        Reference frequency [rad/s].
    amplitude : float
        A [rad].

    Returns
    -------
    dict
        Complex amplitudes ``{"q", "theta", "alpha"}`` [rad] (α = q - θ) at the
        sample instants.  Only meaningful when the loop is stable.
    """
    Acl, Bref = discrete_closed_loop(case.replace(loop="angle"), return_reference=True)
    T = case.params.sample_period
    zw = np.exp(1j * omega * T)
    r = amplitude * np.array([1.0, 1j * omega, -(omega**2)])
    X = np.linalg.solve(zw * np.eye(Acl.shape[0]) - Acl, Bref @ r)
    # angle block state order: θ, q, (p_x,) ...
    return {"theta": X[0], "q": X[1], "alpha": X[1] - X[0]}


def omega_sensitivity(
    params: LoopParameters,
    gains: Gains,
    omegas: Sequence[float],
    mean_penetration: Callable[[float], float] | Sequence[float],
    lin_for: Callable[[float], Linearisation] | Linearisation = DEFAULT_LINEARISATION,
    max_samples: int = 30,
) -> list[dict]:
    """Poles, margins and eq 6.6 at each ω when the operating point δ̄ depends on ω.

    Parameters
    ----------
    omegas : sequence of float
        Forcing frequencies [rad/s].
    mean_penetration : callable or sequence
        δ̄(ω) [m] (e.g. the simulated mean penetration), one per ω.
    lin_for : Linearisation or callable ω -> Linearisation
        E.g. a Coulomb slip speed that scales with ω.
    max_samples : int
        Cap of the delay scan.

    Returns
    -------
    list of dict
        Per ω: δ̄, k_c, eq 6.6 ω_r, the most unstable pair of the angle loop
        (frequency, growth) without delay, the delay margins (samples), and
        ``d_growth_d_omega`` the finite-difference slope of that growth rate
        along δ̄(ω) [1/s per rad/s].
    """
    omegas = list(omegas)
    dbar = [mean_penetration(w) for w in omegas] if callable(mean_penetration) else list(mean_penetration)
    rows = []
    for w, d in zip(omegas, dbar):
        lin = lin_for(w) if callable(lin_for) else lin_for
        case = LoopCase(params, gains, lin, d)
        f, gr = most_unstable_pair(case.replace(loop="angle"))
        dm = delay_margin(case, max_samples=max_samples)
        rows.append(
            {
                "omega": w,
                "mean_penetration": d,
                "k_c": rolling_stiffness(params, d),
                "eq66_omega_r": eq66_frequency(params, d),
                "pair_freq": f,
                "pair_growth": gr,
                "margin_grasp": dm["grasp"].samples,
                "margin_angle": dm["angle"].samples,
                "margin_both": dm["both"].samples,
            }
        )
    for i, r in enumerate(rows):
        j0, j1 = max(i - 1, 0), min(i + 1, len(rows) - 1)
        dw = rows[j1]["omega"] - rows[j0]["omega"]
        r["d_growth_d_omega"] = (rows[j1]["pair_growth"] - rows[j0]["pair_growth"]) / dw if dw else 0.0
    return rows


def critical_slip_speed(case: LoopCase, lo: float = 1e-4, hi: float = 10.0) -> float:
    """Slip-speed amplitude V* [m/s] at which the Coulomb-damped angle loop is marginal.

    Describing-function reading: the sliding friction's equivalent damping
    ``4 μ_d F_n / (π V)`` falls as the slip speed V grows, so the angle loop is
    damped enough below V* and not above it; V* is the amplitude of an
    *unstable* limit cycle.  Found by bisection on log V of the spectral radius
    of the angle block.  Returns ``inf`` when stable even at ``hi`` and 0 when
    unstable even at ``lo``.

    Parameters
    ----------
    case : LoopCase
        As :func:`pen_lab.core.linear_model.discrete.discrete_closed_loop`
        (the angle block, whatever its loop says; its lin's friction and slip speed are replaced).
    lo, hi : float
        Bracket of the bisection [m/s].

    Returns
    -------
    float
        V* [m/s]; ``inf`` or 0 outside the bracket.
    """

    def rho(V):
        l2 = dataclasses.replace(case.lin, friction="coulomb", slip_speed=V)
        return spectral_radius(discrete_poles(case.replace(lin=l2, loop="angle")))

    if rho(hi) < 1.0:
        return float("inf")
    if rho(lo) >= 1.0:
        return 0.0
    a, b = math.log(lo), math.log(hi)
    for _ in range(40):
        m = 0.5 * (a + b)
        if rho(math.exp(m)) < 1.0:
            a = m
        else:
            b = m
    return math.exp(0.5 * (a + b))
