"""Continuous linear model of the loop: the open-loop plant, its blocks and the closed-loop poles.

``ẋ = A x + B u``, ``y = C x`` about the held grasp (package docstring: the
states, the two decoupled blocks and the friction choices), the restriction
to the angle or the grasp block, and ``eig(A + B G C)`` without sampling or
delay.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pen_lab.core.linear_model.layout import (
    ANGLE_INPUTS,
    ANGLE_MEAS,
    ANGLE_STATES,
    GRASP_INPUTS,
    GRASP_MEAS,
    GRASP_STATES,
    NQ,
    PX,
    PY,
    RL,
    RU,
    TH,
    Q,
)
from pen_lab.core.linear_model.operating import operating_point, wrist_inertia
from pen_lab.core.linear_model.params import Linearisation, LoopCase

__all__ = [
    "continuous_model",
    "select_block",
    "continuous_poles",
]


def continuous_model(case: LoopCase):
    """Open-loop linear plant ``ẋ = A x + B u``, ``y = C x`` about the held grasp.

    Parameters
    ----------
    case : LoopCase
        Its params, lin, mean_penetration and, of the gains, only δ_r and
        K_p,δ (they fix the operating point); its loop and delays are not used.

    Returns
    -------
    A : ndarray (12, 12)
    B : ndarray (12, 3)
    C : ndarray (6, 12)
    op : OperatingPoint
    """
    p, gains, lin = case.params, case.gains, case.lin
    op = operating_point(p, gains, case.mean_penetration, gravity=lin.gravity)
    g = p.gravity if lin.gravity else 0.0
    k, a = p.contact_stiffness, p.contact_exponent
    mp, mf, ip = p.pen_mass, p.finger_mass, p.pen_inertia
    iw = wrist_inertia(p, op)
    hw = 0.5 * p.pen_width
    fu, fl = op.force_upper, op.force_lower
    kc = op.r_upper * fu + op.r_lower * fl
    kn_u = a * k * op.delta_upper ** (a - 1)
    kn_l = a * k * op.delta_lower ** (a - 1)
    cn_u = cn_l = 0.0
    if lin.normal_damping:
        cn_u = p.inverse_restitution * fu / p.approach_speed
        cn_l = p.inverse_restitution * fl / p.approach_speed
    # tangential: per-contact damper c_t or spring k_t
    ct_u = ct_l = kt = 0.0
    if lin.friction == "coulomb":
        ct_u = 4 * p.mu_dynamic * fu / (math.pi * lin.slip_speed)
        ct_l = 4 * p.mu_dynamic * fl / (math.pi * lin.slip_speed)
    elif lin.friction == "stick":
        kt = p.stick_stiffness
    k_rot = kc + hw * hw * 2 * kt  # pen-wrist rotational stiffness
    c_rot = hw * hw * (ct_u + ct_l) + lin.extra_rotational_damping
    c0 = 0.5 * (op.r_upper - op.r_lower)

    n = 2 * NQ
    A = np.zeros((n, n))
    A[:NQ, NQ:] = np.eye(NQ)
    v = NQ
    # wrist: I_w θ̈ = T + k_rot (q - θ) + c_rot (q̇ - θ̇) + 2 m_f g c0 θ
    A[v + TH, TH] = (-k_rot + 2 * mf * g * c0) / iw
    A[v + TH, Q] = k_rot / iw
    A[v + TH, v + TH] = -c_rot / iw
    A[v + TH, v + Q] = c_rot / iw
    # pen rotation: I_p q̈ = -k_rot (q - θ) - c_rot (q̇ - θ̇) - p_y m_p g q - m_p g p_x
    A[v + Q, Q] = (-k_rot - op.pen_y * mp * g) / ip
    A[v + Q, TH] = k_rot / ip
    A[v + Q, v + Q] = -c_rot / ip
    A[v + Q, v + TH] = c_rot / ip
    A[v + Q, PX] = -mp * g / ip
    # pen axial: m_p p̈_x = -m_p g q - (c_t + c_t') ṗ_x - 2 k_t p_x
    A[v + PX, Q] = -g
    A[v + PX, v + PX] = -(ct_u + ct_l) / mp
    A[v + PX, PX] = -2 * kt / mp
    if not lin.axial:
        # p_x held: no slide, no gravity torque from an off-centre pen
        A[v + Q, PX] = 0.0
        A[v + PX, :] = 0.0
    # radial: dδ_u = -r + p_y, dδ_l = -r' - p_y ; normal force perturbations
    # F_u = kn_u dδ_u + cn_u dδ̇_u (on the finger outward, on the pen downward)
    du = np.zeros(n)
    du[RU] = -1
    du[PY] = 1
    dl = np.zeros(n)
    dl[RL] = -1
    dl[PY] = -1
    Fu = kn_u * du + cn_u * np.roll(du, NQ)
    Fl = kn_l * dl + cn_l * np.roll(dl, NQ)
    A[v + PY] += (-Fu + Fl) / mp
    kpf, kdf, kvf = p.servo_stiffness, p.servo_center_damping, p.servo_finger_damping
    cen = np.zeros(n)
    cen[RU] = 0.5
    cen[RL] = -0.5
    cen_rate = np.roll(cen, NQ)
    A[v + RU] += (Fu - kpf * cen - kdf * cen_rate) / mf
    A[v + RU, v + RU] += -kvf / mf
    A[v + RL] += (Fl + kpf * cen + kdf * cen_rate) / mf
    A[v + RL, v + RL] += -kvf / mf
    B = np.zeros((n, 3))
    B[v + TH, 0] = 1 / iw
    B[v + RU, 1] = 1 / mf
    B[v + RL, 2] = 1 / mf
    C = np.zeros((6, n))
    C[0, Q] = 1
    C[1, v + Q] = 1
    C[2, TH] = 1
    C[3, v + TH] = 1
    C[4, RU] = C[4, RL] = -0.5
    C[5, v + RU] = C[5, v + RL] = -0.5
    return A, B, C, op


def select_block(A, B, C, G, loop: str, lin: Linearisation):
    """Restrict (A, B, C, G) to one block; without ``lin.axial`` the p_x states are dropped.

    Parameters
    ----------
    A, B, C : ndarray
        The plant of :func:`continuous_model`.
    G : ndarray, shape (3, 6)
        Feedback matrix (:meth:`Gains.feedback`).
    loop : {"both", "angle", "grasp"}
        Which block to keep ("both": every state but the dropped p_x).
    lin : Linearisation
        Its ``axial`` decides whether p_x and ṗ_x stay.

    Returns
    -------
    A, B, C, G : ndarray
        The restricted matrices.

    Raises
    ------
    ValueError
        On an unknown ``loop``, or when the plant or the gains couple the blocks.
    """
    drop = () if lin.axial else (PX, PX + NQ)
    if loop == "both":
        keep = [i for i in range(A.shape[0]) if i not in drop]
        return A[np.ix_(keep, keep)], B[keep], C[:, keep], G
    xs: Sequence[int]
    ys: Sequence[int]
    us: Sequence[int]
    if loop == "angle":
        xs, ys, us = ANGLE_STATES, ANGLE_MEAS, ANGLE_INPUTS
    elif loop == "grasp":
        xs, ys, us = GRASP_STATES, GRASP_MEAS, GRASP_INPUTS
    else:
        raise ValueError(f"loop must be 'both', 'angle' or 'grasp', not {loop!r}")
    other = [i for i in range(A.shape[0]) if i not in xs]
    if np.abs(A[np.ix_(xs, other)]).max() > 0 or np.abs(A[np.ix_(other, xs)]).max() > 0:
        raise ValueError("the angle and grasp blocks are coupled: sub-loop analysis does not apply")
    if np.abs(G[np.ix_(us, [j for j in range(G.shape[1]) if j not in ys])]).max() > 0:
        raise ValueError("the gains couple the angle and grasp loops: use loop='both'")
    xs = [i for i in xs if i not in drop]
    return (A[np.ix_(xs, xs)], B[np.ix_(xs, us)], C[np.ix_(ys, xs)], G[np.ix_(us, ys)])


def continuous_poles(case: LoopCase) -> np.ndarray:
    """Poles of the continuous closed loop without sampling or delay, ``eig(A + B G C)``.

    Parameters
    ----------
    case : LoopCase
        As :func:`continuous_model`; its loop restricts to one block (its delays are not used).

    Returns
    -------
    ndarray of complex
        Poles s [1/s].
    """
    A, B, C, _ = continuous_model(case)
    A, B, C, G = select_block(A, B, C, case.gains.feedback(), case.loop, case.lin)
    return np.linalg.eigvals(A + B @ G @ C)
