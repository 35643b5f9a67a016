"""Numba kernel of the plant: pen, wrist and two fingers, study section 2.

Why this file is over 300 lines: the array layout is defined once here and every jitted function indexes it; the contact model and event location form one compiled loop.

Plain arrays in, plain arrays out, so that one compiled loop advances many
physics steps without returning to Python.  :mod:`pen_sim_node.core.plant` wraps it.

Layout of the arrays (indices below are the only place they are defined):

* ``y``  state, float64[12]: pen x, y, q, ẋ, ẏ, q̇; wrist θ, fingers r, r', θ̇, ṙ, ṙ'.
* ``cm`` contact memory, float64[2, NCM] per finger (see ``CM_*``): active, sticking,
  s_x (eq 2.4), δ̇₋ (eq 2.2), the pen side touched, compressing, δ at the onset of
  the contact event, a count of the contact's mode switches, and of its sliding →
  adhesion switches with, at the last one, eq 2.5's F_t just before and eq 2.3's just after;
  what a sliding contact waits for to stick again (``CM_RESTICK``: 0, |v_x| < v_lim; ±1, v_x
  of that sign, after a break-away below v_lim [A-restick]).
* ``co`` contact outputs at the state's instant, float64[2, NCO] (see ``CO_*``): all of them at
  the end of a call and of each recorded step; between, only those the kernel reads again.
* ``aux`` float64[NAUX]: time of the last contact, q̈ at the state, applied
  efforts (wrist torque, upper and lower finger force, servo included).
* ``P`` parameters, float64[NP] (see ``P_*``; filled by ``plant.pack_params``).

Each step is semi-implicit Euler with the forces of the step's start state: velocities
first, then positions with the updated velocities, and each sticking contact's adhesion
spring s_x with the slip speed of the updated state (eq 2.4; docs/model.md, "Integrator
stability").
With ``P_LOCATE`` on, a mode switch of a contact (begin, end, sliding → adhesion,
adhesion → sliding) found at the end of a step is located inside it: the step is
cut at the instant its guard crosses zero, the new mode starts there and the step
is finished from the event (docs/model.md, "Event location" [A-events]).
"""

from __future__ import annotations

import math
from typing import Any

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
(
    CM_ACTIVE,
    CM_STICK,
    CM_SPRING,
    CM_APPROACH,
    CM_SIDE,
    CM_COMPRESSING,
    CM_ONSET,
    CM_SWITCHES,
    CM_STICKS,
    CM_SLIDE_FORCE,
    CM_STICK_FORCE,
    CM_RESTICK,
) = range(12)
NCM = 12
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
    CO_PX,
    CO_PY,
) = range(15)
NCO = 15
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
    P_END_R,
    P_LOCATE,
    P_MEMORY,
    P_RESTICK,
) = range(32)
NP = 32
#: ``P_MEMORY`` values: δ̇₋ remembered once per contact event (the study's literal reading), or
#: refreshed at each new compression of a closed contact [A-approach-memory]
MEMORY_PER_EVENT, MEMORY_PER_COMPRESSION = 0.0, 1.0
#: ``P_RESTICK`` values: after a break-away below v_lim the contact sticks again at once (Fig 2.3
#: read literally: it chatters at the step's rate), or once its slip has reversed or has risen
#: above v_lim and fallen below it again [A-restick]
RESTICK_AT_ONCE, RESTICK_AFTER_REVERSAL = 0.0, 1.0
STATUS_OK, STATUS_NONFINITE = 0, 1
#: most located events in one physics step; beyond, the step's end state is taken as it is
MAX_EVENTS_PER_STEP = 8
#: an event's instant is located to this fraction of the physics step
EVENT_TOLERANCE = 1e-7
#: rows × columns of ``work``, the kernel's scratch (the step's start state and its copies)
WORK_SHAPE = (4, max(NSTATE, 2 * NCM))

#: compile options of every kernel function.  ``_nrt=False`` compiles without numba's
#: reference-counted runtime: with it, numba increments and decrements (atomically) the
#: count of each array argument at every inlined helper, which cost more than the physics
#: (about 2x per step, ``benchmarks/plant_speed.py``; the results are the same bit for bit).
#: Without the runtime a kernel function may not allocate: its scratch is the ``work``
#: argument.  ``_nrt`` is numba's own (private) option, hence numba is pinned; if a numba
#: release drops it, remove it here: the kernel runs the same, slower.
JIT: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": False}
#: compile options of the functions only compiled code calls: no Python entry point (wrappers)
#: and no cache entry of their own (the cache entry of :func:`advance`, the kernel's entry,
#: holds their machine code); that saves about 1 s of the cold compile's CPU
CALLEE: dict[str, Any] = {**JIT, "cache": False, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
#: compile options of the helpers of the per-step path: numba compiles each once, as a function
#: of its own, and LLVM inlines it into its callers (``forceinline``: LLVM's ``alwaysinline``),
#: so the step runs as fast as with numba's own inlining (``inline="always"``), which copied and
#: typed each helper's IR again at every call site, nested: with it the kernel's cold compile took
#: 23-25 s of CPU, with this 5-8 s (``benchmarks/compile_speed.py``; docs/results.md, "Search
#: speed").  Like ``_nrt``, numba's own options (numba is pinned).
INLINE: dict[str, Any] = {**CALLEE, "forceinline": True}
#: :data:`INLINE` for a helper the tests also call from Python
INLINE_CALLABLE: dict[str, Any] = {**JIT, "forceinline": True}


@njit(**CALLEE)
def normal_stiffness(delta_rate, approach, k, eps, beta):
    """K(δ̇) of eq 2.2 (Hunt-Crossley type); ``approach`` is δ̇₋ > 0."""
    if delta_rate >= -eps * approach:
        return k * (1.0 + beta * delta_rate / approach)
    one = 1.0 - beta * eps
    return k * one * math.exp(beta / one * (delta_rate + eps * approach) / approach)


@njit(**INLINE)
def normal_force(delta, delta_rate, approach, P):
    """F_n = K(δ̇) δ^a of eqs 2.1-2.2 (the magnitude, δ ≥ 0)."""
    kk = normal_stiffness(delta_rate, approach, P[P_K], P[P_EPS], P[P_BETA])
    a = P[P_A]
    # δ^a; a = 1.5 (the default) without the general power function
    return kk * (delta * math.sqrt(delta) if a == 1.5 else delta**a)


@njit(**INLINE)
def adhesion_exponent(spring, slip, P):
    """η tanh(γ s_x) v_x of eq 2.3, bounded by ±``P_EXPMAX`` [A-exp-bound]; and its d/ds_x."""
    if P[P_ETA] == 0.0 and math.isfinite(slip):
        # η = 0 (a search draws it): both are zero, as computed in full (0 · tanh · v_x), without the tanh
        return 0.0, 0.0
    th = math.tanh(P[P_GAMMA] * spring)
    e = P[P_ETA] * th * slip
    emax = P[P_EXPMAX]
    if e > emax:
        return emax, 0.0
    if e < -emax:
        return -emax, 0.0
    return e, P[P_ETA] * P[P_GAMMA] * (1.0 - th * th) * slip


@njit(**INLINE_CALLABLE)
def adhesion_force(spring, slip, P):
    """F_t,s = −K_s s_x exp(η tanh(γ s_x) v_x), eq 2.3."""
    if P[P_ETA] == 0.0 and math.isfinite(slip):
        return -P[P_KS] * spring  # η = 0: the factor exp(0) is 1, so the same value without tanh and exp
    e, _ = adhesion_exponent(spring, slip, P)
    return -P[P_KS] * spring * math.exp(e)


@njit(**JIT)
def stick_extension(force, slip, P):
    """s_x(t₀) of eq 2.6 that makes eq 2.3 give ``force`` at slip speed v_x [A-stick-continuity].

    Solves −K_s s exp(η tanh(γ s) v_x) = F by Newton's method from s = −F/K_s (the
    study's eq 2.6, exact when the exponential factor is 1).  s exp(η tanh(γ s) v) is
    monotonic in s while |η v_x| < 2.2 (|γ s sech²(γ s)| ≤ 0.45), which v_x < v_lim keeps.
    """
    ks = P[P_KS]
    s = -force / ks
    if force == 0.0:
        return 0.0
    for _ in range(30):
        e, de = adhesion_exponent(s, slip, P)
        ex = math.exp(e)
        g = ks * s * ex + force
        dg = ks * ex * (1.0 + s * de)
        if dg <= 0.0:
            break
        step = g / dg
        s -= step
        if abs(step) <= 1e-15 + 1e-13 * abs(s):
            break
    return s


@njit(**INLINE)
def tip_motion(y, lower, cth, sth):
    """Centre (c_x, c_y) and velocity of the upper (``lower`` false) or lower fingertip in frame 0.

    c = +r y2 (upper), −r' y2 (lower) [A-r-prime]; dy2/dt = −θ̇ x2; ``cth``, ``sth`` = cos θ, sin θ.
    """
    if lower:
        return (
            y[RL] * sth,
            -y[RL] * cth,
            y[VRL] * sth + y[RL] * y[VTH] * cth,
            -y[VRL] * cth + y[RL] * y[VTH] * sth,
        )
    return (
        -y[RU] * sth,
        y[RU] * cth,
        -y[VRU] * sth - y[RU] * y[VTH] * cth,
        y[VRU] * cth - y[RU] * y[VTH] * sth,
    )


@njit(**INLINE)
def contact_geometry(cx, cy, cvx, cvy, y, P, cq, sq):
    """The pen's outline against one fingertip circle (centre c, velocity ċ, radius d).

    The outline is the L × w rectangle with its four corners rounded by ρ = ``P_END_R``
    (ρ = 0: flat ends with sharp corners, the study's cylinder; ρ = w/2: hemispherical
    caps) [A-pen-ends]: the set of points within ρ of the core rectangle
    (L − 2ρ) × (w − 2ρ).  With m the unit normal from the nearest core point to c:
    δ = d + ρ − |c − core| (eq 2.1's penetration), δ̇ = m·(v_pen − v_finger) at the
    contact point, v_x the slip along the tangent t (oriented as the pen's axis u on
    both faces, σ = side of the axis the fingertip centre is on).  The contact point
    P_c = c − (d − δ/2) m, in the middle of the overlap, is where both bodies feel the
    normal and the tangential force (Newton's third law at one point) [A-contact-point].

    ``cq``, ``sq`` = cos q, sin q.  Returns (δ, δ̇, v_x, s, σ, m_x, m_y, t_x, t_y, P_c,x, P_c,y).
    """
    dx, dy = cx - y[X], cy - y[Y]
    s = dx * cq + dy * sq
    h = -dx * sq + dy * cq
    sigma = 1.0 if h >= 0.0 else -1.0
    rho = P[P_END_R]
    d = P[P_TIP_R]
    a = 0.5 * P[P_PEN_L] - rho
    b = 0.5 * P[P_PEN_W] - rho
    if -a <= s <= a:
        # facing a side: the normal is the side's (σ n), δ = d + w/2 − |h|
        ms, mh = 0.0, sigma
        delta = d + 0.5 * P[P_PEN_W] - abs(h)
    else:
        es = s - a if s > a else s + a
        eh = h - min(max(h, -b), b)
        dist = math.sqrt(es * es + eh * eh)
        ms, mh = es / dist, eh / dist
        delta = d + rho - dist
    if delta < 0.0:
        # apart: only δ and δ̇ (that of the pen's side face, −σ[(ċ − ṗ)·n − q̇ s]) are reported
        hdot = (cvx - y[VX]) * -sq + (cvy - y[VY]) * cq - y[VQ] * s
        return delta, -sigma * hdot, 0.0, s, sigma, 0.0, 0.0, 0.0, 0.0, cx, cy
    mx = ms * cq - mh * sq
    my = ms * sq + mh * cq
    tx, ty = sigma * my, -sigma * mx
    arm = d - 0.5 * delta
    pcx, pcy = cx - arm * mx, cy - arm * my
    # velocities of the pen's and of the finger's material points at P_c
    vpx = y[VX] - y[VQ] * (pcy - y[Y])
    vpy = y[VY] + y[VQ] * (pcx - y[X])
    vfx = cvx + y[VTH] * arm * my
    vfy = cvy - y[VTH] * arm * mx
    wx, wy = vpx - vfx, vpy - vfy
    return delta, wx * mx + wy * my, wx * tx + wy * ty, s, sigma, mx, my, tx, ty, pcx, pcy


@njit(**INLINE)
def _contact(i, cx, cy, cvx, cvy, y, cm, co, P, cq, sq, cth, sth, h, full):
    """One fingertip (centre cx, cy; velocity cvx, cvy) against the pen, at the state ``y``.

    ``y`` is the state at the end of a (sub)step of length ``h`` (0: no step).  A contact
    that was sticking over it first advances its adhesion spring, s_x += v_x h with the
    slip speed v_x of this state, i.e. of the updated velocities (eq 2.4, semi-implicit
    like the positions: docs/model.md, "Integrator stability").  Then applies the
    contact's mode switches at this state (Fig 2.3), writes the outputs and returns the
    force on the pen (fx, fy) and its torque about the pen's centre.

    ``full`` false writes only the outputs the kernel itself reads again (active, F_t and the
    contact point): an evaluation whose outputs nobody reads (a step neither recorded nor the
    call's last) skips the other stores.
    """
    delta, delta_rate, vx_rel, s, sigma, mx, my, tx, ty, pcx, pcy = contact_geometry(cx, cy, cvx, cvy, y, P, cq, sq)
    if full:
        alpha = y[Q] - y[TH]
        if alpha > math.pi or alpha <= -math.pi:
            alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        co[i, CO_DELTA] = delta
        co[i, CO_DELTA_RATE] = delta_rate
        co[i, CO_S] = s
        co[i, CO_ALPHA] = alpha
        co[i, CO_ALPHA_RATE] = y[VQ] - y[VTH]
    co[i, CO_PX] = pcx
    co[i, CO_PY] = pcy
    if delta < 0.0:
        # apart: the contact event is over
        if cm[i, CM_ACTIVE] != 0.0:
            cm[i, CM_SWITCHES] += 1.0
        cm[i, CM_ACTIVE] = 0.0
        cm[i, CM_STICK] = 0.0
        cm[i, CM_SPRING] = 0.0
        co[i, CO_ACTIVE] = 0.0
        co[i, CO_FT] = 0.0
        if full:
            co[i, CO_STICK] = 0.0
            co[i, CO_FN] = 0.0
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
        cm[i, CM_SIDE] = sigma
        cm[i, CM_COMPRESSING] = 1.0 if delta_rate > 0.0 else 0.0
        cm[i, CM_ONSET] = delta
        cm[i, CM_SWITCHES] += 1.0
        cm[i, CM_RESTICK] = 0.0
        co[i, CO_FT] = 0.0
    else:
        if cm[i, CM_SIDE] != sigma:
            # the fingertip centre crossed the pen's axis beyond an end: the tangent t turned
            # over, so the tangential memory changes sign with it (the force itself does not)
            cm[i, CM_SIDE] = sigma
            cm[i, CM_SPRING] = -cm[i, CM_SPRING]
            cm[i, CM_RESTICK] = -cm[i, CM_RESTICK]
            co[i, CO_FT] = -co[i, CO_FT]
        if cm[i, CM_STICK] != 0.0:
            # eq 2.4 over the step, with the slip speed of the updated velocities
            cm[i, CM_SPRING] += vx_rel * h
        if P[P_MEMORY] == MEMORY_PER_COMPRESSION:
            # δ̇₋ of this compression: reset when δ̇ turns positive, then its largest value [A-approach-memory]
            if delta_rate > 0.0:
                if cm[i, CM_COMPRESSING] == 0.0:
                    cm[i, CM_COMPRESSING] = 1.0
                    cm[i, CM_APPROACH] = max(delta_rate, P[P_VFLOOR])
                elif delta_rate > cm[i, CM_APPROACH]:
                    cm[i, CM_APPROACH] = delta_rate
            else:
                cm[i, CM_COMPRESSING] = 0.0
    fn = normal_force(delta, delta_rate, cm[i, CM_APPROACH], P)
    ft = 0.0
    if P[P_FRICTION] != 0.0:
        mud_fn = P[P_MUD] * fn
        wait = cm[i, CM_RESTICK]
        if cm[i, CM_STICK] == 0.0 and (abs(vx_rel) < P[P_VLIM] if wait == 0.0 else vx_rel * wait > 0.0):
            # sliding -> adhesion (Fig 2.3; after a break-away below v_lim, once the slip has
            # reversed [A-restick]): s_x(t₀) such that eq 2.3 gives the sliding force of this
            # instant (eq 2.6 with its sign [A-eq2.6-sign] and eq 2.3's factor [A-stick-continuity])
            cm[i, CM_STICK] = 1.0
            cm[i, CM_RESTICK] = 0.0
            cm[i, CM_SWITCHES] += 1.0
            prev = co[i, CO_FT]
            slide = 0.0 if prev == 0.0 else math.copysign(mud_fn, prev)
            cm[i, CM_SPRING] = stick_extension(slide, vx_rel, P)
            cm[i, CM_STICKS] += 1.0
            cm[i, CM_SLIDE_FORCE] = slide
            cm[i, CM_STICK_FORCE] = adhesion_force(cm[i, CM_SPRING], vx_rel, P)
        if cm[i, CM_STICK] != 0.0:
            ft = adhesion_force(cm[i, CM_SPRING], vx_rel, P)  # eq 2.3
            if abs(ft) > P[P_MUS] * fn:
                # adhesion -> sliding (Coulomb limit); direction of the slip, or of
                # the spring when the slip speed is still zero
                cm[i, CM_STICK] = 0.0
                cm[i, CM_SPRING] = 0.0
                cm[i, CM_SWITCHES] += 1.0
                if vx_rel > 0.0:
                    ft = -mud_fn
                elif vx_rel < 0.0:
                    ft = mud_fn
                else:
                    ft = math.copysign(mud_fn, ft)
                if abs(vx_rel) < P[P_VLIM]:
                    if P[P_RESTICK] == RESTICK_AFTER_REVERSAL:
                        # still below v_lim: slide until v_x takes the sliding force's direction
                        # (the slip reversed) or rises above v_lim [A-restick]
                        cm[i, CM_RESTICK] = 1.0 if ft > 0.0 else -1.0
                    elif P[P_LOCATE] != 0.0:
                        # the same instant: still below v_lim, so Fig 2.3 read literally sticks
                        # again at once, from the sliding force (the chatter of [A-restick])
                        cm[i, CM_STICK] = 1.0
                        cm[i, CM_SPRING] = stick_extension(ft, vx_rel, P)
        else:
            if vx_rel > 0.0:
                ft = -mud_fn  # eq 2.5
            else:
                ft = mud_fn
            if wait != 0.0 and abs(vx_rel) >= P[P_VLIM]:
                cm[i, CM_RESTICK] = 0.0  # above v_lim: Fig 2.3's rule again [A-restick]
    # force on the pen: the normal pushes it away from the finger, friction along t
    fx = -fn * mx + ft * tx
    fy = -fn * my + ft * ty
    torque = (pcx - y[X]) * fy - (pcy - y[Y]) * fx
    co[i, CO_ACTIVE] = 1.0
    co[i, CO_FT] = ft
    if full:
        co[i, CO_STICK] = cm[i, CM_STICK]
        co[i, CO_FN] = fn
        co[i, CO_SLIP] = vx_rel
        co[i, CO_SPRING] = cm[i, CM_SPRING]
        # reaction on the finger, in the hand frame 2
        co[i, CO_FX] = -(fx * cth + fy * sth)
        co[i, CO_FY] = -(-fx * sth + fy * cth)
    return fx, fy, torque


@njit(**INLINE)
def _evaluate(y, cm, co, aux, P, cmd, t, h, full):
    """Contact forces and accelerations at the state ``y`` (time ``t``), the end of a
    (sub)step of length ``h`` over which the sticking contacts' springs advance (0: none);
    ``full``: every output written (:func:`_contact`).

    Returns (ẍ, ÿ, q̈, θ̈, r̈, r̈') of the pen's Newton-Euler equations and the hand's
    Lagrangian (docs/model.md, "Equations of motion").  Applies the contacts' mode
    switches at this state.
    """
    g = P[P_G]
    mp, ip = P[P_PEN_M], P[P_PEN_I]
    mf, i_f, ib = P[P_FIN_M], P[P_FIN_I], P[P_BASE_I]
    cth, sth = math.cos(y[TH]), math.sin(y[TH])
    cq, sq = math.cos(y[Q]), math.sin(y[Q])
    fux = fuy = tqu = flx = fly = tql = 0.0
    # a loop over the two fingers (the upper first), not two calls with the literals 0 and 1:
    # the contact is compiled once (a literal argument compiles a specialisation of its own)
    for i in range(2):
        lower = i == 1
        cx, cy, cvx, cvy = tip_motion(y, lower, cth, sth)
        fx, fy, tq = _contact(i, cx, cy, cvx, cvy, y, cm, co, P, cq, sq, cth, sth, h, full)
        if lower:
            flx, fly, tql = fx, fy, tq
        else:
            fux, fuy, tqu = fx, fy, tq
    if co[0, CO_ACTIVE] != 0.0 or co[1, CO_ACTIVE] != 0.0:
        aux[AUX_T_LAST_CONTACT] = t
    ax = (fux + flx) / mp
    ay = (fuy + fly) / mp - g
    aq = (tqu + tql) / ip
    aux[AUX_QACC] = aq
    if P[P_LOCKED] != 0.0:
        aux[AUX_TORQUE] = 0.0
        aux[AUX_FU] = 0.0
        aux[AUX_FL] = 0.0
        return ax, ay, aq, 0.0, 0.0, 0.0
    e2x, e2y = -sth, cth  # y2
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
    # upper: dc/dr = e2 ; lower: dc/dr' = -e2 ; wrist: moment of the reaction about z0,
    # applied at the contact point P_c (the same point as on the pen [A-contact-point])
    qru = -(fux * e2x + fuy * e2y)
    qrl = flx * e2x + fly * e2y
    qth = (co[0, CO_PX] * (-fuy) - co[0, CO_PY] * (-fux)) + (co[1, CO_PX] * (-fly) - co[1, CO_PY] * (-flx))
    m_wrist = ib + 2.0 * i_f + mf * (y[RU] * y[RU] + y[RL] * y[RL])
    ath = (
        cmd[0] + qth + mf * g * sth * (y[RU] - y[RL]) - 2.0 * mf * (y[RU] * y[VRU] + y[RL] * y[VRL]) * y[VTH]
    ) / m_wrist
    aru = (fu + qru - mf * g * cth) / mf + y[RU] * y[VTH] * y[VTH]
    arl = (fl + qrl + mf * g * cth) / mf + y[RL] * y[VTH] * y[VTH]
    return ax, ay, aq, ath, aru, arl


@njit(**INLINE)
def _substep(y, acc, h):
    """Semi-implicit Euler over ``h`` with the accelerations ``acc`` (a 6-tuple) of the start state."""
    y[VX] += acc[0] * h
    y[VY] += acc[1] * h
    y[VQ] += acc[2] * h
    y[VTH] += acc[3] * h
    y[VRU] += acc[4] * h
    y[VRL] += acc[5] * h
    y[X] += y[VX] * h
    y[Y] += y[VY] * h
    y[Q] += y[VQ] * h
    y[TH] += y[VTH] * h
    y[RU] += y[VRU] * h
    y[RL] += y[VRL] * h


@njit(**CALLEE)
def _guard(i, y, cm, P, h, kind):
    """Value of contact ``i``'s switching guard at ``y`` (the start state advanced by ``h``),
    modes held as in ``cm``; the switch happens where it turns positive.

    ``kind`` (0: find it): 1 contact begins (δ), 2 it ends (−δ), 3 sliding -> adhesion
    (v_lim − |v_x|, or ±v_x after a break-away below v_lim [A-restick]), 4 adhesion ->
    sliding (|F_t,s| − μ_s F_n).  Returns (kind, value).
    """
    cx, cy, cvx, cvy = tip_motion(y, i == 1, math.cos(y[TH]), math.sin(y[TH]))
    delta, delta_rate, vx_rel, s, sigma, mx, my, tx, ty, pcx, pcy = contact_geometry(
        cx, cy, cvx, cvy, y, P, math.cos(y[Q]), math.sin(y[Q])
    )
    active = cm[i, CM_ACTIVE] != 0.0
    if kind == 0:
        if not active:
            kind = 1
        elif delta < 0.0:
            kind = 2
        elif P[P_FRICTION] == 0.0:
            return 0, -1.0
        elif cm[i, CM_STICK] == 0.0:
            kind = 3
        else:
            kind = 4
    if kind == 1:
        # δ ≥ 0 begins a contact: nudge so that 0 counts as begun
        return kind, delta + 1e-300
    if kind == 2:
        return kind, -delta
    if kind == 3:
        wait = cm[i, CM_RESTICK]
        if wait == 0.0:
            return kind, P[P_VLIM] - abs(vx_rel)
        # after a break-away below v_lim: the slip's reversal [A-restick]
        return kind, vx_rel * (wait if cm[i, CM_SIDE] == sigma else -wait)
    if delta < 0.0:
        return kind, -1.0
    # the spring as _contact advances it: s_x + v_x h with this state's slip speed
    spring = cm[i, CM_SPRING]
    if cm[i, CM_SIDE] != sigma:
        spring = -spring
    spring += vx_rel * h
    fn = normal_force(delta, delta_rate, cm[i, CM_APPROACH], P)
    return kind, abs(adhesion_force(spring, vx_rel, P)) - P[P_MUS] * fn


@njit(**CALLEE)
def _advanced(y0, acc, h, out):
    """``out`` = the state ``y0`` advanced by one semi-implicit Euler sub-step ``h``."""
    for j in range(NSTATE):
        out[j] = y0[j]
    _substep(out, acc, h)


@njit(**CALLEE)
def _locate(y0, cm0, acc, h, P, ytmp):
    """Earliest instant in (0, h] where a contact's guard turns positive, modes held.

    Regula falsi (Illinois) on each guard that is positive at ``h``, bracketed to
    ``EVENT_TOLERANCE`` of the physics step; returns the upper end of the bracket (the
    guard has crossed there), or −1 when no guard is positive at ``h``.
    """
    _advanced(y0, acc, h, ytmp)
    best = -1.0
    tol = EVENT_TOLERANCE * P[P_DT]
    for i in range(2):
        # np.int64(0), not 0: a literal argument compiles a second specialisation of _guard
        kind, fhi = _guard(i, ytmp, cm0, P, h, np.int64(0))
        if kind == 0 or not fhi > 0.0:
            continue
        _advanced(y0, acc, 0.0, ytmp)
        _, flo = _guard(i, ytmp, cm0, P, 0.0, kind)
        lo, hi = 0.0, h
        if best >= 0.0 and best < hi:
            # only an earlier event matters: is this guard positive before the best so far?
            _advanced(y0, acc, best, ytmp)
            _, fb = _guard(i, ytmp, cm0, P, best, kind)
            if not fb > 0.0:
                continue
            hi, fhi = best, fb
        if flo > 0.0:
            return 0.0
        side = 0
        for _ in range(60):
            if hi - lo <= tol:
                break
            den = fhi - flo
            m = lo + (hi - lo) * (-flo / den) if den > 0.0 else 0.5 * (lo + hi)
            if not (m > lo and m < hi):
                m = 0.5 * (lo + hi)
            _advanced(y0, acc, m, ytmp)
            _, fm = _guard(i, ytmp, cm0, P, m, kind)
            if fm > 0.0:
                hi, fhi = m, fm
                if side == 1:
                    flo *= 0.5
                side = 1
            else:
                lo, flo = m, fm
                if side == -1:
                    fhi *= 0.5
                side = -1
        best = hi
    return best


@njit(**INLINE)
def _copy_state(y, cm, y_to, cm_to):
    """Copy the state and the contact memory (either way: the step's start kept, or restored);
    element by element, which numba compiles to straight stores (slice assignments were
    measurably slower in this per-step loop)."""
    for j in range(NSTATE):
        y_to[j] = y[j]
    for i in range(2):
        for j in range(NCM):
            cm_to[i, j] = cm[i, j]


@njit(**INLINE)
def _finite(y):
    """Whether every element of the state is finite."""
    for j in range(NSTATE):
        if not math.isfinite(y[j]):
            return False
    return True


@njit(**CALLEE)
def _switches(cm):
    return cm[0, CM_SWITCHES] + cm[1, CM_SWITCHES]


#: what the force evaluation at the head of :func:`advance`'s loop follows
_AT_START, _AFTER_STEP, _AFTER_EVENT = 0, 1, 2


@njit(**JIT)
def advance(y, cm, co, aux, P, cmd, t0, n_steps, rec, rec_every, rec_row, work):
    """Advance ``n_steps`` physics steps of size ``P[P_DT]`` from time ``t0``.

    ``cmd`` = (wrist torque, upper finger force, lower finger force), held.
    Semi-implicit (symplectic) Euler; with ``P[P_LOCATE]`` the contacts' mode switches
    are located inside the step (module docstring).  Writes a row of ``rec`` every
    ``rec_every`` steps starting at row ``rec_row`` (no recording when
    ``rec_every`` <= 0); a row holds the state and the contacts of the same instant.
    ``work``: scratch of ``WORK_SHAPE`` (:func:`new_work`), overwritten.
    Returns (status, steps done, next rec row).
    """
    dt = P[P_DT]
    locate = P[P_LOCATE] != 0.0
    row = rec_row
    before = 0.0
    # views of the scratch (no allocation: see JIT)
    y0 = work[0, :NSTATE]
    ytmp = work[1, :NSTATE]
    cm0 = work[2, : 2 * NCM].reshape((2, NCM))
    ft0 = work[3, :2]
    # One call of _evaluate, at the head of this loop, so that its body is inlined (and
    # optimised) once: the forces at the start state (``phase`` _AT_START), at the end of
    # each (sub)step (_AFTER_STEP) and after a located event (_AFTER_EVENT).  The operations
    # are those of the plain nesting (for each step, sub-steps until no event is located
    # inside; an evaluation before the loop and one after each event), in the same order.
    phase = _AT_START
    t_eval, h_eval = t0, 0.0
    # every output at the start state (a call of zero steps returns them) and at the end of a step
    # that is recorded, the call's last or non-finite (the fault's); the evaluations between write
    # only what the kernel reads again
    full, finite = True, True
    # the next step recorded (a count, not k % rec_every: an integer division per step cost more than the stores)
    rec_next = rec_every - 1 if rec_every > 0 else -1
    k = -1  # the step under way
    t, t_end, h_left, events = t0, t0, dt, 0
    acc0 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    while True:
        acc = _evaluate(y, cm, co, aux, P, cmd, t_eval, h_eval, full)
        if phase == _AFTER_STEP:
            if not (not locate or h_left <= 0.0 or events >= MAX_EVENTS_PER_STEP or _switches(cm) == before):
                # a mode switch at the end of the (sub)step: locate it inside and restart there
                h_event = _locate(y0, cm0, acc0, h_left, P, ytmp)
                if not (h_event < 0.0 or h_event >= h_left):
                    _copy_state(y0, cm0, y, cm)
                    co[0, CO_FT], co[1, CO_FT] = ft0[0], ft0[1]
                    _substep(y, acc0, h_event)
                    h_left -= h_event
                    t_eval, h_eval = t_end - h_left, h_event
                    phase = _AFTER_EVENT
                    full = False  # the rest of the step follows, and its end is evaluated
                    continue
                # found at the end itself (or not found): the end state stands
            # the step is done
            if not finite:
                return STATUS_NONFINITE, k, row
            if k == rec_next and row < rec.shape[0]:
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
            if k == rec_next:
                rec_next += rec_every
        if phase == _AFTER_EVENT:
            events += 1  # the rest of the step, from the event
        else:
            k += 1  # the next step
            if k >= n_steps:
                return STATUS_OK, n_steps, row
            t = t0 + k * dt
            h_left = dt
            events = 0
        if locate:
            _copy_state(y, cm, y0, cm0)
            # of the outputs, F_t is the one _contact reads before it writes it (the sliding force a new
            # adhesion starts from; its sign at a side change): a restart needs it, the others are written first
            ft0[0], ft0[1] = co[0, CO_FT], co[1, CO_FT]
            acc0 = acc
            before = _switches(cm)
        _substep(y, acc, h_left)
        t_end = t + dt
        t_eval, h_eval = t_end, h_left
        phase = _AFTER_STEP
        finite = _finite(y)  # the evaluation does not change y: this is the step's end state, checked
        full = not finite or k + 1 >= n_steps or k == rec_next


def new_arrays():
    """Fresh zeroed (y, cm, co, aux) arrays."""
    return (np.zeros(NSTATE), np.zeros((2, NCM)), np.zeros((2, NCO)), np.zeros(NAUX))


def new_work():
    """Scratch for :func:`advance` (``WORK_SHAPE``)."""
    return np.zeros(WORK_SHAPE)


def warm_up() -> None:
    """Load (or, on a cold cache, compile) :func:`advance` with the argument types
    :class:`pen_sim_node.core.plant.Plant` passes: float64 arrays of the layouts above, a float
    time and int counts.  numba's cache (``cache=True``, in ``__pycache__`` beside this file or
    under ``$NUMBA_CACHE_DIR``) is keyed by this file's path and those types, so ``make venv``
    calling this fills the cache the node processes then load (0.2 s) instead of compiling
    (5-8 s of CPU).  Zero steps: nothing is integrated."""
    y, cm, co, aux = new_arrays()
    advance(y, cm, co, aux, np.zeros(NP), np.zeros(3), 0.0, 0, np.zeros((0, NREC)), 0, 0, new_work())
