"""The search space of the Pareto calibration (:mod:`.front`): its box, its candidates, the named sets.

:data:`FRONT_SPACE` holds the parameters the study leaves open, each with a
documented physical range and its *nominal* value; a :class:`Candidate` is
one set of values in it (the fitted ones only) and a controller.  Candidates
of a seed are drawn each from its own random stream (:func:`draw_candidate`),
children of a front by :func:`refine_candidates`; the named sets are the
predicted (all nominal), the study's literal gains, the round-1 calibration
and the set a configuration holds.

Why this file is over 300 lines: :data:`FRONT_SPACE` is 120 of them, one documented dimension each.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pen_controller_node.core.controller import GAIN_SCALE  # the controller's one table of gain units
from pen_lab.core.experiments.box import SearchDim
from pen_lab.core.experiments.claims import CLAIMS
from pen_lab.core.experiments.front_readings import (
    LITERAL,
    SEARCH_READINGS,
    SERVO_BANDWIDTH,
    SERVO_DAMPING_RATIO,
    check_readings,
    reading_dims,
    reading_of_config,
    reading_overrides,
    replaced_dims,
    servo_gains,
)
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = [
    "FRONT_SPACE",
    "CONTROLLER_SHARE",
    "CLAIM_KEYS",
    "Candidate",
    "draw_candidate",
    "candidates",
    "refine_candidates",
    "nominal_candidate",
    "study_literal_candidate",
    "study_mm_candidate",
    "predicted_candidates",
    "configured_candidate",
    "round1_candidate",
    "collocated_wrist_candidate",
    "COLLOCATED_WRIST_VALUES",
    "ROUND1_VALUES",
    "REFINE_DROP",
    "REFINE_ADD",
]

#: the claims, in order: each one objective (maximised)
CLAIM_KEYS = tuple(CLAIMS)
#: probability of each controller in the search
CONTROLLER_SHARE = {"study": 0.75, "predictive": 0.25}


_BOTH = ("study", "predictive")

#: the box searched: nominal values are the study's numbers where it gives them,
#: else the documented assumptions of docs/model.md (the values before calibration)
FRONT_SPACE: tuple[SearchDim, ...] = (
    SearchDim(
        "manipulation_stiffness",
        "K_T",
        {"study": "pen_controller.manipulation.stiffness", "predictive": "pen_controller.predictive.stiffness"},
        1e-4,
        3e-2,
        0.002,
        "[A-KT]: first stable K_T (the study's 10 loses the pen in 0.13 s)",
        unit="N m/rad",
    ),
    SearchDim(
        "manipulation_damping",
        "D_T",
        {"study": "pen_controller.manipulation.damping", "predictive": "pen_controller.predictive.damping"},
        1e-7,
        1e-3,
        1e-4,
        "[A-KT] (the study's D_T = 0 lets q grow until lost)",
        zero_p=0.3,
        unit="N m s/rad",
    ),
    SearchDim(
        "mu_static",
        "μ_s",
        {k: "pen_sim.friction.mu_static" for k in _BOTH},
        0.3,
        1.2,
        0.5,
        "[A-mu-static]: rubber on plastic, above μ_d = 0.3",
        scale="lin",
    ),
    SearchDim(
        "restitution",
        "ε",
        {k: "pen_sim.contact.restitution" for k in _BOTH},
        0.05,
        0.95,
        0.2,
        "[A-restitution]: a soft fingertip bounces little",
        scale="lin",
    ),
    SearchDim(
        "stick_stiffness",
        "K_s",
        {k: "pen_sim.friction.stick_stiffness" for k in _BOTH},
        1e2,
        1e5,
        2000.0,
        "[A-stick-stiffness]",
        unit="N/m",
    ),
    SearchDim(
        "stick_damping",
        "η",
        {k: "pen_sim.friction.stick_damping" for k in _BOTH},
        1.0,
        1e3,
        100.0,
        "[A-stick-damping]",
        unit="s/m",
    ),
    SearchDim(
        "smoothing",
        "γ",
        {k: "pen_sim.friction.smoothing" for k in _BOTH},
        1e3,
        1e6,
        1e5,
        "[A-smoothing]",
        unit="1/m",
    ),
    SearchDim(
        "grasp_gain",
        "K_p,δ",
        {"study": "pen_controller.grasp.gain"},
        300.0,
        1e4,
        2630.0,
        "study eq 5.7 (K_p,δ = 2630 N/m)",
        unit="N/m",
    ),
    SearchDim(
        "predictive_grasp_gain",
        "K_g",
        {"predictive": "pen_controller.predictive.grasp_gain"},
        100.0,
        5000.0,
        500.0,
        "[A-predictive]: grasp loop gain K_g / k_n = 0.18; predictive controller only",
        unit="N/m",
    ),
    SearchDim(
        "grasp_reference",
        "δ_r",
        {"study": "pen_controller.grasp.penetration_ref"},
        2e-5,
        3e-4,
        8e-5,
        "study §5.2 (δ_r = 8e-5 m); not used by the predictive controller",
        unit="m",
    ),
    SearchDim(
        "squeeze_factor",
        "σ",
        {"predictive": "pen_controller.predictive.squeeze_factor"},
        1.2,
        4.0,
        2.0,
        "[A-predictive]: safety factor on eq 5.5's normal force; predictive controller only",
        scale="lin",
    ),
    SearchDim(
        "base_inertia",
        "I_b",
        {k: "base.inertia" for k in _BOTH},
        4.4e-6,
        7.0e-5,
        1.7584e-5,
        "study Table 1 (17584 g mm²); range ×0.25..×4: a lighter or heavier wrist",
        unit="kg m²",
    ),
)


@dataclass
class Candidate:
    """One parameter set: ``values`` by dimension name (the fitted ones only), the controller, the reading
    of eq 5.10 (:mod:`.front_readings`; ``literal`` for the predictive controller, which has none)."""

    id: str
    kind: str
    values: dict = field(default_factory=dict)
    reading: str = LITERAL

    def dims(self) -> list[SearchDim]:
        """The dimensions this candidate's controller and reading use (the servo's ω_w, ζ in place of K_T, D_T)."""
        gone = replaced_dims(self.kind, self.reading)
        box = [d for d in FRONT_SPACE if self.kind in d.keys and d.name not in gone]
        return box + reading_dims(self.kind, self.reading)

    @property
    def n_fitted(self) -> int:
        """How many parameters are away from their nominal value, plus one for a non-literal reading
        (a structural choice is fitted too; the controller choice is not counted)."""
        return len(self.values) + (self.reading != LITERAL)

    def value(self, dim: SearchDim) -> float:
        """This candidate's value of ``dim`` (fitted or nominal; a gain the servo replaces: from its ω_w, ζ)."""
        if dim.name in replaced_dims(self.kind, self.reading):
            i_b = next(d for d in FRONT_SPACE if d.name == "base_inertia")
            gains = servo_gains(self.value(SERVO_BANDWIDTH), self.value(SERVO_DAMPING_RATIO), self.value(i_b))
            return float(gains[dim.name])
        return float(self.values.get(dim.name, dim.nominal))

    def overrides(self) -> dict:
        """Configuration overrides of the whole set: every used dimension, nominal ones included."""
        out: dict = {"pen_controller.kind": self.kind} | reading_overrides(self.kind, self.reading)
        servo = (SERVO_BANDWIDTH, SERVO_DAMPING_RATIO)
        for d in self.dims():
            if d not in servo:  # servo coordinates: no parameter of their own, set as K_T and D_T below
                out[d.keys[self.kind]] = self.value(d)
        for name in replaced_dims(self.kind, self.reading):
            d = next(d for d in FRONT_SPACE if d.name == name)
            out[d.keys[self.kind]] = self.value(d)
        return out

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"id": self.id, "kind": self.kind, "reading": self.reading, "values": dict(self.values)}

    @classmethod
    def from_dict(cls, d: dict) -> Candidate:
        """The inverse of :meth:`to_dict` (a result from before the readings has none: ``literal``)."""
        reading = check_readings([d.get("reading") or LITERAL])[0]
        values = {str(k): float(v) for k, v in d.get("values", {}).items()}
        return cls(str(d["id"]), str(d["kind"]), values, reading)


def draw_candidate(seed: int, index: int, readings=SEARCH_READINGS) -> Candidate:
    """Candidate ``index`` of ``seed``: its own random stream, so any prefix of a search is a search.

    The controller and FRONT_SPACE's values are drawn first, exactly as before
    the readings; then, for the study controller and more than one of
    ``readings``, the reading (equal shares) and, for a blend, its weight
    (for the servo: K_T and D_T dropped, then ω_w and ζ) from the same stream.  So ``readings=("literal",)`` gives the sets of the
    searches before the readings (docs/report/front), and with more readings
    candidate i keeps those values and gains a reading.
    """
    readings = check_readings(readings)
    rng = np.random.default_rng([int(seed), int(index)])
    kinds = list(CONTROLLER_SHARE)
    kind = kinds[int(rng.choice(len(kinds), p=[CONTROLLER_SHARE[k] for k in kinds]))]
    dims = [d for d in FRONT_SPACE if kind in d.keys]
    n_fit = int(rng.integers(0, len(dims) + 1))
    if n_fit == 0:
        # the all-nominal set is one set per controller (the *predicted* one, evaluated by
        # itself): draw again, from the same stream, so that no two candidates are the same
        n_fit = int(rng.integers(1, len(dims) + 1))
    chosen = sorted(rng.choice(len(dims), size=n_fit, replace=False).tolist()) if n_fit else []
    values = {dims[j].name: dims[j].draw(rng) for j in chosen}
    reading = LITERAL
    if kind == "study":
        reading = readings[int(rng.integers(0, len(readings)))] if len(readings) > 1 else readings[0]
        for name in replaced_dims(kind, reading):  # drawn as the collocated reading draws them, then replaced
            values.pop(name, None)
        for d in reading_dims(kind, reading):
            values[d.name] = d.draw(rng)
    return Candidate(f"s{seed}-{index:06d}", kind, values, reading)


def candidates(n: int, seed: int, readings=SEARCH_READINGS) -> list[Candidate]:
    """The first ``n`` candidates of ``seed`` (over ``readings``)."""
    return [draw_candidate(seed, i, readings) for i in range(n)]


def nominal_candidate(kind: str = "study") -> Candidate:
    """Every parameter at its nominal value: the *predicted* set (nothing fitted)."""
    return Candidate(f"nominal-{kind}", kind, {})


def study_literal_candidate() -> Candidate:
    """The study's own eq 5.10 gains read literally in SI (K_T = 10 N m/rad, D_T = 0), the rest nominal.

    Out of :data:`FRONT_SPACE`'s range on purpose: it shows what the study's
    numbers do in this hand (docs/model.md, "A-KT").
    """
    return Candidate("study-literal", "study", {"manipulation_stiffness": 10.0, "manipulation_damping": 0.0})


#: refine: chance that a fitted parameter of the parent goes back to its nominal value, and that a
#: nominal one is fitted (moved from its nominal value), per parameter
REFINE_DROP = 0.15
REFINE_ADD = 0.10


def refine_candidates(parents: list[Candidate], n: int, seed: int, width: float = 0.15) -> list[Candidate]:
    """``n`` children of ``parents`` (round robin): a multi-objective local search around the front.

    Child ``j`` draws from its own stream ``default_rng([seed, j, 1])``: each
    fitted value of its parent moves by a normal step of ``width`` (decades
    for log dimensions, a fraction of the range for linear ones) or, with
    :data:`REFINE_DROP`, returns to nominal; each nominal one is fitted with
    :data:`REFINE_ADD` (moved from its nominal value).  So the fitted count
    can fall as well as rise.  A child that ends with nothing fitted gets
    one parameter moved (the all-nominal set is the predicted one).
    """
    if not parents:
        raise SweepError("refine needs at least one parent set")
    out = []
    for j in range(n):
        rng = np.random.default_rng([int(seed), int(j), 1])
        parent = parents[j % len(parents)]
        values: dict = {}
        for d in parent.dims():
            u = rng.random()
            if d.name in parent.values:
                if u >= REFINE_DROP:
                    values[d.name] = d.perturb(parent.values[d.name], rng, width)
            elif u < REFINE_ADD:
                values[d.name] = d.perturb(d.nominal, rng, width)
        if not values:
            dims = parent.dims()
            d = dims[int(rng.integers(0, len(dims)))]
            values[d.name] = d.perturb(d.nominal, rng, width)
        out.append(Candidate(f"r{seed}-{j:06d}", parent.kind, values, parent.reading))
    return out


def configured_candidate(cfg, cid: str = "configured") -> Candidate:
    """The set a configuration holds (its controller and each dimension's value; nominal ones not counted).

    With the committed config/pen_hand.yaml: the set chosen from the front
    (``r14-000773``, docs/model.md "The Pareto front").
    """
    kind = cfg.controller.kind
    reading = reading_of_config(cfg) if kind == "study" else LITERAL
    scale = GAIN_SCALE[cfg.controller.manipulation.gain_units] if kind == "study" else 1.0
    gains = ("manipulation_stiffness", "manipulation_damping")
    values = {}
    for d in Candidate(cid, kind, {}, reading).dims():
        v = float(cfg.get(d.keys[kind]))  # a dimension names its parameter by key
        v = v * scale if d.name in gains else v  # the search's gains are in SI
        if v != d.nominal:
            values[d.name] = v
    return Candidate(cid, kind, values, reading)


#: the single-score calibration of round 1 (config/pen_hand.yaml until the Pareto search's
#: choice; docs/report/calibration): fixed here so that the committed search (its refine stage's
#: parent, the robust stage's comparison) reruns the same whatever the configuration holds now
ROUND1_VALUES = {
    "manipulation_stiffness": 0.00307651,  # N m/rad, K_T
    "manipulation_damping": 0.000415535,  # N m s/rad, D_T
    "mu_static": 0.874667,  # μ_s
    "restitution": 0.445511,  # ε
    "stick_stiffness": 5312.45,  # N/m, K_s
    "stick_damping": 880.771,  # s/m, η
    "smoothing": 12612.0,  # 1/m, γ
}


def round1_candidate() -> Candidate:
    """The round-1 calibrated set (:data:`ROUND1_VALUES`, study controller, the rest nominal)."""
    return Candidate("round1-default", "study", dict(ROUND1_VALUES))


#: the collocated wrist servo of scripts/wrist_servo_map.py (:mod:`.wrist_servo`) on the default set
#: r14-000065: K = J ω_w², D = 2 ζ J ω_w with ω_w = 29 rad/s, ζ = 0.4 on J = 3.333683e-5 kg m² (the
#: committed hand), and the default's fitted μ_s; fixed here as numbers so that it stays the same set
#: whatever a configuration holds
COLLOCATED_WRIST_VALUES = {
    "manipulation_stiffness": 0.02803627643526,  # N m/rad, K_T = J ω_w²
    "manipulation_damping": 0.000773414522352,  # N m s/rad, D_T = 2 ζ J ω_w
    "mu_static": 1.1961645182635994,  # μ_s of r14-000065
}


def collocated_wrist_candidate() -> Candidate:
    """The collocated wrist servo (ω_w = 29 rad/s, ζ = 0.4) on the default set: 4 fitted (K, D, μ_s, structure)."""
    return Candidate("collocated-wrist", "study", dict(COLLOCATED_WRIST_VALUES), "collocated")


def study_mm_candidate() -> Candidate:
    """The study's eq 5.10 gains read in N·mm/rad (``gain_units: N_mm_per_rad``): K_T = 10 N·mm/rad =
    0.01 N m/rad, D_T = 0, the rest nominal; sqrt(0.01 / (I_b + I_z,p)) = 20.1 rad/s is eq 6.6's
    resonance (docs/model.md, "A-readings")."""
    si = study_literal_candidate().values  # the same numbers, scaled as the controller scales them
    return Candidate("study-mm", "study", {k: v * GAIN_SCALE["N_mm_per_rad"] for k, v in si.items()})


def predicted_candidates(readings=(LITERAL,)) -> list[Candidate]:
    """The *predicted* sets: every parameter nominal, each controller; the study's eq 5.10 gains read in
    SI and in N·mm/rad; and, for each non-literal reading of ``readings`` (a search over readings), the
    study controller with every parameter nominal under that reading (``nominal-study-READING``: only
    the structure chosen, one fitted parameter)."""
    out = [nominal_candidate("study"), nominal_candidate("predictive"), study_literal_candidate(), study_mm_candidate()]
    return out + [Candidate(f"nominal-study-{r}", "study", {}, r) for r in readings if r != LITERAL]
