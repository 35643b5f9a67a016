"""Discrete linear model of the loop: zero-order hold at T_s and whole-sample delays.

The plant of :mod:`pen_lab.core.linear_model.continuous` sampled
with a zero-order hold, closed by the static feedback ``u = G y`` through a
sensing delay (``delay_in`` samples, a measurement buffer) and an actuation
delay (``delay_out`` samples, a command buffer); its poles, spectral radius
and most unstable pair.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from pen_lab.core.linear_model.continuous import continuous_model, select_block
from pen_lab.core.linear_model.params import LoopCase

__all__ = [
    "zoh",
    "closed_loop_matrices",
    "discrete_closed_loop",
    "discrete_poles",
    "spectral_radius",
    "most_unstable_pair",
]


def zoh(A, B, T):
    """Zero-order-hold discretisation of ``ẋ = A x + B u`` over one period.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    T : float
        Sample period [s].

    Returns
    -------
    Phi : ndarray, shape (n, n)
        ``exp(A T)``.
    Gam : ndarray, shape (n, m)
        ``∫₀^T exp(A τ) dτ B``.
    """
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * T)
    return E[:n, :n], E[:n, n:]


def closed_loop_matrices(Phi, Gam, C, G, H, nin, nout):
    """Closed-loop sampled system with measurement buffer (nin) and command buffer (nout).

    State z_k = [x_k, y_{k-1}..y_{k-nin}, v_{k-1}..v_{k-nout}], v_k = G y_{k-nin} + H r_k,
    u_k = v_{k-nout}.

    Parameters
    ----------
    Phi, Gam : ndarray
        The sampled plant (:func:`zoh`).
    C : ndarray
        Measurement matrix, y = C x.
    G, H : ndarray
        Feedback and reference gains, v = G y + H r.
    nin, nout : int
        Sensing and actuation delays [samples].

    Returns
    -------
    Acl : ndarray
        z_{k+1} = Acl z_k + Bref r_k.
    Bref : ndarray
        Reference input matrix.
    """
    n, m = Gam.shape
    p = C.shape[0]
    N = n + nin * p + nout * m
    Acl = np.zeros((N, N))
    Bref = np.zeros((N, H.shape[1]))

    def iy(j):  # y_{k-j}, j = 1..nin
        return slice(n + (j - 1) * p, n + j * p)

    def iv(j):  # v_{k-j}
        return slice(n + nin * p + (j - 1) * m, n + nin * p + j * m)

    # v_k as a function of z_k: G y_{k-nin} (y_k = C x_k when nin == 0)
    def v_row():
        R = np.zeros((m, N))
        if nin == 0:
            R[:, :n] = G @ C
        else:
            R[:, iy(nin)] = G
        return R

    vk = v_row()
    # u_k
    if nout == 0:
        U = vk
        Ur = H
    else:
        U = np.zeros((m, N))
        U[:, iv(nout)] = np.eye(m)
        Ur = np.zeros((m, H.shape[1]))
    Acl[:n] = np.hstack([Phi, np.zeros((n, N - n))]) + Gam @ U
    Bref[:n] = Gam @ Ur
    if nin:
        Acl[iy(1), :n] = C
        for j in range(2, nin + 1):
            Acl[iy(j), iy(j - 1)] = np.eye(p)
    if nout:
        Acl[iv(1)] = vk
        Bref[iv(1)] = H
        for j in range(2, nout + 1):
            Acl[iv(j), iv(j - 1)] = np.eye(m)
    return Acl, Bref


def discrete_closed_loop(case: LoopCase, delays: dict | None = None, return_reference: bool = False):
    """Closed-loop matrix of the sampled loop (ZOH at T_s, whole-sample delays).

    Parameters
    ----------
    case : LoopCase
        Its params, gains, lin, mean_penetration as :func:`continuous_model`;
        its delay_in, delay_out [samples]: the controller sees
        ``y_{k - delay_in}`` at sample k and its command acts from sample
        ``k + delay_out`` for one period (the in-process order: perception,
        estimate, command, advance; the reference time is not delayed); its
        loop, {"both", "angle", "grasp"}, the block to build.
    delays : dict, optional
        With loop "both", per-loop ``{"angle": (din, dout), "grasp": (din, dout)}``
        instead of the case's delays, to delay one loop only.
    return_reference : bool
        Also return the reference input matrix (r_k = [q_r, q̇_r, q̈_r]).

    Returns
    -------
    Acl : ndarray
        z_{k+1} = Acl z_k (+ Bref r_k); the first rows are the plant states of
        the selected block.
    Bref : ndarray, only with ``return_reference``
    """
    params, loop, lin = case.params, case.loop, case.lin
    A, B, C, _ = continuous_model(case)
    G, H = case.gains.feedback(), case.gains.reference_gain()
    if loop == "both" and delays:
        return _split_delay_loop(params, A, B, C, G, H, delays, return_reference, lin)
    A, B, C, G = select_block(A, B, C, G, loop, lin)
    if loop == "grasp":
        H = np.zeros((2, 3))
    elif loop == "angle":
        H = H[:1]
    Phi, Gam = zoh(A, B, params.sample_period)
    Acl, Bref = closed_loop_matrices(Phi, Gam, C, G, H, int(case.delay_in), int(case.delay_out))
    return (Acl, Bref) if return_reference else Acl


def _split_delay_loop(params, A, B, C, G, H, delays, return_reference, lin):
    # block-diagonal assembly of the two loops, each with its own delays
    blocks = []
    for name in ("angle", "grasp"):
        din, dout = delays.get(name, (0, 0))
        a, b, c, g = select_block(A, B, C, G, name, lin)
        h = H[:1] if name == "angle" else np.zeros((2, 3))
        Phi, Gam = zoh(a, b, params.sample_period)
        blocks.append(closed_loop_matrices(Phi, Gam, c, g, h, int(din), int(dout)))
    Acl = sla.block_diag(blocks[0][0], blocks[1][0])
    Bref = np.vstack([blocks[0][1], blocks[1][1]])
    return (Acl, Bref) if return_reference else Acl


def discrete_poles(case: LoopCase, as_continuous: bool = False) -> np.ndarray:
    """Eigenvalues of :func:`discrete_closed_loop`.

    Parameters
    ----------
    case : LoopCase
        As :func:`discrete_closed_loop`.
    as_continuous : bool
        Map z to s = ln(z) / T_s (the delay buffers' poles at z = 0 dropped).

    Returns
    -------
    ndarray of complex
        z (or s [1/s]); stable when every |z| < 1.
    """
    z = np.linalg.eigvals(discrete_closed_loop(case))
    if as_continuous:
        z = z[np.abs(z) > 1e-14]
        return np.log(z.astype(complex)) / case.params.sample_period
    return z


def spectral_radius(z: np.ndarray) -> float:
    """max |z|.

    Parameters
    ----------
    z : ndarray
        Discrete poles.

    Returns
    -------
    float
        The largest modulus (0 for no pole).
    """
    return float(np.max(np.abs(z))) if len(z) else 0.0


def most_unstable_pair(case: LoopCase) -> tuple[float, float]:
    """(frequency [rad/s], growth rate [1/s]) of the complex discrete pole of largest |z|, as s = ln z / T_s.

    Real poles are skipped unless there is no complex one.

    Parameters
    ----------
    case : LoopCase
        As :func:`discrete_closed_loop`.

    Returns
    -------
    tuple of float
        (|Im s| [rad/s], Re s [1/s]) of that pole.
    """
    z = discrete_poles(case)
    cz = z[np.abs(z.imag) > 1e-9]
    if len(cz):
        z = cz
    zi = z[np.argmax(np.abs(z))]
    s = np.log(complex(zi)) / case.params.sample_period
    return abs(s.imag), s.real
