"""The structural readings of eq 5.10 as a dimension of the Pareto search (docs/model.md [A-readings]).

A *reading* names one choice of what the study's text leaves open in the
wrist loop (the study controller's ``pen_controller.manipulation.*``):

* ``literal``: eq 5.10 as written: q̂ fed back, D_T on q̇_r − q̂̇, sampled at 100 Hz;
* ``collocated``: the wrist servo T = K_T (q_r − θ̂) − D_T θ̂̇ (``feedback: wrist``,
  ``rate_reference: false``; scripts/wrist_servo_map.py);
* ``blend``: eq 5.10 on w q̂ + (1 − w) θ̂ (``feedback: blend``), the rest as
  written; the weight w (:data:`BLEND_WEIGHT`) is a searched dimension of its own;
* the same three with ``-continuous``: eqs 5.3 and 5.10 re-evaluated at every
  physics step on the latest sample (``rate: continuous``; about 15x the CPU
  of a sampled run, so not in :data:`SEARCH_READINGS` by default).

The gains stay in SI (``gain_units: N_m_per_rad``): the box's K_T and D_T are
in N m/rad.  A non-literal reading counts as one fitted parameter (a
structural choice is a choice made to fit); the blend's weight is one more.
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
    """The searched dimensions a reading adds (the blend's weight), for the study controller."""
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
