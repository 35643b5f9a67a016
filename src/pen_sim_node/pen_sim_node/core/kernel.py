"""Numba kernel of the plant: pen, wrist and two fingers, study section 2.

Plain arrays in, plain arrays out, so that one compiled loop advances many
physics steps without returning to Python.  :mod:`pen_sim_node.core.plant` wraps it.

Layout of the arrays (indices below are the only place they are defined):

* ``y``  state, float64[12]: pen x, y, q, ẋ, ẏ, q̇; wrist θ, fingers r, r', θ̇, ṙ, ṙ'.
* ``cm`` contact memory, float64[2, 4]: active, sticking, s_x, δ̇₋ per finger.
* ``co`` contact outputs of the last step, float64[2, NCO] (see ``CO_*``).
* ``aux`` float64[NAUX]: time of the last contact, q̈ of the last step, applied
  efforts (wrist torque, upper and lower finger force, servo included).
* ``P`` parameters, float64[NP] (see ``P_*``; filled by ``plant.pack_params``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# --- state and the recorded rows: the layout module (numba-free) is their one definition ---
from pen_sim_node.core.layout import (  # noqa: E402,F401
    NREC,
    NSTATE,
    REC,
    REC_COLUMNS,
    RL,
    RU,
    STATE_NAMES,
    TH,
    VQ,
    VRL,
    VRU,
    VTH,
    VX,
    VY,
    Q,
    X,
    Y,
)

# --- contact memory ---
CM_ACTIVE, CM_STICK, CM_SPRING, CM_APPROACH = range(4)
NCM = 4
# --- contact outputs ---
(
    CO_ACTIVE,
    CO_STICK,
    CO_FN,
    CO_FT,
    CO_DELTA,
    CO_DELTA_RATE,
    CO_SLIP,
    CO_SPRING,
    CO_S,
    CO_ALPHA,
    CO_ALPHA_RATE,
    CO_FX,
    CO_FY,
) = range(13)
NCO = 13
# --- aux ---
AUX_T_LAST_CONTACT, AUX_QACC, AUX_TORQUE, AUX_FU, AUX_FL = range(5)
NAUX = 5
# --- parameters ---
(
    P_DT,
    P_G,
    P_PEN_L,
    P_PEN_W,
    P_PEN_M,
    P_PEN_I,
    P_FIN_M,
    P_FIN_I,
    P_TIP_R,
    P_BASE_I,
    P_K,
    P_A,
    P_EPS,
    P_BETA,
    P_VFLOOR,
    P_FRICTION,
    P_MUS,
    P_MUD,
    P_KS,
    P_ETA,
    P_GAMMA,
    P_EXPMAX,
    P_VLIM,
    P_LOCKED,
    P_KPF,
    P_KDF,
    P_KVF,
    P_RREF,
) = range(28)
NP = 28
STATUS_OK, STATUS_NONFINITE = 0, 1


@njit(cache=True)
def normal_stiffness(delta_rate, approach, k, eps, beta):
    """K(δ̇) of eq 2.2 (Hunt-Crossley type); ``approach`` is δ̇₋ > 0."""
    if delta_rate >= -eps * approach:
        return k * (1.0 + beta * delta_rate / approach)
    one = 1.0 - beta * eps
    return k * one * math.exp(beta / one * (delta_rate + eps * approach) / approach)


@njit(cache=True)
def _contact(i, cx, cy, cvx, cvy, y, cm, co, P, t):
    """One fingertip (centre cx, cy; velocity cvx, cvy) against the pen.

    Returns the force on the pen (fx, fy) and its torque about the pen's centre.
    Updates the contact memory and writes the outputs.
    """
    dt = P[P_DT]
    cq, sq = math.cos(y[Q]), math.sin(y[Q])
    ux, uy, nx, ny = cq, sq, -sq, cq
    dx, dy = cx - y[X], cy - y[Y]
    s = dx * ux + dy * uy
    h = dx * nx + dy * ny
    sigma = 1.0 if h >= 0.0 else -1.0
    half_w = 0.5 * P[P_PEN_W]
    delta = P[P_TIP_R] + half_w - abs(h)
    # dh/dt = (c' - p')·n + (c - p)·n',  n' = -q' u
    hdot = (cvx - y[VX]) * nx + (cvy - y[VY]) * ny - y[VQ] * s
    delta_rate = -sigma * hdot
    alpha = y[Q] - y[TH]
    alpha = math.atan2(math.sin(alpha), math.cos(alpha))
    co[i, CO_DELTA] = delta
    co[i, CO_DELTA_RATE] = delta_rate
    co[i, CO_S] = s
    co[i, CO_ALPHA] = alpha
    co[i, CO_ALPHA_RATE] = y[VQ] - y[VTH]
    if delta < 0.0 or abs(s) > 0.5 * P[P_PEN_L]:
        # apart, or the contact point has passed the end of the pen: event over
        cm[i, CM_ACTIVE] = 0.0
        cm[i, CM_STICK] = 0.0
        cm[i, CM_SPRING] = 0.0
        co[i, CO_ACTIVE] = 0.0
        co[i, CO_STICK] = 0.0
        co[i, CO_FN] = 0.0
        co[i, CO_FT] = 0.0
        co[i, CO_SLIP] = 0.0
        co[i, CO_SPRING] = 0.0
        co[i, CO_FX] = 0.0
        co[i, CO_FY] = 0.0
        return 0.0, 0.0, 0.0
    if cm[i, CM_ACTIVE] == 0.0:
        # a new contact event: remember the approach speed (eq 2.2), start sliding (Fig 2.3)
        cm[i, CM_ACTIVE] = 1.0
        cm[i, CM_STICK] = 0.0
        cm[i, CM_SPRING] = 0.0
        cm[i, CM_APPROACH] = max(delta_rate, P[P_VFLOOR])
        co[i, CO_FT] = 0.0
    kk = normal_stiffness(delta_rate, cm[i, CM_APPROACH], P[P_K], P[P_EPS], P[P_BETA])
    a = P[P_A]
    # δ^a; a = 1.5 (the default) without the general power function
    fn = kk * (delta * math.sqrt(delta) if a == 1.5 else delta**a)
    # tangential slip velocity of the pen's contact point relative to the finger's
    vx_rel = (y[VX] - cvx) * ux + (y[VY] - cvy) * uy - y[VQ] * sigma * half_w - y[VTH] * sigma * P[P_TIP_R]
    ft = 0.0
    if P[P_FRICTION] != 0.0:
        if cm[i, CM_STICK] == 0.0 and abs(vx_rel) < P[P_VLIM]:
            # sliding -> adhesion; eq 2.6 with the sign that makes the force continuous
            cm[i, CM_STICK] = 1.0
            cm[i, CM_SPRING] = -co[i, CO_FT] / P[P_KS]
        if cm[i, CM_STICK] != 0.0:
            sx = cm[i, CM_SPRING]
            e = P[P_ETA] * math.tanh(P[P_GAMMA] * sx) * vx_rel
            emax = P[P_EXPMAX]
            if e > emax:
                e = emax
            elif e < -emax:
                e = -emax
            ft = -P[P_KS] * sx * math.exp(e)  # eq 2.3
            if abs(ft) > P[P_MUS] * fn:
                # adhesion -> sliding (Coulomb limit); direction of the slip, or of
                # the spring when the slip speed is still zero
                cm[i, CM_STICK] = 0.0
                cm[i, CM_SPRING] = 0.0
                if vx_rel > 0.0:
                    ft = -P[P_MUD] * fn
                elif vx_rel < 0.0:
                    ft = P[P_MUD] * fn
                else:
                    ft = math.copysign(P[P_MUD] * fn, ft)
            else:
                cm[i, CM_SPRING] = sx + vx_rel * dt  # eq 2.4
        else:
            if vx_rel > 0.0:
                ft = -P[P_MUD] * fn  # eq 2.5
            else:
                ft = P[P_MUD] * fn
    # force on the pen: normal pushes it away from the finger, friction along u
    fx = -sigma * fn * nx + ft * ux
    fy = -sigma * fn * ny + ft * uy
    torque = -sigma * s * fn - sigma * half_w * ft
    cth, sth = math.cos(y[TH]), math.sin(y[TH])
    co[i, CO_ACTIVE] = 1.0
    co[i, CO_STICK] = cm[i, CM_STICK]
    co[i, CO_FN] = fn
    co[i, CO_FT] = ft
    co[i, CO_SLIP] = vx_rel
    co[i, CO_SPRING] = cm[i, CM_SPRING]
    # reaction on the finger, in the hand frame 2
    co[i, CO_FX] = -(fx * cth + fy * sth)
    co[i, CO_FY] = -(-fx * sth + fy * cth)
    return fx, fy, torque


@njit(cache=True)
def advance(y, cm, co, aux, P, cmd, t0, n_steps, rec, rec_every, rec_row):
    """Advance ``n_steps`` physics steps of size ``P[P_DT]`` from time ``t0``.

    ``cmd`` = (wrist torque, upper finger force, lower finger force), held.
    Semi-implicit (symplectic) Euler.  Writes a row of ``rec`` every
    ``rec_every`` steps starting at row ``rec_row`` (no recording when
    ``rec_every`` <= 0).  Returns (status, steps done, next rec row).
    """
    dt = P[P_DT]
    g = P[P_G]
    mp, ip = P[P_PEN_M], P[P_PEN_I]
    mf, i_f, ib = P[P_FIN_M], P[P_FIN_I], P[P_BASE_I]
    tip = P[P_TIP_R]
    locked = P[P_LOCKED] != 0.0
    row = rec_row
    for k in range(n_steps):
        t = t0 + k * dt
        cth, sth = math.cos(y[TH]), math.sin(y[TH])
        e1x, e1y = cth, sth  # x2
        e2x, e2y = -sth, cth  # y2
        # fingertip centres and velocities: c = +r e2 (upper), -r' e2 (lower); de2/dt = -θ' e1
        cux, cuy = y[RU] * e2x, y[RU] * e2y
        vux = y[VRU] * e2x - y[RU] * y[VTH] * e1x
        vuy = y[VRU] * e2y - y[RU] * y[VTH] * e1y
        clx, cly = -y[RL] * e2x, -y[RL] * e2y
        vlx = -y[VRL] * e2x + y[RL] * y[VTH] * e1x
        vly = -y[VRL] * e2y + y[RL] * y[VTH] * e1y
        fux, fuy, tqu = _contact(0, cux, cuy, vux, vuy, y, cm, co, P, t)
        flx, fly, tql = _contact(1, clx, cly, vlx, vly, y, cm, co, P, t)
        if co[0, CO_ACTIVE] != 0.0 or co[1, CO_ACTIVE] != 0.0:
            aux[AUX_T_LAST_CONTACT] = t
        # pen
        ax = (fux + flx) / mp
        ay = (fuy + fly) / mp - g
        aq = (tqu + tql) / ip
        aux[AUX_QACC] = aq
        if locked:
            ath = 0.0
            aru = 0.0
            arl = 0.0
            aux[AUX_TORQUE] = 0.0
            aux[AUX_FU] = 0.0
            aux[AUX_FL] = 0.0
        else:
            # joint servo of eq 5.1 (hand side, physics rate) + commanded efforts
            centre = 0.5 * (y[RU] - y[RL])
            centre_rate = 0.5 * (y[VRU] - y[VRL])
            f1u = P[P_KPF] * (P[P_RREF] - centre) + P[P_KDF] * (0.0 - centre_rate) - P[P_KVF] * y[VRU]
            f1l = P[P_KPF] * (-P[P_RREF] + centre) + P[P_KDF] * (0.0 + centre_rate) - P[P_KVF] * y[VRL]
            fu = f1u + cmd[1]
            fl = f1l + cmd[2]
            aux[AUX_TORQUE] = cmd[0]
            aux[AUX_FU] = fu
            aux[AUX_FL] = fl
            # contact reactions on the fingers, as generalised forces
            # upper: dc/dr = e2 ; lower: dc/dr' = -e2 ; wrist: torque of the reaction about z0
            qru = -(fux * e2x + fuy * e2y)
            qrl = flx * e2x + fly * e2y
            # application points: on each fingertip's surface, towards the pen
            su = 1.0 if co[0, CO_ACTIVE] != 0.0 else 0.0
            sl = 1.0 if co[1, CO_ACTIVE] != 0.0 else 0.0
            cq, sq = math.cos(y[Q]), math.sin(y[Q])
            nx, ny = -sq, cq
            # sigma of each contact: side of the pen axis the fingertip centre is on
            sgu = 1.0 if ((cux - y[X]) * nx + (cuy - y[Y]) * ny) >= 0.0 else -1.0
            sgl = 1.0 if ((clx - y[X]) * nx + (cly - y[Y]) * ny) >= 0.0 else -1.0
            pux = cux - su * sgu * tip * nx
            puy = cuy - su * sgu * tip * ny
            plx = clx - sl * sgl * tip * nx
            ply = cly - sl * sgl * tip * ny
            qth = (pux * (-fuy) - puy * (-fux)) + (plx * (-fly) - ply * (-flx))
            m_wrist = ib + 2.0 * i_f + mf * (y[RU] * y[RU] + y[RL] * y[RL])
            ath = (
                cmd[0] + qth + mf * g * sth * (y[RU] - y[RL]) - 2.0 * mf * (y[RU] * y[VRU] + y[RL] * y[VRL]) * y[VTH]
            ) / m_wrist
            aru = (fu + qru - mf * g * cth) / mf + y[RU] * y[VTH] * y[VTH]
            arl = (fl + qrl + mf * g * cth) / mf + y[RL] * y[VTH] * y[VTH]
        # semi-implicit Euler
        y[VX] += ax * dt
        y[VY] += ay * dt
        y[VQ] += aq * dt
        y[VTH] += ath * dt
        y[VRU] += aru * dt
        y[VRL] += arl * dt
        y[X] += y[VX] * dt
        y[Y] += y[VY] * dt
        y[Q] += y[VQ] * dt
        y[TH] += y[VTH] * dt
        y[RU] += y[VRU] * dt
        y[RL] += y[VRL] * dt
        for j in range(NSTATE):
            if not math.isfinite(y[j]):
                return STATUS_NONFINITE, k, row
        if rec_every > 0 and (k + 1) % rec_every == 0 and row < rec.shape[0]:
            rec[row, 0] = t + dt
            for j in range(NSTATE):
                rec[row, 1 + j] = y[j]
            for i in range(2):
                b = 1 + NSTATE + 5 * i
                rec[row, b] = co[i, CO_ACTIVE]
                rec[row, b + 1] = co[i, CO_STICK]
                rec[row, b + 2] = co[i, CO_FN]
                rec[row, b + 3] = co[i, CO_FT]
                rec[row, b + 4] = co[i, CO_DELTA]
            row += 1
    return STATUS_OK, n_steps, row


def new_arrays():
    """Fresh zeroed (y, cm, co, aux) arrays."""
    return (np.zeros(NSTATE), np.zeros((2, NCM)), np.zeros((2, NCO)), np.zeros(NAUX))
