"""Parameters of the linear loop model: plant and timing, controller gains, modelling choices.

:class:`LoopParameters` (physical and timing, SI), :class:`Gains` (eqs 5.3
and 5.10 plus optional extra terms, as the feedback matrix of
:data:`~pen_lab.core.linear_model.layout.MEASUREMENT_NAMES`),
:class:`Linearisation` (friction, damping and gravity choices; see the
package docstring), :data:`IDEAL`, the reviewer's ideal loop, and
:class:`LoopCase`, the one loop an analysis is asked about.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = [
    "LoopParameters",
    "Gains",
    "Linearisation",
    "IDEAL",
    "DEFAULT_LINEARISATION",
    "LoopCase",
]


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
            Its typed sections ``cfg.world``, ``cfg.sim`` (β: ``cfg.sim.beta``) and ``cfg.controller``.
            The control period must equal the sensor period (the model holds
            one command per sample).

        Returns
        -------
        LoopParameters
        """
        world, sim = cfg.world, cfg.sim
        ts, tc = float(world.timing.sensor_period), float(world.timing.control_period)
        if abs(tc - ts) > 1e-12:
            raise ValueError(f"linear model needs control_period == sensor_period (got {tc} vs {ts})")
        if bool(cfg.controller.finger_servo.enabled):
            raise ValueError("linear model assumes eq 5.1 in the hand (finger_servo.enabled false)")
        pen, finger, contact, friction, servo = world.pen, world.finger, sim.contact, sim.friction, sim.hand.servo
        return cls(
            pen_mass=float(pen.mass),
            pen_inertia=float(pen.inertia),
            pen_width=float(pen.width),
            finger_mass=float(finger.mass),
            finger_inertia=float(finger.inertia),
            tip_radius=float(finger.tip_radius),
            base_inertia=float(world.base.inertia),
            contact_stiffness=float(contact.stiffness),
            contact_exponent=float(contact.exponent),
            inverse_restitution=float(sim.beta),
            approach_speed=float(contact.approach_speed_floor),
            mu_dynamic=float(friction.mu_dynamic),
            mu_static=float(friction.mu_static),
            stick_stiffness=float(friction.stick_stiffness),
            servo_stiffness=float(servo.center_stiffness),
            servo_center_damping=float(servo.center_damping),
            servo_finger_damping=float(servo.finger_damping),
            gravity=float(world.gravity),
            sample_period=ts,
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
        """K_p,δ, δ_r, K_T, D_T of a :class:`pen_common.core.params.Config`, read as its controller reads
        them (``manipulation.gain_units``, ``feedback``, ``blend_weight`` [A-readings]); ``extra`` sets
        the others (``wrist_stiffness``, ``wrist_damping`` are added to what the reading gives).

        Eq 5.10's feedback ``K_T fb + D_T ḟb`` with ``fb = w q̂ + (1 - w) θ̂`` is ``w K_T`` on q and
        ``(1 - w) K_T`` on θ (the same for D_T): ``pen`` is w = 1, ``wrist`` w = 0.  Only the
        feedback is modelled; the reference path (``rate_reference``) does not move the poles.
        """
        from pen_controller_node.core.controller import GAIN_SCALE  # the controller's one table of units

        grasp, manipulation = cfg.controller.grasp, cfg.controller.manipulation
        scale = GAIN_SCALE[manipulation.gain_units]
        k_t, d_t = float(manipulation.stiffness) * scale, float(manipulation.damping) * scale
        w = {"pen": 1.0, "wrist": 0.0}.get(str(manipulation.feedback))
        if w is None:
            w = float(manipulation.blend_weight)
        extra = dict(extra)
        return cls(
            grasp_gain=float(grasp.gain),
            penetration_ref=float(grasp.penetration_ref),
            stiffness=w * k_t,
            damping=w * d_t,
            wrist_stiffness=(1.0 - w) * k_t + float(extra.pop("wrist_stiffness", 0.0)),
            wrist_damping=(1.0 - w) * d_t + float(extra.pop("wrist_damping", 0.0)),
            **extra,
        )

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

#: the default modelling choices, ``Linearisation()``: one shared (frozen) instance as every function's default.
DEFAULT_LINEARISATION = Linearisation()


@dataclass(frozen=True)
class LoopCase:
    """The loop one analysis is asked about: what every function of this package takes first.

    Attributes
    ----------
    params : LoopParameters
    gains : Gains
    lin : Linearisation
    mean_penetration : float, optional
        Impose δ̄ [m] (see :func:`~pen_lab.core.linear_model.operating.operating_point`).
    loop : {"both", "angle", "grasp"}
        Which block (a function that needs one block says which it uses).
    delay_in, delay_out : int
        Sensing and actuation delays [samples] of the sampled loop
        (:func:`~pen_lab.core.linear_model.discrete.discrete_closed_loop`).
    """

    params: LoopParameters
    gains: Gains
    lin: Linearisation = DEFAULT_LINEARISATION
    mean_penetration: float | None = None
    loop: str = "both"
    delay_in: int = 0
    delay_out: int = 0

    def replace(self, **changes) -> LoopCase:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)
