"""Delay margins and crossovers of the sampled linear loop.

Whole-sample delay margins of the grasp loop, the angle loop and both (the
first total delay at which the spectral radius reaches 1), and the
frequency-domain view of one loop: its unit-gain crossovers with their phase
margins, and the continuous-valued delay margin ``min PM / ω_c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pen_lab.core.linear_model.continuous import continuous_model, select_block
from pen_lab.core.linear_model.discrete import discrete_poles, spectral_radius, zoh
from pen_lab.core.linear_model.params import LoopCase

__all__ = [
    "DelayMargin",
    "delay_margin",
    "loop_crossovers",
    "loop_delay_margin_seconds",
]


@dataclass(frozen=True)
class DelayMargin:
    """Largest total delay (n_in + n_out, whole samples) with every shorter one also stable.

    ``samples`` is -1 when the loop is unstable without delay; ``seconds`` =
    samples × T_s (negative likewise); ``first_unstable`` the first unstable
    total delay (None when none up to the scan's cap); ``radius`` the spectral
    radius at each scanned delay.
    """

    samples: int
    seconds: float
    first_unstable: int | None
    radius: tuple = field(default=())


def _split(n: int, split: str) -> tuple[int, int]:
    if split == "half":
        return n // 2, n - n // 2
    if split == "in":
        return n, 0
    if split == "out":
        return 0, n
    raise ValueError("split must be 'half', 'in' or 'out'")


def delay_margin(
    case: LoopCase,
    max_samples: int = 40,
    split: str = "half",
    tol: float = 1e-9,
) -> dict[str, DelayMargin]:
    """Linear delay margins of the grasp loop, the angle loop, and both delayed together.

    Parameters
    ----------
    case : LoopCase
        As :func:`continuous_model` (its loop and delays are the scan's own).
    max_samples : int
        Cap of the scan [samples].
    split : {"half", "in", "out"}
        How a total delay n is split (half: n//2 inbound, the rest outbound;
        the poles depend only on the total for a static controller).
    tol : float
        Asymptotically stable when every |z| < 1 - tol.

    Returns
    -------
    dict
        ``{"grasp": DelayMargin, "angle": DelayMargin, "both": DelayMargin}``.
        For "grasp" and "angle" only that loop is delayed and analysed (the two
        blocks are decoupled about the held grasp); "both" delays both loops.
    """
    out = {}
    for loop in ("grasp", "angle", "both"):
        radii = []
        first = None
        for n in range(max_samples + 1):
            din, dout = _split(n, split)
            rho = spectral_radius(discrete_poles(case.replace(delay_in=din, delay_out=dout, loop=loop)))
            radii.append(rho)
            if rho >= 1.0 - tol:
                first = n
                break
        m = (first - 1) if first is not None else max_samples
        out[loop] = DelayMargin(m, m * case.params.sample_period, first, tuple(radii))
    return out


def loop_crossovers(case: LoopCase, n_freq: int = 4000) -> list[tuple[float, float]]:
    """Unit-gain crossovers (ω_c [rad/s], phase margin [rad]) of one sampled loop, no extra delay.

    The loop is broken at the (common) command of that loop:
    ``L(e^{jωT}) = -G C (e^{jωT} I - Φ)^{-1} Γ 1`` with Γ 1 the sum of the loop's
    input columns (both fingers get the same grasp command; the wrist has one),
    the zero-order hold included.  Frequencies up to the Nyquist frequency.

    Parameters
    ----------
    case : LoopCase
        As :func:`pen_lab.core.linear_model.continuous.continuous_model`; its loop,
        {"angle", "grasp"}, the loop to break (its delays are not used).
    n_freq : int
        Number of frequencies of the grid, 1e-3 rad/s to the Nyquist frequency.

    Returns
    -------
    list of tuple of float
        (ω_c [rad/s], phase margin [rad]) at each crossing of |L| = 1, by
        linear interpolation on the grid.
    """
    A, B, C, _ = continuous_model(case)
    a, b, c, g = select_block(A, B, C, case.gains.feedback(), case.loop, case.lin)
    T = case.params.sample_period
    Phi, Gam = zoh(a, b, T)
    gcol = Gam @ np.ones((b.shape[1], 1))
    grow = g[:1] @ c  # every row of a loop's G is the same law
    w = np.linspace(1e-3, math.pi / T, n_freq)
    n = a.shape[0]
    L = np.array([-(grow @ np.linalg.solve(np.exp(1j * wi * T) * np.eye(n) - Phi, gcol))[0, 0] for wi in w])
    mag = np.abs(L)
    out = []
    for i in range(len(w) - 1):
        if (mag[i] - 1) * (mag[i + 1] - 1) < 0:
            f = (1 - mag[i]) / (mag[i + 1] - mag[i])
            wc = w[i] + f * (w[i + 1] - w[i])
            Lc = L[i] + f * (L[i + 1] - L[i])
            pm = (math.pi + np.angle(Lc)) % (2 * math.pi)  # angle of L above -180°
            out.append((float(wc), float(pm)))
    return out


def loop_delay_margin_seconds(case: LoopCase, n_freq: int = 4000) -> float:
    """Continuous-valued delay margin [s] of one loop: ``min_i PM_i / ω_i`` over :func:`loop_crossovers`.

    Treats the extra delay as continuous (between whole samples).  Only
    meaningful when the undelayed sampled loop is stable (then returns the
    margin, ``inf`` without crossover); returns ``nan`` when it is unstable.

    Parameters
    ----------
    case, n_freq
        As :func:`loop_crossovers`.

    Returns
    -------
    float
        The delay margin [s]; ``inf`` without crossover, ``nan`` when unstable.
    """
    if spectral_radius(discrete_poles(case.replace(delay_in=0, delay_out=0))) >= 1.0:
        return float("nan")
    cs = loop_crossovers(case, n_freq)
    return min((pm / wc for wc, pm in cs), default=float("inf"))
