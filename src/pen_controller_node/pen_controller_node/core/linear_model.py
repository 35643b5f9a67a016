"""Linear model of the closed loop about the held grasp (study sections 5 and 6.1).

Pure numpy/scipy, no rclpy.  The plant of :mod:`pen_sim_node.core.kernel` with the
controller of :mod:`pen_controller_node.core.controller` (eqs 5.3 and 5.10), the
hand's finger servo of eq 5.1 (physics rate, so continuous here), sampled at
``T_s`` with a zero-order hold and a delay of whole samples split between
sensing (``delay_in``) and actuation (``delay_out``).

Operating point
---------------
Pen horizontal (q = 0) between the two fingertips, wrist θ = 0, no motion.
With gravity (default) the pen's weight is carried by the difference of the
two normal forces, ``F_n' - F_n = m_p g``, the finger centre point sags by
``(m_p + 2 m_f) g / (2 K_p,f)`` and ``F_n + F_n' = 2 K_p,δ (δ_r - δ̄)`` with
``δ̄`` the mean penetration (the estimator's δ̂ with two contacts is
``d + w/2 - (r̂ + r̂')/2 cos α̂`` for both fingers: the mean).  The mean
penetration may instead be imposed (``mean_penetration``), e.g. the mean
simulated penetration of an oscillating pen, which grows with ω (docs/report).

States (perturbations)
----------------------
``x = [θ, q, p_x, p_y, r, r', θ̇, q̇, ṗ_x, ṗ_y, ṙ, ṙ']``.  About the
operating point the model splits exactly into two blocks:

* **angle block** (θ, q, p_x): the wrist (inertia ``I_w = I_b + 2 I_f +
  m_f (r² + r'²)``) and the pen (``I_p``) coupled by the rolling contact's
  rotational stiffness ``k_c = r F_n + r' F_n'`` (= ``2 k δ^a (d + w/2 - δ)``
  without gravity: the numerator of eq 6.6).  The pen's axial position p_x
  enters with gravity: a tilted pen slides along its axis (``m_p p̈_x =
  -m_p g q``) and an off-centre pen feels the torque ``-m_p g p_x``.
  Wrist gravity on the sagged fingers ``2 m_f g c_0 θ`` is included.
  Eq 5.10 closes this block: ``T = K_T (q_r - q̂) + D_T (q̇_r - q̂̇)``.
* **grasp block** (p_y, r, r'): the two fingers' radial motion with the eq
  5.1 servo (``K_p,f, K_d,f, K_v,f``) and the contacts' normal stiffness
  ``a k δ^(a-1)`` (plus, by default, the Hunt-Crossley damping of eq 2.2
  about δ̇ = 0, ``β k δ^a / δ̇₋`` with δ̇₋ the approach-speed floor: a held
  grasp started at rest keeps the floor as its approach speed).  Eq 5.3
  closes it: ``F_2 = F_2' = K_p,δ (δ̂ - δ_r)``.

Tangential contact (friction) choices, :class:`Linearisation`
-------------------------------------------------------------
``friction="none"``
    No tangential force: only the normal force's moment about the pen
    (the study's eq 6.1-6.6).  The angle block is then conservative apart from
    D_T: its characteristic polynomial ``I_w I_p s⁴ + (I_w + I_p) k_c s² +
    D_T k_c s + K_T k_c`` has no s³ term (see :func:`ideal_characteristic_polynomial`).
``friction="coulomb"`` (default)
    Sliding Coulomb friction (eq 2.5) replaced by its describing function: a
    viscous damper ``c_t = 4 μ_d F_n / (π V)`` per contact on the slip
    velocity, V the slip-speed amplitude (``slip_speed``, m/s).  Relative
    rotation α slips the two contacts in opposite directions at ``(w/2) α̇``,
    so the pen-wrist pair gets the rotational damping ``(w/2)² (c_t + c_t')``
    and the pen's axial motion ``c_t + c_t'``.  Amplitude dependent: the damping
    grows as the oscillation shrinks, which is what bounds the linearly
    unstable pair in the simulation (a limit cycle).
``friction="stick"``
    Adhesion (eq 2.3 about s_x = 0): a spring ``K_s`` per contact, i.e. a
    rotational stiffness ``(w/2)² 2 K_s`` between pen and wrist and an axial
    spring ``2 K_s``.  Eq 2.3's nonlinear damping is second order at s_x = 0,
    so none.  Valid only for |α| of a few mrad (the stick limit μ_s F_n).

``extra_rotational_damping`` adds any further pen-wrist damping [N m s/rad].

Not modelled: the estimator (algebraic and exact in the simulation without
noise: q̂ = θ̂ + α̂ at every sample, δ̂ from the sensed r̂, r̂', α̂), the
cos α modulation of δ̂ (second order about α = 0), the unilateral contact,
the switching of eq 2.2's branches and of the friction state machine.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

__all__ = [
    "LoopParameters",
    "Gains",
    "Linearisation",
    "OperatingPoint",
    "DelayMargin",
    "operating_point",
    "rolling_stiffness",
    "eq66_frequency",
    "ideal_characteristic_polynomial",
    "continuous_model",
    "continuous_poles",
    "discrete_closed_loop",
    "discrete_poles",
    "spectral_radius",
    "most_unstable_pair",
    "delay_margin",
    "loop_delay_margin_seconds",
    "loop_crossovers",
    "reference_response",
    "omega_sensitivity",
    "critical_slip_speed",
    "IDEAL",
    "STATE_NAMES",
    "MEASUREMENT_NAMES",
    "INPUT_NAMES",
]

STATE_NAMES = ("theta", "q", "p_x", "p_y", "r", "r_prime",
               "theta_dot", "q_dot", "p_x_dot", "p_y_dot", "r_dot", "r_prime_dot")
#: what the controller sees (exact, delayed): pen angle and rate, wrist angle
#: and rate, mean penetration δ̂ and its rate.
MEASUREMENT_NAMES = ("q", "q_dot", "theta", "theta_dot", "delta", "delta_dot")
#: wrist torque T, upper and lower finger force (positive opens).
INPUT_NAMES = ("T", "F_u", "F_l")

TH, Q, PX, PY, RU, RL = range(6)
NQ = 6
ANGLE_STATES = (TH, Q, PX, TH + NQ, Q + NQ, PX + NQ)
GRASP_STATES = (PY, RU, RL, PY + NQ, RU + NQ, RL + NQ)
ANGLE_MEAS = (0, 1, 2, 3)
GRASP_MEAS = (4, 5)
ANGLE_INPUTS = (0,)
GRASP_INPUTS = (1, 2)


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class LoopParameters:
    """Physical and timing parameters of the loop, SI units.

    Attributes
    ----------
    pen_mass, pen_inertia, pen_width : float
        m_p [kg], I_z,p [kg m²], w [m].
    finger_mass, finger_inertia, tip_radius : float
        m_f [kg], I_f [kg m²], d [m].
    base_inertia : float
        I_b [kg m²], wrist base about z₀.
    contact_stiffness, contact_exponent : float
        k [N/m^a] and a of eq 2.1.
    inverse_restitution : float
        β of eq 2.2 (the derived value when the configuration derives it).
    approach_speed : float
        δ̇₋ [m/s] of eq 2.2 for the held contact (the configured floor).
    mu_dynamic, mu_static, stick_stiffness : float
        μ_d, μ_s, K_s [N/m] of eqs 2.3-2.5.
    servo_stiffness, servo_center_damping, servo_finger_damping : float
        K_p,f [N/m], K_d,f [N s/m], K_v,f [N s/m] of eq 5.1 (hand side).
    gravity : float
        g [m/s²].
    sample_period : float
        T_s [s], sensing and control period (zero-order hold).
    """

    pen_mass: float = 0.0045
    pen_inertia: float = 7.0999e-6
    pen_width: float = 0.008
    finger_mass: float = 0.0163
    finger_inertia: float = 1.6517e-6
    tip_radius: float = 0.00889
    base_inertia: float = 1.7584e-5
    contact_stiffness: float = 2.0e5
    contact_exponent: float = 1.5
    inverse_restitution: float = 1.7558
    approach_speed: float = 0.01
    mu_dynamic: float = 0.3
    mu_static: float = 0.874667
    stick_stiffness: float = 5312.45
    servo_stiffness: float = 729.0
    servo_center_damping: float = 10.4
    servo_finger_damping: float = 10.0
    gravity: float = 9.81
    sample_period: float = 0.01

    @classmethod
    def from_config(cls, cfg) -> LoopParameters:
        """Read the parameters of a validated :class:`pen_common.core.params.Config`.

        Parameters
        ----------
        cfg : pen_common.core.params.Config
            Uses ``cfg.get`` with suffix keys and ``cfg.derived["contact.beta"]``.
            The control period must equal the sensor period (the model holds
            one command per sample).

        Returns
        -------
        LoopParameters
        """
        g = cfg.get
        ts, tc = float(g("timing.sensor_period")), float(g("timing.control_period"))
        if abs(tc - ts) > 1e-12:
            raise ValueError(f"linear model needs control_period == sensor_period (got {tc} vs {ts})")
        if bool(g("pen_controller.finger_servo.enabled")):
            raise ValueError("linear model assumes eq 5.1 in the hand (finger_servo.enabled false)")
        beta = cfg.derived.get("contact.beta", g("contact.inverse_restitution"))
        return cls(
            pen_mass=float(g("pen.mass")), pen_inertia=float(g("pen.inertia")),
            pen_width=float(g("pen.width")), finger_mass=float(g("finger.mass")),
            finger_inertia=float(g("finger.inertia")), tip_radius=float(g("finger.tip_radius")),
            base_inertia=float(g("base.inertia")), contact_stiffness=float(g("contact.stiffness")),
            contact_exponent=float(g("contact.exponent")), inverse_restitution=float(beta),
            approach_speed=float(g("contact.approach_speed_floor")),
            mu_dynamic=float(g("friction.mu_dynamic")), mu_static=float(g("friction.mu_static")),
            stick_stiffness=float(g("friction.stick_stiffness")),
            servo_stiffness=float(g("hand.servo.center_stiffness")),
            servo_center_damping=float(g("hand.servo.center_damping")),
            servo_finger_damping=float(g("hand.servo.finger_damping")),
            gravity=float(g("gravity")), sample_period=ts,
        )

    @property
    def reach(self) -> float:
        """d + w/2 [m]: fingertip centre to pen axis at zero penetration."""
        return self.tip_radius + 0.5 * self.pen_width

    def normal_force(self, delta: float) -> float:
        """k δ^a [N], eq 2.1 at rest."""
        return self.contact_stiffness * max(delta, 0.0) ** self.contact_exponent


@dataclass(frozen=True)
class Gains:
    """Controller gains (SI).  Extend by subclassing and overriding :meth:`feedback`.

    Attributes
    ----------
    grasp_gain : float
        K_p,δ [N/m], eq 5.3.
    penetration_ref : float
        δ_r [m], eq 5.3 (sets the operating point only).
    stiffness, damping : float
        K_T [N m/rad], D_T [N m s/rad], eq 5.10 on the pen angle q̂.
    wrist_damping : float
        D_θ [N m s/rad]: extra ``-D_θ θ̂̇`` in the wrist torque (not in the study).
    wrist_stiffness : float
        K_θ [N m/rad]: extra ``-K_θ θ̂`` in the wrist torque (not in the study).
    grasp_damping : float
        K_d,δ [N s/m]: extra ``+K_d,δ δ̂̇`` in each finger force (not in the study).
    feedforward_inertia : float
        J_ff [kg m²]: torque feed-forward ``J_ff q̈_r`` (reference path only; no
        effect on the poles).
    """

    grasp_gain: float = 2630.0
    penetration_ref: float = 8.0e-5
    stiffness: float = 3.07651e-3
    damping: float = 4.15535e-4
    wrist_damping: float = 0.0
    wrist_stiffness: float = 0.0
    grasp_damping: float = 0.0
    feedforward_inertia: float = 0.0

    @classmethod
    def from_config(cls, cfg, **extra) -> Gains:
        """K_p,δ, δ_r, K_T, D_T of a :class:`pen_common.core.params.Config`; ``extra`` sets the others."""
        g = cfg.get
        return cls(grasp_gain=float(g("grasp.gain")), penetration_ref=float(g("grasp.penetration_ref")),
                   stiffness=float(g("manipulation.stiffness")), damping=float(g("manipulation.damping")),
                   **extra)

    @classmethod
    def study(cls) -> Gains:
        """The study's gains read as SI: K_T = 10, D_T = 0 (§5.3), K_p,δ = 2630, δ_r = 8e-5 (§5.2)."""
        return cls(stiffness=10.0, damping=0.0)

    def replace(self, **changes) -> Gains:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def feedback(self) -> np.ndarray:
        """Feedback matrix G, u = G y, y = :data:`MEASUREMENT_NAMES` (perturbations).

        Returns
        -------
        ndarray, shape (3, 6)
            Rows T, F_u, F_l.  Must keep the angle inputs on the angle
            measurements and the grasp inputs on the grasp ones for the
            sub-loop margins of :func:`delay_margin` to be meaningful.
        """
        G = np.zeros((3, 6))
        G[0, 0] = -self.stiffness
        G[0, 1] = -self.damping
        G[0, 2] = -self.wrist_stiffness
        G[0, 3] = -self.wrist_damping
        G[1, 4] = G[2, 4] = self.grasp_gain
        G[1, 5] = G[2, 5] = self.grasp_damping
        return G

    def reference_gain(self) -> np.ndarray:
        """H, u = G y + H [q_r, q̇_r, q̈_r]: shape (3, 3)."""
        H = np.zeros((3, 3))
        H[0] = (self.stiffness, self.damping, self.feedforward_inertia)
        return H


@dataclass(frozen=True)
class Linearisation:
    """Modelling choices of the linearisation (see the module docstring).

    Attributes
    ----------
    friction : {"coulomb", "none", "stick"}
        Tangential contact model.
    slip_speed : float
        V [m/s], slip-speed amplitude of the Coulomb describing function.
    normal_damping : bool
        Include the Hunt-Crossley damping β k δ^a / δ̇₋ of eq 2.2 about δ̇ = 0.
    gravity : bool
        Gravity in the operating point and the small gravity stiffnesses.
    extra_rotational_damping : float
        Further pen-wrist damping [N m s/rad].
    axial : bool
        Keep the pen's axial slide p_x (gravity along a tilted pen).  Off by
        default: with q_r zero-mean the slide is a slow real mode that the
        sticking axial friction holds in the simulation; with ``friction="none"``
        it is a real unstable pole of about 10 /s (the pen slides out).
    """

    friction: str = "coulomb"
    slip_speed: float = 0.02
    normal_damping: bool = True
    gravity: bool = True
    extra_rotational_damping: float = 0.0
    axial: bool = False

    def __post_init__(self):
        if self.friction not in ("coulomb", "none", "stick"):
            raise ValueError(f"friction must be 'coulomb', 'none' or 'stick', not {self.friction!r}")
        if self.slip_speed <= 0:
            raise ValueError("slip_speed must be > 0")


#: the reviewer's ideal loop: rolling stiffness only, no dissipation in the plant, no gravity.
IDEAL = Linearisation(friction="none", normal_damping=False, gravity=False)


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


def operating_point(params: LoopParameters, gains: Gains, mean_penetration: float | None = None,
                    gravity: bool = True) -> OperatingPoint:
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
    """k_c = 2 k δ^a (d + w/2 - δ) [N m/rad]: the contacts' restoring torque per rad of α (eq 6.6's numerator)."""
    return 2.0 * params.normal_force(delta) * (params.reach - delta)


def eq66_frequency(params: LoopParameters, delta: float) -> float:
    """ω_r of eq 6.6 [rad/s]: the pen on a wrist held still, sqrt(k_c / I_p)."""
    return math.sqrt(rolling_stiffness(params, delta) / params.pen_inertia)


def _wrist_inertia(p: LoopParameters, op: OperatingPoint) -> float:
    return p.base_inertia + 2 * p.finger_inertia + p.finger_mass * (op.r_upper ** 2 + op.r_lower ** 2)


def ideal_characteristic_polynomial(params: LoopParameters, gains: Gains, delta: float | None = None) -> np.ndarray:
    """Coefficients (highest power first) of the ideal angle loop, continuous, no delay.

    ``I_w I_p s⁴ + 0 s³ + (I_w + I_p) k_c s² + D_T k_c s + K_T k_c``, with
    k_c from :func:`rolling_stiffness` at δ (default: the gravity-free
    operating point).  Wrist damping D_θ, if set, adds ``D_θ (I_p s³ + k_c s)``.
    """
    if delta is None:
        delta = operating_point(params, gains, gravity=False).mean_penetration
    op = operating_point(params, gains, mean_penetration=delta, gravity=False)
    kc = rolling_stiffness(params, delta)
    iw, ip = _wrist_inertia(params, op), params.pen_inertia
    dth = gains.wrist_damping
    kth = gains.wrist_stiffness
    return np.array([iw * ip, dth * ip, (iw + ip) * kc + kth * ip, (gains.damping + dth) * kc,
                     (gains.stiffness + kth) * kc])


# ----------------------------------------------------------------------------- continuous model
def continuous_model(params: LoopParameters, gains: Gains, lin: Linearisation = Linearisation(),
                     mean_penetration: float | None = None):
    """Open-loop linear plant ``ẋ = A x + B u``, ``y = C x`` about the held grasp.

    Parameters
    ----------
    params : LoopParameters
    gains : Gains
        Only δ_r and K_p,δ (they fix the operating point).
    lin : Linearisation
    mean_penetration : float, optional
        Impose δ̄ [m] (see :func:`operating_point`).

    Returns
    -------
    A : ndarray (12, 12)
    B : ndarray (12, 3)
    C : ndarray (6, 12)
    op : OperatingPoint
    """
    p = params
    op = operating_point(p, gains, mean_penetration, gravity=lin.gravity)
    g = p.gravity if lin.gravity else 0.0
    k, a = p.contact_stiffness, p.contact_exponent
    mp, mf, ip = p.pen_mass, p.finger_mass, p.pen_inertia
    iw = _wrist_inertia(p, op)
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
    k_rot = kc + hw * hw * 2 * kt                 # pen-wrist rotational stiffness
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


def _select(A, B, C, G, loop: str, lin: Linearisation):
    """Restrict (A, B, C, G) to one block; without ``lin.axial`` the p_x states are dropped."""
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


def continuous_poles(params: LoopParameters, gains: Gains, lin: Linearisation = Linearisation(),
                     mean_penetration: float | None = None, loop: str = "both") -> np.ndarray:
    """Poles of the continuous closed loop without sampling or delay, ``eig(A + B G C)``.

    Parameters
    ----------
    params, gains, lin, mean_penetration
        As :func:`continuous_model`.
    loop : {"both", "angle", "grasp"}
        Restrict to one block.

    Returns
    -------
    ndarray of complex
        Poles s [1/s].
    """
    A, B, C, _ = continuous_model(params, gains, lin, mean_penetration)
    A, B, C, G = _select(A, B, C, gains.feedback(), loop, lin)
    return np.linalg.eigvals(A + B @ G @ C)


def _zoh(A, B, T):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * T)
    return E[:n, :n], E[:n, n:]


def _closed_loop_matrices(Phi, Gam, C, G, H, nin, nout):
    """Closed-loop sampled system with measurement buffer (nin) and command buffer (nout).

    State z_k = [x_k, y_{k-1}..y_{k-nin}, v_{k-1}..v_{k-nout}], v_k = G y_{k-nin} + H r_k,
    u_k = v_{k-nout}.  Returns (Acl, Bref).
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


def discrete_closed_loop(params: LoopParameters, gains: Gains, delay_in: int = 0, delay_out: int = 0,
                         lin: Linearisation = Linearisation(), mean_penetration: float | None = None,
                         loop: str = "both", delays: dict | None = None, return_reference: bool = False):
    """Closed-loop matrix of the sampled loop (ZOH at T_s, whole-sample delays).

    Parameters
    ----------
    params, gains, lin, mean_penetration
        As :func:`continuous_model`.
    delay_in, delay_out : int
        Sensing and actuation delays [samples].  The controller sees
        ``y_{k - delay_in}`` at sample k and its command acts from sample
        ``k + delay_out`` for one period (the in-process order: perception,
        estimate, command, advance; the reference time is not delayed).
    loop : {"both", "angle", "grasp"}
        Which block to build; with "both", ``delays`` may give per-loop
        ``{"angle": (din, dout), "grasp": (din, dout)}`` to delay one loop only.
    return_reference : bool
        Also return the reference input matrix (r_k = [q_r, q̇_r, q̈_r]).

    Returns
    -------
    Acl : ndarray
        z_{k+1} = Acl z_k (+ Bref r_k); the first rows are the plant states of
        the selected block.
    Bref : ndarray, only with ``return_reference``
    """
    A, B, C, _ = continuous_model(params, gains, lin, mean_penetration)
    G, H = gains.feedback(), gains.reference_gain()
    if loop == "both" and delays:
        return _split_delay_loop(params, A, B, C, G, H, delays, return_reference, lin)
    A, B, C, G = _select(A, B, C, G, loop, lin)
    if loop == "grasp":
        H = np.zeros((2, 3))
    elif loop == "angle":
        H = H[:1]
    Phi, Gam = _zoh(A, B, params.sample_period)
    Acl, Bref = _closed_loop_matrices(Phi, Gam, C, G, H, int(delay_in), int(delay_out))
    return (Acl, Bref) if return_reference else Acl


def _split_delay_loop(params, A, B, C, G, H, delays, return_reference, lin):
    # block-diagonal assembly of the two loops, each with its own delays
    blocks = []
    for name in ("angle", "grasp"):
        din, dout = delays.get(name, (0, 0))
        a, b, c, g = _select(A, B, C, G, name, lin)
        h = H[:1] if name == "angle" else np.zeros((2, 3))
        Phi, Gam = _zoh(a, b, params.sample_period)
        blocks.append(_closed_loop_matrices(Phi, Gam, c, g, h, int(din), int(dout)))
    Acl = sla.block_diag(blocks[0][0], blocks[1][0])
    Bref = np.vstack([blocks[0][1], blocks[1][1]])
    return (Acl, Bref) if return_reference else Acl


def discrete_poles(params: LoopParameters, gains: Gains, delay_in: int = 0, delay_out: int = 0,
                   lin: Linearisation = Linearisation(), mean_penetration: float | None = None,
                   loop: str = "both", as_continuous: bool = False) -> np.ndarray:
    """Eigenvalues of :func:`discrete_closed_loop`.

    Parameters
    ----------
    params, gains, delay_in, delay_out, lin, mean_penetration, loop
        As :func:`discrete_closed_loop`.
    as_continuous : bool
        Map z to s = ln(z) / T_s (the delay buffers' poles at z = 0 dropped).

    Returns
    -------
    ndarray of complex
        z (or s [1/s]); stable when every |z| < 1.
    """
    z = np.linalg.eigvals(discrete_closed_loop(params, gains, delay_in, delay_out, lin, mean_penetration, loop))
    if as_continuous:
        z = z[np.abs(z) > 1e-14]
        return np.log(z.astype(complex)) / params.sample_period
    return z


def spectral_radius(z: np.ndarray) -> float:
    """max |z|."""
    return float(np.max(np.abs(z))) if len(z) else 0.0


def most_unstable_pair(params: LoopParameters, gains: Gains, delay_in: int = 0, delay_out: int = 0,
                       lin: Linearisation = Linearisation(), mean_penetration: float | None = None,
                       loop: str = "both") -> tuple[float, float]:
    """(frequency [rad/s], growth rate [1/s]) of the complex discrete pole of largest |z|, as s = ln z / T_s.

    Real poles are skipped unless there is no complex one.
    """
    z = discrete_poles(params, gains, delay_in, delay_out, lin, mean_penetration, loop)
    cz = z[np.abs(z.imag) > 1e-9]
    if len(cz):
        z = cz
    zi = z[np.argmax(np.abs(z))]
    s = np.log(complex(zi)) / params.sample_period
    return abs(s.imag), s.real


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


def delay_margin(params: LoopParameters, gains: Gains, lin: Linearisation = Linearisation(),
                 mean_penetration: float | None = None, max_samples: int = 40, split: str = "half",
                 tol: float = 1e-9) -> dict[str, DelayMargin]:
    """Linear delay margins of the grasp loop, the angle loop, and both delayed together.

    Parameters
    ----------
    params, gains, lin, mean_penetration
        As :func:`continuous_model`.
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
            rho = spectral_radius(discrete_poles(params, gains, din, dout, lin, mean_penetration, loop))
            radii.append(rho)
            if rho >= 1.0 - tol:
                first = n
                break
        m = (first - 1) if first is not None else max_samples
        out[loop] = DelayMargin(m, m * params.sample_period, first, tuple(radii))
    return out


def loop_crossovers(params: LoopParameters, gains: Gains, loop: str, lin: Linearisation = Linearisation(),
                    mean_penetration: float | None = None, n_freq: int = 4000) -> list[tuple[float, float]]:
    """Unit-gain crossovers (ω_c [rad/s], phase margin [rad]) of one sampled loop, no extra delay.

    The loop is broken at the (common) command of that loop:
    ``L(e^{jωT}) = -G C (e^{jωT} I - Φ)^{-1} Γ 1`` with Γ 1 the sum of the loop's
    input columns (both fingers get the same grasp command; the wrist has one),
    the zero-order hold included.  Frequencies up to the Nyquist frequency.
    """
    A, B, C, _ = continuous_model(params, gains, lin, mean_penetration)
    a, b, c, g = _select(A, B, C, gains.feedback(), loop, lin)
    T = params.sample_period
    Phi, Gam = _zoh(a, b, T)
    gcol = Gam @ np.ones((b.shape[1], 1))
    grow = g[:1] @ c          # every row of a loop's G is the same law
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
            pm = (math.pi + np.angle(Lc)) % (2 * math.pi)   # angle of L above -180°
            out.append((float(wc), float(pm)))
    return out


def loop_delay_margin_seconds(params: LoopParameters, gains: Gains, loop: str,
                              lin: Linearisation = Linearisation(), mean_penetration: float | None = None,
                              n_freq: int = 4000) -> float:
    """Continuous-valued delay margin [s] of one loop: ``min_i PM_i / ω_i`` over :func:`loop_crossovers`.

    Treats the extra delay as continuous (between whole samples).  Only
    meaningful when the undelayed sampled loop is stable (then returns the
    margin, ``inf`` without crossover); returns ``nan`` when it is unstable.
    """
    if spectral_radius(discrete_poles(params, gains, 0, 0, lin, mean_penetration, loop)) >= 1.0:
        return float("nan")
    cs = loop_crossovers(params, gains, loop, lin, mean_penetration, n_freq)
    return min((pm / wc for wc, pm in cs), default=float("inf"))


def reference_response(params: LoopParameters, gains: Gains, omega: float, amplitude: float = 1.0,
                       delay_in: int = 0, delay_out: int = 0, lin: Linearisation = Linearisation(),
                       mean_penetration: float | None = None) -> dict[str, complex]:
    """Steady-state linear response of the angle loop to q_r = A sin ωt (sampled).

    Parameters
    ----------
    params, gains, delay_in, delay_out, lin, mean_penetration
        As :func:`discrete_closed_loop` (angle block).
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
    Acl, Bref = discrete_closed_loop(params, gains, delay_in, delay_out, lin, mean_penetration,
                                     loop="angle", return_reference=True)
    T = params.sample_period
    zw = np.exp(1j * omega * T)
    r = amplitude * np.array([1.0, 1j * omega, -omega ** 2])
    X = np.linalg.solve(zw * np.eye(Acl.shape[0]) - Acl, Bref @ r)
    # angle block state order: θ, q, (p_x,) ...
    return {"theta": X[0], "q": X[1], "alpha": X[1] - X[0]}


def omega_sensitivity(params: LoopParameters, gains: Gains, omegas: Sequence[float],
                      mean_penetration: Callable[[float], float] | Sequence[float],
                      lin_for: Callable[[float], Linearisation] | Linearisation = Linearisation(),
                      max_samples: int = 30) -> list[dict]:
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
        f, gr = most_unstable_pair(params, gains, 0, 0, lin, d, loop="angle")
        dm = delay_margin(params, gains, lin, d, max_samples=max_samples)
        rows.append({"omega": w, "mean_penetration": d, "k_c": rolling_stiffness(params, d),
                     "eq66_omega_r": eq66_frequency(params, d), "pair_freq": f, "pair_growth": gr,
                     "margin_grasp": dm["grasp"].samples, "margin_angle": dm["angle"].samples,
                     "margin_both": dm["both"].samples})
    for i, r in enumerate(rows):
        j0, j1 = max(i - 1, 0), min(i + 1, len(rows) - 1)
        dw = rows[j1]["omega"] - rows[j0]["omega"]
        r["d_growth_d_omega"] = (rows[j1]["pair_growth"] - rows[j0]["pair_growth"]) / dw if dw else 0.0
    return rows


def critical_slip_speed(params: LoopParameters, gains: Gains, delay_in: int = 0, delay_out: int = 0,
                        lin: Linearisation = Linearisation(), mean_penetration: float | None = None,
                        lo: float = 1e-4, hi: float = 10.0) -> float:
    """Slip-speed amplitude V* [m/s] at which the Coulomb-damped angle loop is marginal.

    Describing-function reading: the sliding friction's equivalent damping
    ``4 μ_d F_n / (π V)`` falls as the slip speed V grows, so the angle loop is
    damped enough below V* and not above it; V* is the amplitude of an
    *unstable* limit cycle.  Found by bisection on log V of the spectral radius
    of the angle block.  Returns ``inf`` when stable even at ``hi`` and 0 when
    unstable even at ``lo``.
    """
    def rho(V):
        l2 = dataclasses.replace(lin, friction="coulomb", slip_speed=V)
        return spectral_radius(discrete_poles(params, gains, delay_in, delay_out, l2, mean_penetration, "angle"))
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
