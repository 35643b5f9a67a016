"""Typed, frozen views of a validated configuration, one per node section (no rclpy).

The cores read parameters through these dataclasses (``cfg.sim.contact.stiffness``)
rather than through string look-ups, so a reader and a type checker can follow a
parameter from ``config/pen_hand.yaml`` to its use.  Each field is the parameter
of the same dotted name in :data:`pen_common.core.schema.SCHEMA` (its unit,
range and source are there and in the YAML); :func:`build` fills a dataclass
from a validated section and a test checks that the fields cover the schema
exactly, key for key.

Why this file is over 350 lines: it is declarations only, one frozen dataclass per
parameter group with a unit comment per field; splitting it would scatter one schema.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar, get_type_hints

__all__ = [
    "Pen",
    "Finger",
    "Timing",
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
    "build",
    "field_keys",
]

T = TypeVar("T")


# ------------------------------------------------------------------ shared "/**"
@dataclass(frozen=True)
class Pen:
    """The pen (§2, Table 1): ``pen.*``."""

    length: float  # m, L
    width: float  # m, w
    mass: float  # kg, m_p
    inertia: float  # kg m^2, I_z,p
    end_radius: float  # m, rho: corner radius of the outline (0 flat ends, w/2 hemispherical caps) [A-pen-ends]


@dataclass(frozen=True)
class Finger:
    """One finger (§2, Table 1): ``finger.*``."""

    mass: float  # kg, m_f
    inertia: float  # kg m^2
    tip_radius: float  # m, d


@dataclass(frozen=True)
class Timing:
    """Integrator and sampling periods: ``timing.*``."""

    physics_step: float  # s
    sensor_period: float  # s, T_s (§4.1)
    control_period: float  # s
    locate_events: bool  # the contacts' mode switches located inside the step [A-events]


@dataclass(frozen=True)
class Base:
    """The wrist base (Table 1): ``base.*``."""

    inertia: float  # kg m^2


@dataclass(frozen=True)
class World:
    """What every node knows of the world: the ``/**`` section."""

    use_sim_time: bool
    gravity: float  # m/s^2
    pen: Pen
    finger: Finger
    base: Base
    timing: Timing


# ------------------------------------------------------------------ pen_sim
@dataclass(frozen=True)
class Contact:
    """Normal contact law, eqs 2.1-2.2: ``pen_sim.contact.*``."""

    stiffness: float  # N/m^a, k
    exponent: float  # a
    restitution: float  # epsilon
    beta_from_restitution: bool
    inverse_restitution: float  # beta when not derived
    approach_speed_floor: float  # m/s
    approach_speed_memory: str  # per_event or per_compression: when δ̇₋ of eq 2.2 is taken [A-approach-memory]


@dataclass(frozen=True)
class Friction:
    """Stick/slip friction, eqs 2.3-2.6: ``pen_sim.friction.*``."""

    enabled: bool
    mu_static: float
    mu_dynamic: float
    stick_stiffness: float  # N/m, K_s
    stick_damping: float  # s/m, eta
    smoothing: float  # 1/m, gamma
    damping_exponent_max: float
    stick_velocity: float  # m/s, v_lim
    restick: str  # after_reversal or at_once: sticking again after a break-away below v_lim [A-restick]


@dataclass(frozen=True)
class Servo:
    """The hand's joint servo, eq 5.1: ``pen_sim.hand.servo.*``."""

    center_stiffness: float  # N/m, K_p,f
    center_damping: float  # N s/m, K_d,f
    finger_damping: float  # N s/m, K_v,f
    center_ref: float  # m, r_r


@dataclass(frozen=True)
class EffortLimit:
    """What the hand's driver accepts: ``pen_sim.hand.effort_limit.*`` [A-effort-limit]."""

    wrist: float  # N m, largest |T|
    finger: float  # N, largest |F|, |F'|


@dataclass(frozen=True)
class Latency:
    """A channel's latency in whole sensor periods, fixed or drawn per sample (§7.2).

    Its keys join the field name with ``_`` (``delay_samples``, ``delay_jitter``, ...).
    """

    samples: int  # the fixed part [sensor periods]
    jitter: str  # none | uniform | histogram
    jitter_max_samples: int  # uniform: 0..this many extra periods
    histogram: tuple  # histogram: weight of 0, 1, 2, ... extra periods
    seed: int


@dataclass(frozen=True)
class Hand:
    """The hand as the simulator drives it: ``pen_sim.hand.*``."""

    locked: bool
    servo: Servo
    effort_limit: EffortLimit
    command_delay: Latency  # keys hand.command_delay_*
    command_playout: str  # newest | adaptive [A-playout]
    command_playout_window: float  # s
    command_playout_quantile: float  # (0, 1]
    realtime_playout_min: float  # s


@dataclass(frozen=True)
class Initial:
    """State at t = 0: ``pen_sim.initial.*``."""

    pen_x: float
    pen_y: float
    pen_angle: float
    wrist_angle: float
    finger_upper: float
    finger_lower: float


@dataclass(frozen=True)
class Lost:
    """When the pen counts as lost: ``pen_sim.lost.*``."""

    max_distance: float  # m
    max_no_contact_time: float  # s


@dataclass(frozen=True)
class SimParams:
    """Everything ``pen_sim`` reads (``/**`` + ``pen_sim``)."""

    world: World
    contact: Contact
    friction: Friction
    hand: Hand
    initial: Initial
    lost: Lost
    beta: float  # derived: beta of eq 2.2 actually used


# ------------------------------------------------------------------ pen_sensors
@dataclass(frozen=True)
class Noise:
    """Gaussian sensor noise, standard deviations: ``pen_sensors.noise.*``."""

    seed: int
    angle: float
    angle_rate: float
    force: float
    position: float
    velocity: float
    wrist_angle: float
    wrist_rate: float


@dataclass(frozen=True)
class Quantization:
    """Quantisation steps (0: none): ``pen_sensors.quantization.*``."""

    angle: float
    force: float
    position: float


@dataclass(frozen=True)
class SensorParams:
    """Everything ``pen_sensors`` reads."""

    world: World
    force_threshold: float  # N
    noise: Noise
    quantization: Quantization
    delay: Latency  # keys delay_*


# ------------------------------------------------------------------ pen_estimator
@dataclass(frozen=True)
class EstimatorParams:
    """Everything ``pen_estimator`` reads."""

    world: World
    min_force_difference: float  # N
    acceleration_instant: str  # "end" (eq 4.3 at t_k, the study) or "midpoint" (at t_k - T_s/2)
    hold_offset_when_unsolvable: bool  # eq 4.12 unsolvable: hold M's offset along the pen, not ŝ'/the clamp


# ------------------------------------------------------------------ pen_controller
@dataclass(frozen=True)
class Grasp:
    """Eq 5.3: ``pen_controller.grasp.*``."""

    penetration_ref: float  # m, delta_r
    gain: float  # N/m, K_p,delta


@dataclass(frozen=True)
class Manipulation:
    """Eq 5.10: ``pen_controller.manipulation.*``."""

    stiffness: float  # N m/rad, K_T
    damping: float  # N m s/rad, D_T


@dataclass(frozen=True)
class Reference:
    """q_r = A sin(omega t), §5.4: ``pen_controller.reference.*``."""

    amplitude: float  # rad
    frequency: float  # rad/s


@dataclass(frozen=True)
class FingerServo:
    """Eq 5.1 run by the controller (timing study only): ``pen_controller.finger_servo.*``."""

    enabled: bool
    center_stiffness: float
    center_damping: float
    finger_damping: float


@dataclass(frozen=True)
class Predictive:
    """The delay-tolerant controller's gains and assumptions: ``pen_controller.predictive.*``
    (their derivation: :class:`pen_controller_node.core.predictive.PredictiveGains`)."""

    mu_dynamic: float  # assumed dynamic friction coefficient μ_d (eq 5.5)
    squeeze_factor: float  # σ: safety factor on eq 5.5's normal force
    contact_stiffness: float  # N/m^a, k of eq 2.1 (assumed)
    contact_exponent: float  # a of eq 2.1 (assumed)
    grasp_gain: float  # N/m, K_g: penetration correction
    motor_latency: float  # s, τ_m: assumed outbound latency
    hold_lead: float  # λ: fraction of the control period added for the hold
    stiffness: float  # N m/rad, K_T (eq 5.10, calibrated)
    damping: float  # N m s/rad, D_T (eq 5.10, calibrated)
    wrist_damping: float  # N m s/rad, D_θ on the predicted wrist rate
    wrist_stiffness: float  # N m/rad, K_θ on the predicted wrist angle
    wrist_ratio: float  # ρ: the wrist damping acts on θ̇_p - ρ q̇_r(t*)
    coupling_damping: float  # N m s/rad, c_c of the forward model
    coupling_scale: float  # multiplier on the eq 6.6 rolling stiffness k_c
    ramp_time: float  # s, the reference amplitude rises smoothly from 0 over this (0: none)
    latency_search: float  # s, identify τ_m online among 0, T_s, ... up to this (0: off, use τ_m)
    latency_memory: float  # s, time constant of the identifier's error average
    latency_warmup: float  # s, the prior τ_m is used until this much data has been seen
    rate_filter: float  # s, low-pass time constant on the sensed rates (0: off)
    max_horizon: float  # s, longest prediction
    model_step: float  # s, forward-model integration step
    max_squeeze: float  # N, bound on the closing force per finger


@dataclass(frozen=True)
class ControllerParams:
    """Everything ``pen_controller`` reads."""

    world: World
    kind: str
    grasp: Grasp
    manipulation: Manipulation
    reference: Reference
    finger_servo: FingerServo
    predictive: Predictive


@dataclass(frozen=True)
class RunParams:
    """What a run is: ``pen_hand.*``."""

    world: World
    duration: float  # s


# ------------------------------------------------------------------ building
def build(cls: type[T], values: Mapping[str, Any], prefix: str = "", derived: Mapping[str, Any] | None = None) -> T:
    """Fill dataclass ``cls`` from flat dotted ``values`` (``prefix + field``, nested by ``.``).

    A field whose type is itself a dataclass is built from the keys under its
    name; :class:`World` is built from the unprefixed shared keys; a field of
    :class:`SimParams` named ``beta`` comes from ``derived["contact.beta"]``.
    """
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        kind: Any = hints[f.name]
        if kind is World:
            kwargs[f.name] = build(World, values, "", derived)
        elif cls is SimParams and f.name == "beta":
            kwargs[f.name] = float((derived or {})["contact.beta"])
        elif isinstance(kind, type) and dataclasses.is_dataclass(kind):
            sep = "_" if kind is Latency else "."
            kwargs[f.name] = build(kind, values, f"{prefix}{f.name}{sep}", derived)
        else:
            value = values[f"{prefix}{f.name}"]
            kwargs[f.name] = tuple(value) if kind is tuple else value
    return cls(**kwargs)


def field_keys(cls: type, prefix: str = "") -> list[str]:
    """The dotted parameter keys a dataclass reads (the shared ``/**`` keys excluded)."""
    hints = get_type_hints(cls)
    out: list[str] = []
    for f in dataclasses.fields(cls):
        kind: Any = hints[f.name]
        if kind is World or (cls is SimParams and f.name == "beta"):
            continue
        if isinstance(kind, type) and dataclasses.is_dataclass(kind):
            out += field_keys(kind, f"{prefix}{f.name}{'_' if kind is Latency else '.'}")
        else:
            out.append(f"{prefix}{f.name}")
    return out
