"""The parameters, declared once: typed, frozen dataclasses, one per node section (no rclpy).

Each field is one parameter of ``config/pen_hand.yaml`` under the same dotted name
(``pen_sim.contact.stiffness`` is ``SimParams.contact.stiffness``, read by the cores as
``cfg.sim.contact.stiffness``).  Its declaration, :func:`~pen_common.core.spec.param` in the
field's metadata, says what it may be: unit, allowed range or choices, meaning with the
study's symbol and equation, source tag, and ``live=True`` when a running node accepts a
new value.  Everything else is derived from here: :data:`pen_common.core.schema.SCHEMA`
(the loader's checks), the nodes' ROS ``ParameterDescriptor``s and
docs/reference/parameters.md (``python -m pen_common.core.schema --markdown``).
Adding a parameter: a field here, its value in the YAML.

Every live parameter has a finite range: the parameter services are unauthenticated
(anyone on the domain may call them without SROS2), so the range is what a stranger can set.

Why this file is over 300 lines: it is declarations only, one frozen dataclass per
parameter group with one declaration per field; splitting it would scatter one schema.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar, cast, get_type_hints

from pen_common.core.spec import (
    ACCELERATION_INSTANTS,
    APPROACH_MEMORIES,
    CONTROL_RATES,
    CONTROLLER_KINDS,
    FEEDBACK_READINGS,
    GAIN_UNITS,
    JITTER_KINDS,
    PARAM,
    PLAYOUT_MODES,
    RESTICK_RULES,
    derived,
    group,
    param,
)

__all__ = [
    "Pen",
    "Finger",
    "Timing",
    "Base",
    "World",
    "Contact",
    "Friction",
    "Servo",
    "EffortLimit",
    "Hand",
    "Initial",
    "Lost",
    "SimParams",
    "Noise",
    "Quantization",
    "Latency",
    "SensorParams",
    "EstimatorParams",
    "Grasp",
    "Manipulation",
    "Reference",
    "FingerServo",
    "Predictive",
    "ControllerParams",
    "RunParams",
    "Runaway",
    "SECTION_CLASSES",
    "build",
    "field_keys",
    "declarations",
]

T = TypeVar("T")


# ------------------------------------------------------------------ shared "/**"
@dataclass(frozen=True)
class Pen:
    """The pen (§2, Table 1): ``pen.*``."""

    length: float = param("pen length", unit="m", lo=0.0, lo_open=True, source="[§2]")
    width: float = param("w, pen diameter", unit="m", lo=0.0, lo_open=True, source="[§2]")
    mass: float = param("m_p", unit="kg", lo=0.0, lo_open=True, source="[Table 1]")
    inertia: float = param("I_z,p about the pen's centre", unit="kg m^2", lo=0.0, lo_open=True, source="[Table 1]")
    end_radius: float = param(
        "rho: the pen's outline is the L x w rectangle with corners rounded by rho, <= w/2",
        unit="m",
        lo=0.0,
        source="[A-pen-ends] [§2]",
    )


@dataclass(frozen=True)
class Finger:
    """One finger (§2, Table 1): ``finger.*``."""

    mass: float = param("m_f, one finger", unit="kg", lo=0.0, lo_open=True, source="[Table 1]")
    inertia: float = param("finger inertia about its own z axis", unit="kg m^2", lo=0.0, source="[Table 1]")
    tip_radius: float = param("d, fingertip radius", unit="m", lo=0.0, lo_open=True, source="[§2]")


@dataclass(frozen=True)
class Timing:
    """Integrator and sampling periods: ``timing.*``."""

    physics_step: float = param(
        "fixed integrator step; also at most the integrator's stability bound, and refused when a run's "
        "physics would take over 10 min of wall time (docs/model.md, 'Speed')",
        unit="s",
        lo=0.0,
        lo_open=True,
        hi=1e-3,
        source="[A-step]",
    )
    sensor_period: float = param("T_s, sensor sampling period", unit="s", lo=0.0, lo_open=True, source="[§4.1]")
    control_period: float = param(
        "estimator and controller period", unit="s", lo=0.0, lo_open=True, source="[A-timing]"
    )
    locate_events: bool = param("locate the contacts' mode switches inside the physics step", source="[A-events]")


@dataclass(frozen=True)
class Base:
    """The wrist base (Table 1): ``base.*``."""

    inertia: float = param("wrist base inertia about z0", unit="kg m^2", lo=0.0, lo_open=True, source="[Table 1]")


@dataclass(frozen=True)
class World:
    """What every node knows of the world: the ``/**`` section."""

    #: true only: every stamp of the graph is sim time (a node on the wall clock stamped its commands some
    #: 1.8e12 ms away from the samples they answer); refused live as well (pen_common.ros.node_shell)
    use_sim_time: bool = param("ROS: follow /clock", choices=(True,), source="[ROS]")
    gravity: float = param("g, along -y", unit="m/s^2", lo=0.0, source="[§2.1]")
    pen: Pen = group()
    finger: Finger = group()
    base: Base = group()
    timing: Timing = group()


# ------------------------------------------------------------------ pen_sim
@dataclass(frozen=True)
class Contact:
    """Normal contact law, eqs 2.1-2.2: ``pen_sim.contact.*``."""

    stiffness: float = param("k of eq 2.2", unit="N/m^a", lo=0.0, lo_open=True, source="[§2.2.1]")
    exponent: float = param("a of eq 2.1", lo=1.0, hi=3.0, source="[A-exponent]")
    restitution: float = param(
        "epsilon of eq 2.2", lo=0.0, lo_open=True, hi=1.0, source="[A-restitution] [A-front] [A-calibrated]"
    )
    beta_from_restitution: bool = param("derive beta from epsilon (Hunt-Crossley energy balance)", source="[A-beta]")
    inverse_restitution: float = param("beta of eq 2.2 when not derived", lo=0.0, source="[eq 2.2]")
    approach_speed_floor: float = param(
        "lower bound of delta_dot_minus in eq 2.2", unit="m/s", lo=0.0, lo_open=True, source="[A-approach-floor]"
    )
    approach_speed_memory: str = param(
        "delta_dot_minus of eq 2.2: per contact event or per compression",
        choices=APPROACH_MEMORIES,
        source="[A-approach-memory]",
    )


@dataclass(frozen=True)
class Friction:
    """Stick/slip friction, eqs 2.3-2.6: ``pen_sim.friction.*``."""

    enabled: bool = param("friction on (eqs 2.3-2.6) or frictionless", source="[§2.2.2]")
    mu_static: float = param(
        "mu_s, adhesion -> sliding threshold", lo=0.0, source="[§2.2.2] [A-front] [A-mu-static] [A-calibrated]"
    )
    mu_dynamic: float = param("mu_d of eq 2.5", lo=0.0, source="[A-mu-dynamic]")
    stick_stiffness: float = param(
        "K_s of eq 2.3", unit="N/m", lo=0.0, lo_open=True, source="[A-stick-stiffness] [A-front] [A-calibrated]"
    )
    stick_damping: float = param(
        "eta of eq 2.3", unit="s/m", lo=0.0, source="[A-stick-damping] [A-front] [A-calibrated]"
    )
    smoothing: float = param(
        "gamma of eq 2.3", unit="1/m", lo=0.0, lo_open=True, source="[A-smoothing] [A-front] [A-calibrated]"
    )
    damping_exponent_max: float = param("bound on the exponent of eq 2.3", lo=0.0, source="[A-exp-bound]")
    stick_velocity: float = param(
        "v_lim, sliding -> adhesion", unit="m/s", lo=0.0, lo_open=True, source="[§2.2.2] [§2.2.2.2]"
    )
    restick: str = param(
        "after a break-away below v_lim, stick again once the slip reverses or passes v_lim "
        "(after_reversal) or at once (at_once, Fig 2.3 literally)",
        choices=RESTICK_RULES,
        source="[A-restick]",
    )


@dataclass(frozen=True)
class Servo:
    """The hand's joint servo, eq 5.1: ``pen_sim.hand.servo.*``."""

    center_stiffness: float = param("K_p,f of eq 5.1", unit="N/m", lo=0.0, source="[eq 5.2]")
    center_damping: float = param("K_d,f of eq 5.1", unit="N s/m", lo=0.0, source="[§5.1]")
    finger_damping: float = param("K_v,f of eq 5.1", unit="N s/m", lo=0.0, source="[§5.1]")
    center_ref: float = param("r_r of eq 5.1", unit="m", lo=-0.05, hi=0.05, source="[§5.1]")


@dataclass(frozen=True)
class EffortLimit:
    """What the hand's driver accepts: ``pen_sim.hand.effort_limit.*`` [A-effort-limit]."""

    wrist: float = param(
        "largest |T| the hand's driver accepts", unit="N m", lo=0.0, lo_open=True, source="[A-effort-limit]"
    )
    finger: float = param(
        "largest |F|, |F'| the hand's driver accepts", unit="N", lo=0.0, lo_open=True, source="[A-effort-limit]"
    )


@dataclass(frozen=True)
class Latency:
    """A channel's latency in whole sensor periods, fixed or drawn per sample (§7.2).

    Its keys join the field name with ``_`` (``delay_samples``, ``delay_jitter``, ...).
    """

    samples: int = param("{way} delay in whole sensor periods", lo=0, hi=1000, source="[§7.2]")
    jitter: str = param(
        "extra {way} delay drawn per sample: none, uniform or histogram", choices=JITTER_KINDS, source="[A-jitter]"
    )
    jitter_max_samples: int = param(
        "uniform jitter: 0..this many extra sensor periods", lo=0, hi=1000, source="[A-jitter]"
    )
    histogram: tuple[float, ...] = param("histogram jitter: weight of 0, 1, 2, ... extra periods", source="[A-jitter]")
    seed: int = param("random seed of the {way} jitter draws", lo=0, hi=2**31 - 1, source="[A-jitter]")


@dataclass(frozen=True)
class Hand:
    """The hand as the simulator drives it: ``pen_sim.hand.*``."""

    locked: bool = param("wrist and fingers held still", source="[§4.3]")
    servo: Servo = group()
    effort_limit: EffortLimit = group()
    command_delay: Latency = group(sep="_", way="outbound (motor)")
    command_playout: str = param(
        "which arrived command the hand applies: the newest, or each at its stamp + the largest recent age (a jitter buffer)",
        choices=PLAYOUT_MODES,
        source="[A-playout]",
    )
    command_playout_window: float = param(
        "age history of the adaptive playout", unit="s", lo=0.0, lo_open=True, source="[A-playout]"
    )
    realtime_playout_min: float = param(
        "real time only: the hand applies no command sooner than this after its stamp (a fixed jitter buffer for the pipeline's stalls)",
        unit="s",
        lo=0.0,
        source="[A-playout]",
    )
    command_playout_quantile: float = param(
        "quantile of the recent ages the adaptive playout waits for (1: the largest)",
        lo=0.0,
        lo_open=True,
        hi=1.0,
        source="[A-playout]",
    )


@dataclass(frozen=True)
class Initial:
    """State at t = 0: ``pen_sim.initial.*``."""

    pen_x: float = param("pen centre x at t=0", unit="m", lo=-0.2, hi=0.2, source="[§5.4]")
    pen_y: float = param("pen centre y at t=0", unit="m", lo=-0.2, hi=0.2, source="[§5.4]")
    pen_angle: float = param("q at t=0", unit="rad", lo=-math.pi, hi=math.pi, source="[§5.4]")
    wrist_angle: float = param("theta at t=0", unit="rad", lo=-math.pi, hi=math.pi, source="[§5.4]")
    finger_upper: float = param("r at t=0, along +y2", unit="m", lo=0.0, lo_open=True, source="[A-initial]")
    finger_lower: float = param("r' at t=0, along -y2", unit="m", lo=0.0, lo_open=True, source="[A-r-prime]")


@dataclass(frozen=True)
class Lost:
    """When the pen counts as lost: ``pen_sim.lost.*``."""

    max_distance: float = param(
        "pen centre beyond this distance from z0 = lost", unit="m", lo=0.0, lo_open=True, source="[A-lost]"
    )
    max_no_contact_time: float = param("no contact this long = lost", unit="s", lo=0.0, lo_open=True, source="[A-lost]")


@dataclass(frozen=True)
class SimParams:
    """Everything ``pen_sim`` reads (``/**`` + ``pen_sim``)."""

    world: World = group()
    contact: Contact = group()
    friction: Friction = group()
    hand: Hand = group()
    initial: Initial = group()
    lost: Lost = group()
    beta: float = derived("β of eq 2.2 actually used: derived from ε, or inverse_restitution", key="contact.beta")


# ------------------------------------------------------------------ pen_sensors
@dataclass(frozen=True)
class Noise:
    """Gaussian sensor noise, standard deviations: ``pen_sensors.noise.*``."""

    seed: int = param("random seed of the sensor noise", lo=0, hi=2**31 - 1, source="[A-noise]")
    angle: float = param("std of alpha noise", unit="rad", lo=0.0, source="[A-noise]")
    angle_rate: float = param("std of alpha_dot noise", unit="rad/s", lo=0.0, source="[A-noise]")
    force: float = param("std of each force component", unit="N", lo=0.0, source="[A-noise]")
    position: float = param("std of r, r' noise", unit="m", lo=0.0, source="[A-noise]")
    velocity: float = param("std of r_dot, r'_dot noise", unit="m/s", lo=0.0, source="[A-noise]")
    wrist_angle: float = param("std of theta noise", unit="rad", lo=0.0, source="[A-noise]")
    wrist_rate: float = param("std of theta_dot noise", unit="rad/s", lo=0.0, source="[A-noise]")


@dataclass(frozen=True)
class Quantization:
    """Quantisation steps (0: none): ``pen_sensors.quantization.*``."""

    angle: float = param("quantisation step of angles", unit="rad", lo=0.0, source="[A-noise]")
    force: float = param("quantisation step of forces", unit="N", lo=0.0, source="[A-noise]")
    position: float = param("quantisation step of positions", unit="m", lo=0.0, source="[A-noise]")


@dataclass(frozen=True)
class SensorParams:
    """Everything ``pen_sensors`` reads."""

    world: World = group()
    force_threshold: float = param("F_n above which a contact is felt", unit="N", lo=0.0, source="[§4]")
    noise: Noise = group()
    quantization: Quantization = group()
    delay: Latency = group(sep="_", way="inbound (sensory)")


# ------------------------------------------------------------------ pen_estimator
@dataclass(frozen=True)
class EstimatorParams:
    """Everything ``pen_estimator`` reads."""

    world: World = group()
    min_force_difference: float = param(
        "|F_n - F_n'| below which eq 4.12 is held", unit="N", lo=0.0, lo_open=True, source="[A-symmetric-grasp]"
    )
    acceleration_instant: str = param(
        "the instant eq 4.3's q̈ stands for: t_k (end, the study) or t_k - T_s/2 (midpoint: eq 4.10 solved with the mean of this and the previous sample's forces and angle)",
        choices=ACCELERATION_INSTANTS,
        source="[A-estimator-midpoint] [eq 4.3]",
    )
    hold_offset_when_unsolvable: bool = param(
        "eq 4.12 unsolvable or off the pen: hold M's last offset along the pen (true) instead of holding ŝ' and clamping at ±L/2 (false,)",
        source="[A-symmetric-grasp] [A-estimator-midpoint]",
    )


# ------------------------------------------------------------------ pen_controller
@dataclass(frozen=True)
class Grasp:
    """Eq 5.3: ``pen_controller.grasp.*``.

    Live, so bounded (docs/model.md, "Live parameters"): δ_r at most 1 mm (12.5x the study's
    8e-5 m, an eighth of the pen's width); K_p,δ at most 1e5 N/m (38x the study's 2630 N/m;
    the widest sweep, scripts/timing_table.py, reaches 8x).
    """

    penetration_ref: float = param("delta_r of eq 5.3", unit="m", lo=0.0, hi=1e-3, source="[eq 5.3] [§5.2]", live=True)
    gain: float = param("K_p,delta of eq 5.3", unit="N/m", lo=0.0, hi=1e5, source="[eq 5.7]", live=True)


@dataclass(frozen=True)
class Manipulation:
    """Eq 5.10: ``pen_controller.manipulation.*``.

    Live, so bounded (docs/model.md, "Live parameters"): K_T at most 100 N m/rad (10x the
    study's 10, which loses the pen in 0.13 s), D_T at most 1 N m s/rad (at ω = 19 rad/s,
    A = 0.7 rad it asks 13 N m, beyond the wrist's effort limit of 10 N m).
    """

    stiffness: float = param(
        "K_T of eq 5.10 (in manipulation.gain_units)",
        unit="N m/rad",
        lo=0.0,
        hi=100.0,
        source="[A-KT] [A-front] [A-calibrated]",
        live=True,
    )
    damping: float = param(
        "D_T of eq 5.10 (in manipulation.gain_units)",
        unit="N m s/rad",
        lo=0.0,
        hi=1.0,
        source="[A-front] [A-KT] [A-calibrated]",
        live=True,
    )
    # readings of eq 5.10 [A-readings]; the defaults are the literal reading
    feedback: str = param(
        "what eq 5.10 feeds back: pen (q̂, q̂̇; the study's text), wrist (θ̂, θ̂̇: a collocated servo) "
        "or blend (w q̂ + (1 - w) θ̂, w = manipulation.blend_weight)",
        choices=FEEDBACK_READINGS,
        source="[A-readings]",
    )
    blend_weight: float = param(
        "w: weight of the pen angle q̂ when feedback = blend (1: pen, 0: wrist)", lo=0.0, hi=1.0, source="[A-readings]"
    )
    rate_reference: bool = param(
        "true: D_T acts on q̇_r minus the fed-back rate (eq 5.10 as written); false: on minus the "
        "fed-back rate alone (T = K_T (q_r - θ̂) - D_T θ̂̇ for wrist, a plain PD servo)",
        source="[A-readings]",
    )
    gain_units: str = param(
        "unit of the values of K_T and D_T: N_m_per_rad (SI, as written) or N_mm_per_rad "
        "(the values times 1e-3 in SI; the study's K_T = 10 is then 0.01 N m/rad)",
        choices=GAIN_UNITS,
        source="[A-readings]",
    )
    rate: str = param(
        "sampled: eqs 5.3 and 5.10 once per control period, held; continuous: re-evaluated at every "
        "physics step on the latest sample (in-process runner only; the node graph refuses it)",
        choices=CONTROL_RATES,
        source="[A-readings]",
    )


@dataclass(frozen=True)
class Reference:
    """q_r = A sin(omega t), §5.4: ``pen_controller.reference.*`` (live: A up to 3 rad, ω up to 1000 rad/s)."""

    amplitude: float = param("A of q_r = A sin(omega t)", unit="rad", lo=0.0, hi=3.0, source="[§5.4]", live=True)
    frequency: float = param("omega of q_r", unit="rad/s", lo=0.0, hi=1000.0, source="[§5.4]", live=True)


@dataclass(frozen=True)
class FingerServo:
    """Eq 5.1 run by the controller (timing study only): ``pen_controller.finger_servo.*``."""

    enabled: bool = param(
        "run eq 5.1 in the controller at the control period (timing study only; normally the hand runs it)",
        source="[A-timing]",
    )
    center_stiffness: float = param("K_p,f of eq 5.1 when run by the controller", unit="N/m", lo=0.0, source="[eq 5.2]")
    center_damping: float = param("K_d,f of eq 5.1 when run by the controller", unit="N s/m", lo=0.0, source="[§5.1]")
    finger_damping: float = param("K_v,f of eq 5.1 when run by the controller", unit="N s/m", lo=0.0, source="[§5.1]")


@dataclass(frozen=True)
class Predictive:
    """The delay-tolerant controller's gains and assumptions: ``pen_controller.predictive.*``
    (their derivation: :class:`pen_controller_node.core.predictive.PredictiveGains`)."""

    mu_dynamic: float = param(
        "assumed dynamic friction coefficient μ_d the squeeze is sized for (eq 5.5)",
        lo=0.0,
        lo_open=True,
        source="[A-predictive]",
    )
    squeeze_factor: float = param(
        "σ: safety factor on eq 5.5's normal force", lo=0.0, lo_open=True, source="[A-predictive]"
    )
    contact_stiffness: float = param(
        "k of eq 2.1 the controller assumes", unit="N/m^a", lo=0.0, lo_open=True, source="[A-predictive]"
    )
    contact_exponent: float = param("a of eq 2.1 the controller assumes", lo=1.0, hi=3.0, source="[A-predictive]")
    grasp_gain: float = param("K_g: penetration correction", unit="N/m", lo=0.0, source="[A-predictive]")
    motor_latency: float = param("τ_m: assumed outbound latency", unit="s", lo=0.0, source="[A-predictive]")
    hold_lead: float = param(
        "λ: fraction of the control period added for the hold", lo=0.0, hi=1.0, source="[A-predictive]"
    )
    stiffness: float = param("K_T (eq 5.10, calibrated)", unit="N m/rad", lo=0.0, source="[A-predictive]")
    damping: float = param("D_T (eq 5.10, calibrated)", unit="N m s/rad", lo=0.0, source="[A-predictive]")
    wrist_damping: float = param("D_θ on the predicted wrist rate", unit="N m s/rad", lo=0.0, source="[A-predictive]")
    wrist_stiffness: float = param("K_θ on the predicted wrist angle", unit="N m/rad", lo=0.0, source="[A-predictive]")
    wrist_ratio: float = param("ρ: the wrist damping acts on θ̇_p - ρ q̇_r(t*)", lo=0.0, hi=1.0, source="[A-predictive]")
    coupling_damping: float = param("c_c of the forward model", unit="N m s/rad", lo=0.0, source="[A-predictive]")
    coupling_scale: float = param("multiplier on the eq 6.6 rolling stiffness k_c", lo=0.0, source="[A-predictive]")
    ramp_time: float = param(
        "the reference amplitude rises smoothly from 0 over this (0: none)", unit="s", lo=0.0, source="[A-predictive]"
    )
    latency_search: float = param(
        "identify τ_m online among 0, T_s, ... up to this (0: off, use τ_m)", unit="s", lo=0.0, source="[A-predictive]"
    )
    latency_memory: float = param(
        "time constant of the identifier's error average", unit="s", lo=0.0, lo_open=True, source="[A-predictive]"
    )
    latency_warmup: float = param(
        "the prior τ_m is used until this much data has been seen", unit="s", lo=0.0, source="[A-predictive]"
    )
    rate_filter: float = param(
        "low-pass time constant on the sensed rates (0: off)", unit="s", lo=0.0, source="[A-predictive]"
    )
    max_horizon: float = param("longest prediction", unit="s", lo=0.0, lo_open=True, source="[A-predictive]")
    model_step: float = param("forward-model integration step", unit="s", lo=0.0, lo_open=True, source="[A-predictive]")
    max_squeeze: float = param("bound on the closing force per finger", unit="N", lo=0.0, source="[A-predictive]")


@dataclass(frozen=True)
class ControllerParams:
    """Everything ``pen_controller`` reads."""

    world: World = group()
    kind: str = param(
        "which controller: the study's (eqs 5.3, 5.10) or the delay-tolerant one",
        choices=CONTROLLER_KINDS,
        source="[A-predictive]",
    )
    grasp: Grasp = group()
    manipulation: Manipulation = group()
    reference: Reference = group()
    finger_servo: FingerServo = group()
    predictive: Predictive = group()


@dataclass(frozen=True)
class Runaway:
    """When a run's state ran away (a numerical or a control runaway, not a result): ``pen_hand.runaway.*``.

    Checked on the recorded trajectory after the run (docs/model.md, [A-runaway]); a run beyond
    either bound is reported as a runaway, not as "pen kept".
    """

    max_pen_angle: float = param(
        "|q| beyond this = a runaway (a full turn: no grasp of the study turns the pen that far)",
        unit="rad",
        lo=0.0,
        lo_open=True,
        source="[A-runaway]",
    )
    max_wrist_speed: float = param(
        "|θ̇| beyond this = a runaway (7.5x the default run's 13.2 rad/s)",
        unit="rad/s",
        lo=0.0,
        lo_open=True,
        source="[A-runaway]",
    )


@dataclass(frozen=True)
class RunParams:
    """What a run is: ``pen_hand.*``."""

    world: World = group()
    duration: float = param("simulated seconds per run", unit="s", lo=0.0, lo_open=True, hi=3600.0, source="[§6.2]")
    runaway: Runaway = group()


#: the dataclass of each section of the parameter file ("/**": what every node shares)
SECTION_CLASSES: dict[str, type] = {
    "/**": World,
    "pen_sim": SimParams,
    "pen_sensors": SensorParams,
    "pen_estimator": EstimatorParams,
    "pen_controller": ControllerParams,
    "pen_hand": RunParams,
}


# ------------------------------------------------------------------ walking the declarations
def _meta(f: dataclasses.Field) -> Any:
    return f.metadata.get(PARAM)


def _is_group(kind: Any) -> bool:
    return isinstance(kind, type) and dataclasses.is_dataclass(kind)


def declarations(cls: type, prefix: str = "", fill: Mapping[str, str] | None = None):
    """``(key, field type, declaration)`` of every parameter ``cls`` reads, in field order
    (the shared :class:`World` of a node's section and derived values excluded).

    The declaration is the field's :class:`~pen_common.core.spec.Spec` as written (its
    ``kind`` still empty), with the group's ``{name}`` placeholders of its doc filled.
    """
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        kind: Any = hints[f.name]
        meta = _meta(f)
        if meta is None:
            raise TypeError(f"{cls.__name__}.{f.name}: declare it with param(), group() or derived()")
        if isinstance(meta, dict) and meta.get("derived"):
            continue
        if _is_group(kind):
            if kind is World:
                continue  # a node's section holds the shared keys under "/**"
            yield from declarations(kind, f"{prefix}{f.name}{meta['sep']}", {**(fill or {}), **meta["fill"]})
        else:
            spec = meta if not fill else dataclasses.replace(meta, doc=meta.doc.format(**fill))
            yield f"{prefix}{f.name}", kind, spec


@functools.cache
def _build_plan(cls: type) -> tuple[tuple[str, str, Any], ...]:
    """``(field name, how, what)`` for each field of ``cls``, in field order, resolved once per class.

    Why a cache: :func:`build` runs for every typed section of every configuration (a sweep
    builds one configuration per frequency) and ``get_type_hints`` re-evaluates every
    annotation string each time, which cost more than the values' checks.  ``how`` is
    ``derived`` (``what``: its dotted key), ``world``, ``group`` (``what``: (type, separator))
    or ``value`` (``what``: True when the field is a tuple).
    """
    hints = get_type_hints(cls)
    plan: list[tuple[str, str, Any]] = []
    for f in dataclasses.fields(cls):
        kind: Any = hints[f.name]
        meta = _meta(f)
        if isinstance(meta, dict) and meta.get("derived"):
            plan.append((f.name, "derived", meta["key"]))
        elif kind is World:
            plan.append((f.name, "world", None))
        elif _is_group(kind):
            plan.append((f.name, "group", (kind, meta["sep"])))
        else:
            plan.append((f.name, "value", typing.get_origin(kind) is tuple))
    return tuple(plan)


def build(cls: type[T], values: Mapping[str, Any], prefix: str = "", derived: Mapping[str, Any] | None = None) -> T:
    """Fill dataclass ``cls`` from flat dotted ``values`` (``prefix + field``, nested by its group's separator).

    :class:`World` is built from the unprefixed shared keys; a :func:`derived` field
    comes from ``derived`` under its dotted name (``SimParams.beta``: ``"contact.beta"``).
    """
    kwargs: dict[str, Any] = {}
    for name, how, what in _build_plan(cast(type, cls)):
        if how == "derived":
            kwargs[name] = float((derived or {})[what])
        elif how == "world":
            kwargs[name] = build(World, values, "", derived)
        elif how == "group":
            kwargs[name] = build(what[0], values, f"{prefix}{name}{what[1]}", derived)
        else:
            value = values[f"{prefix}{name}"]
            kwargs[name] = tuple(value) if what else value
    return cls(**kwargs)


def field_keys(cls: type, prefix: str = "") -> list[str]:
    """The dotted parameter keys a dataclass reads (the shared ``/**`` keys excluded)."""
    return [key for key, _, _ in declarations(cls, prefix)]
