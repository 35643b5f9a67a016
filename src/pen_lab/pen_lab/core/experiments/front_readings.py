"""The structural readings of eq 5.10 as a dimension of the Pareto search (docs/model.md [A-readings]).

A *reading* names one choice of what the study's text leaves open in the
wrist loop (the study controller's ``pen_controller.manipulation.*``):

* ``literal``: eq 5.10 as written: q̂ fed back, D_T on q̇_r − q̂̇, sampled at 100 Hz;
* ``collocated``: the wrist servo T = K_T (q_r − θ̂) − D_T θ̂̇ (``feedback: wrist``,
  ``rate_reference: false``; scripts/wrist_servo_map.py);
* ``blend``: eq 5.10 on w q̂ + (1 − w) θ̂ (``feedback: blend``), the rest as
  written; the weight w (:data:`BLEND_WEIGHT`) is a searched dimension of its own;
* ``servo``: the collocated structure searched in servo coordinates: the
  bandwidth ω_w (:data:`SERVO_BANDWIDTH`) and damping ratio ζ
  (:data:`SERVO_DAMPING_RATIO`) are drawn and K_T = J ω_w², D_T = 2 ζ J ω_w
  on the set's J (:func:`servo_gains`); drawn independently,
  K_T and D_T almost never give a fast servo a damping ratio above 0.25
  (docs/results.md); not in :data:`SEARCH_READINGS` (the committed searches stay as drawn);
* the same three with ``-continuous``: eqs 5.3 and 5.10 re-evaluated at every
  physics step on the latest sample (``rate: continuous``; about 15x the CPU
  of a sampled run, so not in :data:`SEARCH_READINGS` by default).

The gains stay in SI (``gain_units: N_m_per_rad``): the box's K_T and D_T are
in N m/rad.  A non-literal reading counts as one fitted parameter (a
structural choice is a choice made to fit); the blend's weight is one more;
the servo's ω_w and ζ replace K_T and D_T (two fitted, whatever the box's draw).
The predictive controller has its own loop and no readings: its sets are
always ``literal``.
"""

from __future__ import annotations

from pen_lab.core.experiments.box import SearchDim
from pen_lab.core.experiments.defaults import READING_NAMES, SEARCH_READINGS
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = [
    "READINGS",
    "READING_NAMES",
    "SEARCH_READINGS",
    "LITERAL",
    "BLEND_WEIGHT",
    "reading_overrides",
    "reading_dims",
    "replaced_dims",
    "SERVO",
    "SERVO_INERTIA",
    "SERVO_BANDWIDTH",
    "SERVO_DAMPING_RATIO",
    "servo_gains",
    "reading_of_config",
    "check_readings",
]

LITERAL = "literal"

_M = "pen_controller.manipulation."

#: reading -> the study controller's parameters it sets (gains in SI)
READINGS: dict[str, dict] = {}
for _rate in ("sampled", "continuous"):
    _tail = "" if _rate == "sampled" else "-continuous"
    READINGS[f"literal{_tail}"] = {"feedback": "pen", "rate_reference": True, "rate": _rate}
    READINGS[f"collocated{_tail}"] = {"feedback": "wrist", "rate_reference": False, "rate": _rate}
    READINGS[f"blend{_tail}"] = {"feedback": "blend", "rate_reference": True, "rate": _rate}
#: the collocated structure in servo coordinates (after the rate loop: a configuration of it reads as ``collocated``)
SERVO = "servo"
READINGS[SERVO] = dict(READINGS["collocated"])
for _r in READINGS.values():
    _r["gain_units"] = "N_m_per_rad"


#: w of ``feedback: blend``: a searched dimension of the blend readings only (not of FRONT_SPACE, so that
#: the draw of FRONT_SPACE's dimensions stays that of the searches before readings)
BLEND_WEIGHT = SearchDim(
    "blend_weight",
    "w",
    {"study": _M + "blend_weight"},
    0.0,
    1.0,
    0.5,
    "[A-readings]: weight of q̂ in the fed-back angle (1: pen, 0: wrist); nominal: the midpoint",
    scale="lin",
)


#: J of :func:`.wrist_servo.servo_inertia` on the committed hand [kg m²]: I_b + 2 (I_f + m_f r0²) + I_z,p
#: (fixed as a number: a servo set's gains depend on its values only); a set that fits I_b has its own J
#: (:func:`servo_gains`), so that its ω_w and ζ are its servo's true bandwidth and damping ratio
SERVO_INERTIA = 3.333683e-5
#: I_b of the committed hand [kg m²] (FRONT_SPACE's nominal, study Table 1)
_BASE_INERTIA = 1.7584e-5

#: ω_w of the servo reading: log-uniform (a bandwidth is a scale; K_T goes as its square) over 10-60 rad/s,
#: from below the study's resonance (eq 6.6, 18.3-22.7 rad/s) to the top of its sweep; nominal: the
#: hand-placed servo (scripts/wrist_servo_map.py)
SERVO_BANDWIDTH = SearchDim(
    "servo_bandwidth",
    "ω_w",
    {"study": _M + "stiffness (K_T = J ω_w²)"},
    10.0,
    60.0,
    29.0,
    "[A-readings]: servo bandwidth sqrt(K_T / J); nominal: the hand-placed servo",
    unit="rad/s",
)
#: ζ of the servo reading: log-uniform over 0.05-1.5 (the resonant peak goes as 1 / (2 ζ), so each factor
#: of ζ weighs the same: 0.05-0.27 and 0.27-1.5 get equal shares, light damping and overdamping alike)
SERVO_DAMPING_RATIO = SearchDim(
    "servo_damping_ratio",
    "ζ",
    {"study": _M + "damping (D_T = 2 ζ J ω_w)"},
    0.05,
    1.5,
    0.4,
    "[A-readings]: servo damping ratio D_T / (2 J ω_w); nominal: the hand-placed servo",
)
_SERVO_REPLACES = ("manipulation_stiffness", "manipulation_damping")


def servo_gains(omega_w: float, zeta: float, base_inertia: float = _BASE_INERTIA) -> dict:
    """K_T = J ω_w² [N m/rad] and D_T = 2 ζ J ω_w [N m s/rad] of the servo reading, by dimension name,
    on J = :data:`SERVO_INERTIA` with the set's own I_b (``base_inertia``) in place of the committed one."""
    j = SERVO_INERTIA - _BASE_INERTIA + base_inertia
    return {"manipulation_stiffness": j * omega_w**2, "manipulation_damping": 2.0 * zeta * j * omega_w}


def replaced_dims(kind: str, reading: str) -> tuple[str, ...]:
    """The box's dimensions a reading replaces by its own (the servo's K_T, D_T), by name."""
    return _SERVO_REPLACES if kind == "study" and reading == SERVO else ()


def check_readings(readings) -> tuple[str, ...]:
    """``readings`` as a tuple, or a one-line error naming the bad one and what is allowed."""
    out = tuple(str(r) for r in readings)
    if not out:
        raise SweepError(f"readings = {list(readings)!r}: allowed: one or more of {', '.join(READINGS)}")
    for r in out:
        if r not in READINGS:
            raise SweepError(f"reading = {r!r}: allowed: {', '.join(READINGS)}")
    if len(set(out)) != len(out):
        raise SweepError(f"readings = {list(out)!r}: each at most once")
    return out


def reading_dims(kind: str, reading: str) -> list[SearchDim]:
    """The searched dimensions a reading adds (the blend's weight, the servo's ω_w and ζ), for the study controller."""
    if kind == "study" and reading == SERVO:
        return [SERVO_BANDWIDTH, SERVO_DAMPING_RATIO]
    if kind == "study" and READINGS[reading]["feedback"] == "blend":
        return [BLEND_WEIGHT]
    return []


def reading_overrides(kind: str, reading: str) -> dict:
    """The configuration overrides of ``reading`` (none for the predictive controller, which has no readings)."""
    if kind != "study":
        return {}
    return {_M + k: v for k, v in READINGS[reading].items()}


def reading_of_config(cfg) -> str:
    """The reading a configuration's study controller uses (gains read in SI: the caller converts units)."""
    m = cfg.controller.manipulation
    for name, r in READINGS.items():
        if r["feedback"] == m.feedback and r["rate"] == m.rate and bool(m.rate_reference) == r["rate_reference"]:
            return name
    raise SweepError(
        f"pen_controller.manipulation: feedback = {m.feedback!r}, rate_reference = {m.rate_reference!r}, "
        f"rate = {m.rate!r} is none of the search's readings: allowed: "
        + ", ".join(
            f"{n} ({r['feedback']}, rate_reference {r['rate_reference']}, {r['rate']})" for n, r in READINGS.items()
        )
    )
