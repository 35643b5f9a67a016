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

Modules
-------
The public names of the modules are importable from this package (the one
place callers import from); the state indices of :mod:`.layout` and the
building blocks the modules share (``zoh``, ``select_block``,
``closed_loop_matrices``) from their own modules:

* :mod:`~pen_lab.core.linear_model.layout`: state, measurement and input names and indices;
* :mod:`~pen_lab.core.linear_model.params`: :class:`LoopParameters`, :class:`Gains`,
  :class:`Linearisation`, :data:`IDEAL`;
* :mod:`~pen_lab.core.linear_model.operating`: the operating point, k_c, eq 6.6, I_w,
  the ideal characteristic polynomial;
* :mod:`~pen_lab.core.linear_model.continuous`: the continuous plant, its blocks, its poles;
* :mod:`~pen_lab.core.linear_model.discrete`: zero-order hold, delay buffers, discrete poles;
* :mod:`~pen_lab.core.linear_model.margins`: delay margins and crossovers;
* :mod:`~pen_lab.core.linear_model.response`: reference response, ω sensitivity,
  critical slip speed.
"""

from __future__ import annotations

from pen_lab.core.linear_model.continuous import continuous_model, continuous_poles
from pen_lab.core.linear_model.discrete import (
    discrete_closed_loop,
    discrete_poles,
    most_unstable_pair,
    spectral_radius,
)
from pen_lab.core.linear_model.layout import INPUT_NAMES, MEASUREMENT_NAMES, STATE_NAMES
from pen_lab.core.linear_model.margins import (
    DelayMargin,
    delay_margin,
    loop_crossovers,
    loop_delay_margin_seconds,
)
from pen_lab.core.linear_model.operating import (
    OperatingPoint,
    eq66_frequency,
    ideal_characteristic_polynomial,
    operating_point,
    rolling_stiffness,
    wrist_inertia,
)
from pen_lab.core.linear_model.params import (
    DEFAULT_LINEARISATION,
    IDEAL,
    Gains,
    Linearisation,
    LoopCase,
    LoopParameters,
)
from pen_lab.core.linear_model.response import (
    critical_slip_speed,
    omega_sensitivity,
    reference_response,
)

__all__ = [
    "LoopParameters",
    "Gains",
    "Linearisation",
    "LoopCase",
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
    "DEFAULT_LINEARISATION",
    "wrist_inertia",
]
