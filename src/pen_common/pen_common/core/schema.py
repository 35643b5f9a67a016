"""The parameter schema: what every parameter of every node may be (no rclpy).

The YAML file (``config/pen_hand.yaml``) is the single source of values; this
module is the single source of *what a value may be*: its type, unit, allowed
range and meaning, with the study's symbol and equation.  The loader
(:mod:`pen_common.core.params`), the typed sections
(:mod:`pen_common.core.sections`) and the nodes' ROS parameter descriptors
all read it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "SHARED",
    "NODES",
    "JITTER_KINDS",
    "PLAYOUT_MODES",
    "CONTROLLER_KINDS",
    "ACCELERATION_INSTANTS",
    "APPROACH_MEMORIES",
    "ConfigError",
    "Spec",
    "SCHEMA",
    "node_specs",
    "check_value",
]

SHARED = "/**"
NODES = ("pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand")
#: how a delay's extra samples are drawn per sample [A-jitter]
JITTER_KINDS = ("none", "uniform", "histogram")
#: how the hand picks the command to apply among those that arrived [A-playout]
PLAYOUT_MODES = ("newest", "adaptive")
#: the selectable controllers (``pen_controller.kind``)
CONTROLLER_KINDS = ("study", "predictive")
#: the instant eq 4.3's finite-difference q̈ is read at (``pen_estimator.acceleration_instant``)
ACCELERATION_INSTANTS = ("end", "midpoint")
#: when eq 2.2's δ̇₋ is taken (``pen_sim.contact.approach_speed_memory``) [A-approach-memory]
APPROACH_MEMORIES = ("per_event", "per_compression")
#: when a contact that broke away below v_lim may stick again (``pen_sim.friction.restick``) [A-restick]
RESTICK_RULES = ("after_reversal", "at_once")


class ConfigError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Spec:
    """What one parameter may be.

    Parameters
    ----------
    kind : {"float", "int", "bool", "str", "float_list"}
    unit : str
        SI unit, "" when dimensionless.
    lo, hi : float or None
        Allowed closed range; ``lo_open``/``hi_open`` make that end open.
    doc : str
        Meaning, with the study's symbol and equation.
    choices : tuple, optional
        Allowed values for strings.
    """

    kind: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    doc: str = ""
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()

    def allowed(self) -> str:
        """What is allowed, in words (the end of every error message about this parameter)."""
        if self.kind == "float_list":
            return f"a non-empty list of finite numbers >= 0 with a positive sum{' [' + self.unit + ']' if self.unit else ''}"
        if self.kind == "bool":
            return "true or false"
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        rng = " and ".join(parts)
        what = {"float": "a finite number", "int": "an integer", "str": "a string"}[self.kind]
        return f"{what}{' ' + rng if rng else ''}{' [' + self.unit + ']' if self.unit else ''}"


def _pos(unit: str, doc: str) -> Spec:
    return Spec("float", unit, 0.0, None, doc, lo_open=True)


def _nonneg(unit: str, doc: str) -> Spec:
    return Spec("float", unit, 0.0, None, doc)


# Every parameter of every section.  Keys are the dotted ROS parameter names.
SCHEMA: dict[str, dict[str, Spec]] = {
    SHARED: {
        "use_sim_time": Spec("bool", doc="ROS: follow /clock"),
        "gravity": _nonneg("m/s^2", "g, along -y [§2.1]"),
        "pen.length": _pos("m", "pen length [§2]"),
        "pen.width": _pos("m", "w, pen diameter [§2]"),
        "pen.mass": _pos("kg", "m_p [Table 1]"),
        "pen.inertia": _pos("kg m^2", "I_z,p about the pen's centre [Table 1]"),
        "pen.end_radius": _nonneg(
            "m", "rho: the pen's outline is the L x w rectangle with corners rounded by rho, <= w/2 [A-pen-ends]"
        ),
        "finger.mass": _pos("kg", "m_f, one finger [Table 1]"),
        "finger.inertia": _nonneg("kg m^2", "finger inertia about its own z axis [Table 1]"),
        "finger.tip_radius": _pos("m", "d, fingertip radius [§2]"),
        "base.inertia": _pos("kg m^2", "wrist base inertia about z0 [Table 1]"),
        "timing.physics_step": Spec("float", "s", 0.0, 1e-3, "fixed integrator step", lo_open=True),
        "timing.sensor_period": _pos("s", "T_s, sensor sampling period [§4.1]"),
        "timing.control_period": _pos("s", "estimator and controller period"),
        "timing.locate_events": Spec(
            "bool", doc="locate the contacts' mode switches inside the physics step [A-events]"
        ),
    },
    "pen_sim": {
        "contact.stiffness": _pos("N/m^a", "k of eq 2.2"),
        "contact.exponent": Spec("float", "", 1.0, 3.0, "a of eq 2.1"),
        "contact.restitution": Spec("float", "", 0.0, 1.0, "epsilon of eq 2.2", lo_open=True),
        "contact.beta_from_restitution": Spec("bool", doc="derive beta from epsilon (Hunt-Crossley energy balance)"),
        "contact.inverse_restitution": _nonneg("", "beta of eq 2.2 when not derived"),
        "contact.approach_speed_floor": _pos("m/s", "lower bound of delta_dot_minus in eq 2.2"),
        "contact.approach_speed_memory": Spec(
            "str",
            "",
            doc="delta_dot_minus of eq 2.2: per contact event or per compression [A-approach-memory]",
            choices=APPROACH_MEMORIES,
        ),
        "friction.enabled": Spec("bool", doc="friction on (eqs 2.3-2.6) or frictionless"),
        "friction.mu_static": _nonneg("", "mu_s, adhesion -> sliding threshold [§2.2.2]"),
        "friction.mu_dynamic": _nonneg("", "mu_d of eq 2.5"),
        "friction.stick_stiffness": _pos("N/m", "K_s of eq 2.3"),
        "friction.stick_damping": _nonneg("s/m", "eta of eq 2.3"),
        "friction.smoothing": _pos("1/m", "gamma of eq 2.3"),
        "friction.damping_exponent_max": _nonneg("", "bound on the exponent of eq 2.3"),
        "friction.stick_velocity": _pos("m/s", "v_lim, sliding -> adhesion [§2.2.2]"),
        "friction.restick": Spec(
            "str",
            "",
            doc="after a break-away below v_lim, stick again once the slip reverses or passes v_lim "
            "(after_reversal) or at once (at_once, Fig 2.3 literally) [A-restick]",
            choices=RESTICK_RULES,
        ),
        "hand.locked": Spec("bool", doc="wrist and fingers held still"),
        "hand.servo.center_stiffness": _nonneg("N/m", "K_p,f of eq 5.1"),
        "hand.servo.center_damping": _nonneg("N s/m", "K_d,f of eq 5.1"),
        "hand.servo.finger_damping": _nonneg("N s/m", "K_v,f of eq 5.1"),
        "hand.servo.center_ref": Spec("float", "m", -0.05, 0.05, "r_r of eq 5.1"),
        "hand.effort_limit.wrist": _pos("N m", "largest |T| the hand's driver accepts [A-effort-limit]"),
        "hand.effort_limit.finger": _pos("N", "largest |F|, |F'| the hand's driver accepts [A-effort-limit]"),
        "hand.command_delay_samples": Spec(
            "int", "", 0, 1000, "outbound delay in sensor periods (one command per sample) [§7.2]"
        ),
        "hand.command_delay_jitter": Spec(
            "str", "", doc="extra outbound delay drawn per command [A-jitter]", choices=JITTER_KINDS
        ),
        "hand.command_delay_jitter_max_samples": Spec(
            "int", "", 0, 1000, "uniform jitter: 0..this many extra sensor periods"
        ),
        "hand.command_delay_histogram": Spec(
            "float_list", "", doc="histogram jitter: weight of 0, 1, 2, ... extra periods"
        ),
        "hand.command_delay_seed": Spec("int", "", 0, 2**31 - 1, "random seed of the outbound jitter"),
        "hand.command_playout": Spec(
            "str",
            "",
            doc="which arrived command the hand applies: the newest, or each "
            "at its stamp + the largest recent age (a jitter buffer) [A-playout]",
            choices=PLAYOUT_MODES,
        ),
        "hand.command_playout_window": _pos("s", "age history of the adaptive playout [A-playout]"),
        "hand.realtime_playout_min": _nonneg(
            "s",
            "real time only: the hand applies no command sooner than this "
            "after its stamp (a fixed jitter buffer for the pipeline's stalls) "
            "[A-playout]",
        ),
        "hand.command_playout_quantile": Spec(
            "float",
            "",
            0.0,
            1.0,
            "quantile of the recent ages the adaptive playout waits for (1: the largest) [A-playout]",
            lo_open=True,
        ),
        "initial.pen_x": Spec("float", "m", -0.2, 0.2, "pen centre x at t=0"),
        "initial.pen_y": Spec("float", "m", -0.2, 0.2, "pen centre y at t=0"),
        "initial.pen_angle": Spec("float", "rad", -math.pi, math.pi, "q at t=0"),
        "initial.wrist_angle": Spec("float", "rad", -math.pi, math.pi, "theta at t=0"),
        "initial.finger_upper": _pos("m", "r at t=0, along +y2"),
        "initial.finger_lower": _pos("m", "r' at t=0, along -y2"),
        "lost.max_distance": _pos("m", "pen centre beyond this distance from z0 = lost"),
        "lost.max_no_contact_time": _pos("s", "no contact this long = lost"),
    },
    "pen_sensors": {
        "force_threshold": _nonneg("N", "F_n above which a contact is felt [§4]"),
        "noise.seed": Spec("int", "", 0, 2**31 - 1, "random seed of the sensor noise"),
        "noise.angle": _nonneg("rad", "std of alpha noise"),
        "noise.angle_rate": _nonneg("rad/s", "std of alpha_dot noise"),
        "noise.force": _nonneg("N", "std of each force component"),
        "noise.position": _nonneg("m", "std of r, r' noise"),
        "noise.velocity": _nonneg("m/s", "std of r_dot, r'_dot noise"),
        "noise.wrist_angle": _nonneg("rad", "std of theta noise"),
        "noise.wrist_rate": _nonneg("rad/s", "std of theta_dot noise"),
        "quantization.angle": _nonneg("rad", "quantisation step of angles"),
        "quantization.force": _nonneg("N", "quantisation step of forces"),
        "quantization.position": _nonneg("m", "quantisation step of positions"),
        "delay_samples": Spec("int", "", 0, 1000, "inbound delay in sensor periods [§7.2]"),
        "delay_jitter": Spec("str", "", doc="extra inbound delay drawn per sample [A-jitter]", choices=JITTER_KINDS),
        "delay_jitter_max_samples": Spec("int", "", 0, 1000, "uniform jitter: 0..this many extra sensor periods"),
        "delay_histogram": Spec("float_list", "", doc="histogram jitter: weight of 0, 1, 2, ... extra periods"),
        "delay_seed": Spec("int", "", 0, 2**31 - 1, "random seed of the inbound jitter"),
    },
    "pen_estimator": {
        "min_force_difference": _pos("N", "|F_n - F_n'| below which eq 4.12 is held"),
        "acceleration_instant": Spec(
            "str",
            "",
            doc="the instant eq 4.3's q̈ stands for: t_k (end, the study) or t_k - T_s/2 (midpoint: eq 4.10 "
            "solved with the mean of this and the previous sample's forces and angle) [A-estimator-midpoint]",
            choices=ACCELERATION_INSTANTS,
        ),
        "hold_offset_when_unsolvable": Spec(
            "bool",
            doc="eq 4.12 unsolvable or off the pen: hold M's last offset along the pen (true) instead of "
            "holding ŝ' and clamping at ±L/2 (false, [A-symmetric-grasp]) [A-estimator-midpoint]",
        ),
    },
    "pen_controller": {
        "kind": Spec(
            "str",
            "",
            doc="which controller: the study's (eqs 5.3, 5.10) or the delay-tolerant one",
            choices=CONTROLLER_KINDS,
        ),
        "grasp.penetration_ref": _nonneg("m", "delta_r of eq 5.3"),
        "grasp.gain": _nonneg("N/m", "K_p,delta of eq 5.3"),
        "manipulation.stiffness": _nonneg("N m/rad", "K_T of eq 5.10"),
        "manipulation.damping": _nonneg("N m s/rad", "D_T of eq 5.10"),
        "reference.amplitude": Spec("float", "rad", 0.0, 3.0, "A of q_r = A sin(omega t) [§5.4]"),
        "reference.frequency": Spec("float", "rad/s", 0.0, 1000.0, "omega of q_r [§5.4]"),
        "finger_servo.enabled": Spec(
            "bool",
            doc="run eq 5.1 in the controller at the control period "
            "(timing study only; normally the hand runs it) [A-timing]",
        ),
        "finger_servo.center_stiffness": _nonneg("N/m", "K_p,f of eq 5.1 when run by the controller"),
        "finger_servo.center_damping": _nonneg("N s/m", "K_d,f of eq 5.1 when run by the controller"),
        "finger_servo.finger_damping": _nonneg("N s/m", "K_v,f of eq 5.1 when run by the controller"),
        "predictive.mu_dynamic": _pos(
            "", "assumed dynamic friction coefficient μ_d the squeeze is sized for (eq 5.5) [A-predictive]"
        ),
        "predictive.squeeze_factor": _pos("", "σ: safety factor on eq 5.5's normal force [A-predictive]"),
        "predictive.contact_stiffness": _pos("N/m^a", "k of eq 2.1 the controller assumes [A-predictive]"),
        "predictive.contact_exponent": Spec("float", "", 1.0, 3.0, "a of eq 2.1 the controller assumes [A-predictive]"),
        "predictive.grasp_gain": _nonneg("N/m", "K_g: penetration correction [A-predictive]"),
        "predictive.motor_latency": _nonneg("s", "τ_m: assumed outbound latency [A-predictive]"),
        "predictive.hold_lead": Spec(
            "float", "", 0.0, 1.0, "λ: fraction of the control period added for the hold [A-predictive]"
        ),
        "predictive.stiffness": _nonneg("N m/rad", "K_T (eq 5.10, calibrated) [A-predictive]"),
        "predictive.damping": _nonneg("N m s/rad", "D_T (eq 5.10, calibrated) [A-predictive]"),
        "predictive.wrist_damping": _nonneg("N m s/rad", "D_θ on the predicted wrist rate [A-predictive]"),
        "predictive.wrist_stiffness": _nonneg("N m/rad", "K_θ on the predicted wrist angle [A-predictive]"),
        "predictive.wrist_ratio": Spec(
            "float", "", 0.0, 1.0, "ρ: the wrist damping acts on θ̇_p - ρ q̇_r(t*) [A-predictive]"
        ),
        "predictive.coupling_damping": _nonneg("N m s/rad", "c_c of the forward model [A-predictive]"),
        "predictive.coupling_scale": _nonneg("", "multiplier on the eq 6.6 rolling stiffness k_c [A-predictive]"),
        "predictive.ramp_time": _nonneg(
            "s", "the reference amplitude rises smoothly from 0 over this (0: none) [A-predictive]"
        ),
        "predictive.latency_search": _nonneg(
            "s", "identify τ_m online among 0, T_s, ... up to this (0: off, use τ_m) [A-predictive]"
        ),
        "predictive.latency_memory": _pos("s", "time constant of the identifier's error average [A-predictive]"),
        "predictive.latency_warmup": _nonneg(
            "s", "the prior τ_m is used until this much data has been seen [A-predictive]"
        ),
        "predictive.rate_filter": _nonneg("s", "low-pass time constant on the sensed rates (0: off) [A-predictive]"),
        "predictive.max_horizon": _pos("s", "longest prediction [A-predictive]"),
        "predictive.model_step": _pos("s", "forward-model integration step [A-predictive]"),
        "predictive.max_squeeze": _nonneg("N", "bound on the closing force per finger [A-predictive]"),
    },
    "pen_hand": {
        "duration": Spec("float", "s", 0.0, 3600.0, "simulated seconds per run", lo_open=True),
    },
}


def node_specs(node: str) -> dict[str, Spec]:
    """Specs of every parameter a node declares (shared ones included)."""
    specs = dict(SCHEMA[SHARED])
    specs.update(SCHEMA[node])
    return specs


def check_value(section: str, key: str, value: Any, spec: Spec) -> Any:
    """``value`` checked against ``spec`` and normalised (int/float/bool/str/list of float).

    Raises
    ------
    ConfigError
        Naming the parameter (``section.key``), the value and what is allowed.
    """
    where = f"{section}.{key}" if section != SHARED else key

    def fail(why: str) -> None:
        raise ConfigError(f"parameter '{where}' = {value!r}: {why}; allowed: {spec.allowed()}")

    if spec.kind == "float_list":
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
            fail("wrong type")
        items = list(value)
        if not items or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
            fail("wrong type")
        floats = [float(v) for v in items]
        if any(not math.isfinite(v) or v < 0.0 for v in floats) or sum(floats) <= 0.0:
            fail("out of range")
        return floats

    if spec.kind == "bool":
        if not isinstance(value, bool):
            fail("wrong type")
        return value
    if spec.kind == "str":
        if not isinstance(value, str):
            fail("wrong type")
        if spec.choices and value not in spec.choices:
            fail("not an allowed value")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail("wrong type")
    if spec.kind == "int":
        if isinstance(value, float):
            if not value.is_integer():
                fail("not an integer")
            value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            fail("not finite")
    if spec.lo is not None and (value < spec.lo or (spec.lo_open and value == spec.lo)):
        fail("out of range")
    if spec.hi is not None and (value > spec.hi or (spec.hi_open and value == spec.hi)):
        fail("out of range")
    return value
