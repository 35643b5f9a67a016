"""What one parameter may be, declared where its typed field is (no rclpy).

A parameter is declared once: as a field of a frozen dataclass in
:mod:`pen_common.core.sections`, with :func:`param` giving its unit, allowed
range or choices, meaning (the study's symbol and equation), source tag and
whether a node accepts it while running.  :class:`Spec` is that declaration
together with the type of the field; :mod:`pen_common.core.schema` derives
every ``Spec`` from the dataclasses, and the loader, the nodes' ROS
descriptors and docs/reference/parameters.md read them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import yaml

__all__ = [
    "JITTER_KINDS",
    "PLAYOUT_MODES",
    "CONTROLLER_KINDS",
    "ACCELERATION_INSTANTS",
    "APPROACH_MEMORIES",
    "RESTICK_RULES",
    "FEEDBACK_READINGS",
    "GAIN_UNITS",
    "CONTROL_RATES",
    "PARAM",
    "ConfigError",
    "Spec",
    "param",
    "group",
    "derived",
    "check_value",
    "parse_text",
]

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
# -- readings of the study's wrist loop, eq 5.10 (``pen_controller.manipulation.*``) [A-readings]
#: what eq 5.10 feeds back: the estimated pen angle q̂ (literal), the wrist angle θ̂ (a collocated servo), a blend
FEEDBACK_READINGS = ("pen", "wrist", "blend")
#: the unit the values of K_T, D_T are written in (the study gives K_T = 10 without one)
GAIN_UNITS = ("N_m_per_rad", "N_mm_per_rad")
#: how often eq 5.10 is evaluated: once per sensor sample (held), or at every physics step on the latest sample
CONTROL_RATES = ("sampled", "continuous")

#: the metadata key of a field's declaration: a :class:`Spec` (kind filled from the field's type)
#: for a parameter, a dict for a group of parameters or a derived value
PARAM = "pen_hand.param"

#: the type of a field -> the kind of its parameter
KIND_OF_TYPE = {"float": "float", "int": "int", "bool": "bool", "str": "str", "tuple[float, ...]": "float_list"}


class ConfigError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Spec:
    """What one parameter may be.

    Parameters
    ----------
    kind : {"float", "int", "bool", "str", "float_list"}
        From the field's type (``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]``).
    unit : str
        SI unit, "" when dimensionless.
    lo, hi : float or None
        Allowed closed range; ``lo_open``/``hi_open`` make that end open.
    doc : str
        Meaning, with the study's symbol and equation.
    choices : tuple, optional
        Allowed values for strings.
    source : str
        Where the value comes from: ``[eq 5.1]``, ``[§2]``, ``[Table 1]`` (the study),
        ``[A-name]`` (an assumption, docs/model.md), ``[A-calibrated]``.
    live : bool
        A running node accepts a new value (``ros2 param set``); otherwise the
        parameter is read at start-up only (declared read-only).
    """

    kind: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    doc: str = ""
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    source: str = ""
    live: bool = False

    def allowed(self) -> str:
        """What is allowed, in words (the end of every error message about this parameter)."""
        if self.kind == "float_list":
            return f"a non-empty list of finite numbers >= 0 with a positive sum{' [' + self.unit + ']' if self.unit else ''}"
        if self.kind == "bool":
            return " or ".join("true" if c else "false" for c in self.choices) if self.choices else "true or false"
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        rng = self.range_text()
        what = {"float": "a finite number", "int": "an integer", "str": "a string"}[self.kind]
        return f"{what}{' ' + rng if rng else ''}{' [' + self.unit + ']' if self.unit else ''}"

    def range_text(self) -> str:
        """The range in words (``> 0 and <= 0.001``), "" when unbounded."""
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        return " and ".join(parts)


def param(
    doc: str,
    *,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple = (),
    source: str,
    live: bool = False,
) -> Any:
    """The dataclass field of one parameter, with its declaration in the field's metadata.

    The kind comes from the field's type when the schema is derived; ``doc`` may hold
    ``{way}``, filled from the enclosing :func:`group` (one dataclass serving two channels).
    """
    spec = Spec("", unit, lo, hi, doc, lo_open, hi_open, tuple(choices), source, live)
    return dataclasses.field(metadata={PARAM: spec})


def group(*, sep: str = ".", **fill: str) -> Any:
    """The field of a group of parameters (a nested dataclass): its keys are ``<field><sep><key>``;
    ``fill`` fills the ``{name}`` placeholders of its parameters' docs."""
    return dataclasses.field(metadata={PARAM: {"group": True, "sep": sep, "fill": fill}})


def derived(doc: str, *, key: str) -> Any:
    """The field of a value computed from the parameters, never read from the file: ``key`` of
    :func:`pen_common.core.params.derived_values`."""
    return dataclasses.field(metadata={PARAM: {"derived": True, "doc": doc, "key": key}})


def check_value(section: str, key: str, value: Any, spec: Spec) -> Any:
    """``value`` checked against ``spec`` and normalised (int/float/bool/str/list of float).

    Raises
    ------
    ConfigError
        Naming the parameter (``section.key``), the value and what is allowed.
    """
    where = f"{section}.{key}" if section != "/**" else key

    def fail(why: str) -> None:
        shown = repr(value)
        if len(shown) > 60:  # a 400-digit number: the message stays one readable line
            shown = f"{shown[:24]}...{shown[-12:]} ({len(shown)} characters)"
        raise ConfigError(f"parameter '{where}' = {shown}: {why}; allowed: {spec.allowed()}")

    if spec.kind == "float_list":
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
            fail("wrong type")
        items = list(value)
        if not items or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
            fail("wrong type")
        try:
            floats = [float(v) for v in items]
        except OverflowError:
            fail("a number too large for a float")
        if any(not math.isfinite(v) or v < 0.0 for v in floats) or sum(floats) <= 0.0:
            fail("out of range")
        return floats

    if spec.kind == "bool":
        if not isinstance(value, bool):
            fail("wrong type")
        if spec.choices and value not in spec.choices:
            fail("not an allowed value")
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
        try:
            value = float(value)
        except OverflowError:  # an integer of hundreds of digits
            fail("a number too large for a float")
        if not math.isfinite(value):
            fail("not finite")
    if spec.lo is not None and (value < spec.lo or (spec.lo_open and value == spec.lo)):
        fail("out of range")
    if spec.hi is not None and (value > spec.hi or (spec.hi_open and value == spec.hi)):
        fail("out of range")
    return value


def parse_text(where: str, text: str, spec: Spec, loader: type = yaml.SafeLoader) -> Any:
    """A ``--set`` value given as text, read as its parameter's type (then checked by :func:`check_value`).

    A number is read as a number (``1e-6`` and ``1_000`` too, which YAML 1.1 leaves as
    strings, and YAML's ``.nan``, ``.inf``, ``0x1f``), a bool as YAML's true/false, a list as a YAML flow sequence (``[1, 0.5]``),
    a string as given (quotes around it removed).  Text that is not of the type is
    returned as it is, and :func:`check_value` names what is allowed.
    """
    text = text.strip()
    if spec.kind in ("float", "int"):
        for read in (int, float):
            try:
                return read(text)
            except ValueError:
                pass
        try:  # YAML's own spellings of numbers (.nan, .inf, 0x1f)
            value = yaml.load(text, Loader=loader)
        except yaml.YAMLError:
            return text
        return value if isinstance(value, (int, float)) and not isinstance(value, bool) else text
    if spec.kind == "str":
        if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
            return text[1:-1]
        return text
    try:
        value = yaml.load(text, Loader=loader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"override '{where}={text}': not valid YAML ({' '.join(str(exc).split())})") from None
    if spec.kind == "float_list" and isinstance(value, list):
        return [parse_text(where, v, Spec("float")) if isinstance(v, str) else v for v in value]
    return value
