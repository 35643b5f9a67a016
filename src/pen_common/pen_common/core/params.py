"""The parameter schema of the whole graph, and the one loader of `config/*.yaml`.

The YAML file is the single source of values; this module is the single source
of *what a value may be*: its type, unit, allowed range and meaning.  Nodes use
:func:`descriptor_table` to declare their ROS parameters with ranges; the
in-process runner uses :func:`load_config`.  Both go through the same
validation, so a bad file is refused the same way everywhere, before anything
runs.

No rclpy import here (functional core, thin ROS shell).
"""
from __future__ import annotations

import copy
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

SHARED = "/**"
NODES = ("pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand")


def _default_config() -> Path:
    """Where the parameter file is when none is named.

    In order: ``$PEN_HAND_CONFIG`` if set; ``config/pen_hand.yaml`` of the
    repository when this module runs from a source or editable tree (colcon
    ``--symlink-install`` too, since symlinks are resolved); else the copy
    pen_hand installs, ``share/pen_hand/config/pen_hand.yaml``, found through the
    ament index (a sourced colcon install) or under ``sys.prefix`` (a venv).
    Read once, at import.
    """
    env = os.environ.get("PEN_HAND_CONFIG")
    if env:
        return Path(env).expanduser()
    repo = Path(__file__).resolve().parents[4]
    if (repo / "config" / "pen_hand.yaml").is_file() and (repo / "src" / "pen_common").is_dir():
        return repo / "config" / "pen_hand.yaml"
    # the ament index, as ament_index_python reads it (a sourced colcon install), without importing ROS
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / "pen_hand").is_file():
            return Path(prefix) / "share" / "pen_hand" / "config" / "pen_hand.yaml"
    return Path(sys.prefix) / "share" / "pen_hand" / "config" / "pen_hand.yaml"


DEFAULT_CONFIG = _default_config()


class ConfigError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Spec:
    """What one parameter may be.

    Parameters
    ----------
    kind : {"float", "int", "bool", "str"}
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
        "finger.mass": _pos("kg", "m_f, one finger [Table 1]"),
        "finger.inertia": _nonneg("kg m^2", "finger inertia about its own z axis [Table 1]"),
        "finger.tip_radius": _pos("m", "d, fingertip radius [§2]"),
        "base.inertia": _pos("kg m^2", "wrist base inertia about z0 [Table 1]"),
        "timing.physics_step": Spec("float", "s", 0.0, 1e-3, "fixed integrator step", lo_open=True),
        "timing.sensor_period": _pos("s", "T_s, sensor sampling period [§4.1]"),
        "timing.control_period": _pos("s", "estimator and controller period"),
    },
    "pen_sim": {
        "contact.stiffness": _pos("N/m^a", "k of eq 2.2"),
        "contact.exponent": Spec("float", "", 1.0, 3.0, "a of eq 2.1"),
        "contact.restitution": Spec("float", "", 0.0, 1.0, "epsilon of eq 2.2", lo_open=True),
        "contact.beta_from_restitution": Spec("bool", doc="derive beta from epsilon (Hunt-Crossley energy balance)"),
        "contact.inverse_restitution": _nonneg("", "beta of eq 2.2 when not derived"),
        "contact.approach_speed_floor": _pos("m/s", "lower bound of delta_dot_minus in eq 2.2"),
        "friction.enabled": Spec("bool", doc="friction on (eqs 2.3-2.6) or frictionless"),
        "friction.mu_static": _nonneg("", "mu_s, adhesion -> sliding threshold [§2.2.2]"),
        "friction.mu_dynamic": _nonneg("", "mu_d of eq 2.5"),
        "friction.stick_stiffness": _pos("N/m", "K_s of eq 2.3"),
        "friction.stick_damping": _nonneg("s/m", "eta of eq 2.3"),
        "friction.smoothing": _pos("1/m", "gamma of eq 2.3"),
        "friction.damping_exponent_max": _nonneg("", "bound on the exponent of eq 2.3"),
        "friction.stick_velocity": _pos("m/s", "v_lim, sliding -> adhesion [§2.2.2]"),
        "hand.locked": Spec("bool", doc="wrist and fingers held still"),
        "hand.servo.center_stiffness": _nonneg("N/m", "K_p,f of eq 5.1"),
        "hand.servo.center_damping": _nonneg("N s/m", "K_d,f of eq 5.1"),
        "hand.servo.finger_damping": _nonneg("N s/m", "K_v,f of eq 5.1"),
        "hand.servo.center_ref": Spec("float", "m", -0.05, 0.05, "r_r of eq 5.1"),
        "hand.command_delay_samples": Spec("int", "", 0, 1000, "outbound delay in sensor periods (one command per sample) [§7.2]"),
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
    },
    "pen_estimator": {
        "min_force_difference": _pos("N", "|F_n - F_n'| below which eq 4.12 is held"),
    },
    "pen_controller": {
        "grasp.penetration_ref": _nonneg("m", "delta_r of eq 5.3"),
        "grasp.gain": _nonneg("N/m", "K_p,delta of eq 5.3"),
        "manipulation.stiffness": _nonneg("N m/rad", "K_T of eq 5.10"),
        "manipulation.damping": _nonneg("N m s/rad", "D_T of eq 5.10"),
        "reference.amplitude": Spec("float", "rad", 0.0, 3.0, "A of q_r = A sin(omega t) [§5.4]"),
        "reference.frequency": Spec("float", "rad/s", 0.0, 1000.0, "omega of q_r [§5.4]"),
        "finger_servo.enabled": Spec("bool", doc="run eq 5.1 in the controller at the control period "
                                     "(timing study only; normally the hand runs it) [A-timing]"),
        "finger_servo.center_stiffness": _nonneg("N/m", "K_p,f of eq 5.1 when run by the controller"),
        "finger_servo.center_damping": _nonneg("N s/m", "K_d,f of eq 5.1 when run by the controller"),
        "finger_servo.finger_damping": _nonneg("N s/m", "K_v,f of eq 5.1 when run by the controller"),
    },
    "pen_hand": {
        "duration": Spec("float", "s", 0.0, 3600.0, "simulated seconds per run", lo_open=True),
    },
}


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _check_value(section: str, key: str, value: Any, spec: Spec) -> Any:
    where = f"{section}.{key}" if section != SHARED else key

    def fail(why: str) -> None:
        raise ConfigError(f"parameter '{where}' = {value!r}: {why}; allowed: {spec.allowed()}")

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


def beta_from_restitution(eps: float) -> float:
    """Inverse restitution β that makes eq 2.2 return restitution ε.

    For ``F = k δ^a (1 + β δ̇/δ̇₋)`` the energy balance of one impact gives
    ``β (1 + ε) = ln((1 + β) / (1 - β ε))`` (docs/model.md, "A-beta").
    ε = 1 gives β = 0 (elastic); ε = 0.5 gives β ≈ 1.4317.
    """
    from scipy.optimize import brentq

    if not 0.0 < eps <= 1.0:
        raise ConfigError(f"parameter 'pen_sim.contact.restitution' = {eps!r}: out of range; allowed: > 0 and <= 1")
    if eps >= 1.0 - 1e-12:
        return 0.0

    def f(beta: float) -> float:
        return math.log1p(beta) - math.log1p(-beta * eps) - beta * (1.0 + eps)

    # f(0) = 0, f'(0) = 0, f''(0) = eps^2 - 1 < 0: f < 0 just above 0, and f -> +inf
    # as beta -> 1/eps, so the physical root is the one bracketed here.
    return brentq(f, 1e-6, (1.0 - 1e-12) / eps, xtol=1e-14, rtol=1e-14)


@dataclass
class Config:
    """A validated configuration: one flat ``{key: value}`` dict per section.

    ``node(name)`` gives what that node sees: the shared ``/**`` parameters
    merged with its own section.  ``derived`` holds values computed from the
    file (β when derived from ε), never written back into it.
    """

    sections: dict[str, dict[str, Any]]
    source: str = "<dict>"
    derived: dict[str, Any] = field(default_factory=dict)

    def node(self, name: str) -> dict[str, Any]:
        if name not in self.sections:
            raise KeyError(f"no section '{name}'; sections are {sorted(self.sections)}")
        merged = dict(self.sections[SHARED])
        if name != SHARED:
            merged.update(self.sections[name])
        return merged

    def get(self, key: str) -> Any:
        """Value of ``section.key`` or of a shared key."""
        section, name = resolve_key(key)
        return self.sections[section][name]

    def to_yaml_dict(self) -> dict[str, Any]:
        """The ROS ``node: ros__parameters:`` tree of this configuration."""
        out: dict[str, Any] = {}
        for section, flat in self.sections.items():
            tree: dict[str, Any] = {}
            for key, value in flat.items():
                node = tree
                parts = key.split(".")
                for p in parts[:-1]:
                    node = node.setdefault(p, {})
                node[parts[-1]] = value
            out[section] = {"ros__parameters": tree}
        return out

    def write(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_yaml_dict(), sort_keys=False))

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any]) -> "Config":
        return validate(_apply_overrides(copy.deepcopy(self.sections), overrides), source=self.source)


def resolve_key(key: str) -> tuple[str, str]:
    """Split ``pen_controller.reference.frequency`` (or an unambiguous suffix
    such as ``reference.frequency``) into (section, parameter)."""
    head, _, rest = key.partition(".")
    if head in SCHEMA and head != SHARED and rest in SCHEMA[head]:
        return head, rest
    if key in SCHEMA[SHARED]:
        return SHARED, key
    hits = [(s, key) for s in SCHEMA if key in SCHEMA[s]]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise ConfigError(f"parameter '{key}' is ambiguous: give its section, one of {[h[0] for h in hits]}")
    raise ConfigError(f"unknown parameter '{key}'; known: {', '.join(all_keys())}")


def all_keys() -> list[str]:
    return [k if s == SHARED else f"{s}.{k}" for s, specs in SCHEMA.items() for k in specs]


def _parse_scalar(text: str) -> Any:
    """YAML scalar of a ``--set`` value; numbers YAML 1.1 leaves as strings
    (``1e-6``, ``nan``) are read as floats."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):
        try:
            return int(value)
        except ValueError:
            pass
        try:
            return float(value)
        except ValueError:
            pass
    return value


def _apply_overrides(sections: dict[str, dict[str, Any]], overrides) -> dict[str, dict[str, Any]]:
    items = overrides.items() if isinstance(overrides, Mapping) else [_split_override(o) for o in overrides]
    for key, value in items:
        section, name = resolve_key(key)
        if isinstance(value, str) and not isinstance(overrides, Mapping):
            value = _parse_scalar(value)
        sections.setdefault(section, {})[name] = value
    return sections


def _split_override(text: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise ConfigError(f"--set '{text}': expected key=value")
    return key.strip(), value.strip()


def validate(sections: Mapping[str, Mapping[str, Any]], source: str = "<dict>") -> Config:
    """Check every section against :data:`SCHEMA` and the cross-parameter rules.

    Raises
    ------
    ConfigError
        Naming the parameter, its value and what is allowed.
    """
    unknown_sections = set(sections) - set(SCHEMA)
    if unknown_sections:
        raise ConfigError(f"{source}: unknown section(s) {sorted(unknown_sections)}; allowed: {list(SCHEMA)}")
    out: dict[str, dict[str, Any]] = {}
    for section, specs in SCHEMA.items():
        given = dict(sections.get(section, {}))
        for key in given:
            if key not in specs:
                where = key if section == SHARED else f"{section}.{key}"
                raise ConfigError(f"{source}: unknown parameter '{where}' = {given[key]!r}; "
                                  f"known in this section: {', '.join(specs)}")
        flat = {}
        for key, spec in specs.items():
            if key not in given:
                where = key if section == SHARED else f"{section}.{key}"
                raise ConfigError(f"{source}: missing parameter '{where}'; allowed: {spec.allowed()}")
            flat[key] = _check_value(section, key, given[key], spec)
        out[section] = flat
    cfg = Config(out, source=source)
    _cross_checks(cfg)
    return cfg


def _is_multiple(big: float, small: float) -> bool:
    n = round(big / small)
    return n >= 1 and abs(n * small - big) <= 1e-9 * big


def steps_per(period: float, step: float) -> int:
    """Whole number of ``step`` in ``period`` (validated by :func:`validate`)."""
    return int(round(period / step))


def _cross_checks(cfg: Config) -> None:
    # a node's own Config holds only "/**" and its section (pen_common.ros.graph.node_config):
    # the pen_sim rules below then apply only where pen_sim is present
    sh, sim = cfg.sections[SHARED], cfg.sections.get("pen_sim")
    dt, ts, tc = sh["timing.physics_step"], sh["timing.sensor_period"], sh["timing.control_period"]
    if ts < dt:
        raise ConfigError(f"parameter 'timing.sensor_period' = {ts!r}: the sensor rate is above the physics rate; "
                          f"allowed: a whole multiple of timing.physics_step = {dt!r}")
    if not _is_multiple(ts, dt):
        raise ConfigError(f"parameter 'timing.sensor_period' = {ts!r}: not a whole number of physics steps; "
                          f"allowed: a whole multiple of timing.physics_step = {dt!r}")
    if not _is_multiple(tc, ts):
        raise ConfigError(f"parameter 'timing.control_period' = {tc!r}: not a whole number of sensor periods; "
                          f"allowed: a whole multiple of timing.sensor_period = {ts!r}")
    if sim is None:
        return
    mu_s, mu_d = sim["friction.mu_static"], sim["friction.mu_dynamic"]
    if mu_s < mu_d:
        raise ConfigError(f"parameter 'pen_sim.friction.mu_static' = {mu_s!r}: below mu_dynamic = {mu_d!r}; "
                          f"allowed: mu_static >= pen_sim.friction.mu_dynamic")
    eps = sim["contact.restitution"]
    if sim["contact.beta_from_restitution"]:
        beta = beta_from_restitution(eps)
    else:
        beta = sim["contact.inverse_restitution"]
        if beta * eps >= 1.0:
            raise ConfigError(f"parameter 'pen_sim.contact.inverse_restitution' = {beta!r}: beta*epsilon = "
                              f"{beta * eps:g} >= 1 makes eq 2.2 negative; allowed: < 1/epsilon = {1 / eps:g}")
    cfg.derived["contact.beta"] = beta


def load_config(path: str | Path | None = None, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Read, override and validate a parameter file.

    Parameters
    ----------
    path : path-like, optional
        A ROS 2 parameter YAML (``node: ros__parameters:``); default
        ``config/pen_hand.yaml`` of this repository.
    overrides : iterable of "key=value" or mapping
        Applied before validation; keys as in :func:`resolve_key`.

    Raises
    ------
    ConfigError
        File missing or unreadable, or any parameter invalid.
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG
    try:
        tree = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file '{path}' does not exist") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file '{path}' is not valid YAML: {exc}") from None
    if not isinstance(tree, Mapping):
        raise ConfigError(f"config file '{path}': expected a mapping of node names, got {type(tree).__name__}")
    sections: dict[str, dict[str, Any]] = {}
    for section, body in tree.items():
        if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"config file '{path}': section '{section}' must hold exactly 'ros__parameters:'")
        params = body["ros__parameters"] or {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"config file '{path}': '{section}.ros__parameters' must be a mapping")
        sections[section] = _flatten(params)
    sections = _apply_overrides(sections, overrides)
    return validate(sections, source=str(path))


def node_specs(node: str) -> dict[str, Spec]:
    """Specs of every parameter a node declares (shared ones included)."""
    specs = dict(SCHEMA[SHARED])
    specs.update(SCHEMA[node])
    return specs
