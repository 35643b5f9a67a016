"""The servo reading of eq 5.10: the collocated wrist servo searched by bandwidth ω_w and damping ratio ζ."""

from __future__ import annotations

import json
import math

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments import front as F
from pen_lab.core.experiments.front_readings import (
    SERVO_BANDWIDTH,
    SERVO_DAMPING_RATIO,
    SERVO_INERTIA,
    reading_of_config,
    servo_gains,
)
from pen_lab.core.experiments.wrist_servo import servo_inertia, servo_overrides

_W, _Z = SERVO_BANDWIDTH.name, SERVO_DAMPING_RATIO.name


def test_the_servo_inertia_is_the_committed_hands():
    assert SERVO_INERTIA == pytest.approx(servo_inertia(load_config()), rel=1e-6)


def test_the_gains_are_the_servos_of_its_bandwidth_and_damping_ratio():
    cand = F.Candidate("x", "study", {_W: 29.0, _Z: 0.4, "mu_static": 0.9}, "servo")
    cfg = load_config().with_overrides(cand.overrides())
    m = cfg.controller.manipulation
    assert (m.feedback, m.rate_reference, m.rate, m.gain_units) == ("wrist", False, "sampled", "N_m_per_rad")
    assert m.stiffness == SERVO_INERTIA * 29.0**2 and m.damping == 2.0 * 0.4 * SERVO_INERTIA * 29.0
    assert math.sqrt(m.stiffness / SERVO_INERTIA) == pytest.approx(29.0)
    assert m.damping / (2.0 * SERVO_INERTIA * math.sqrt(m.stiffness / SERVO_INERTIA)) == pytest.approx(0.4)
    # the hand-placed servo of scripts/wrist_servo_map.py, to the digits of the committed J
    want = servo_overrides(load_config(), 29.0, 0.4)
    assert m.stiffness == pytest.approx(want["pen_controller.manipulation.stiffness"], rel=1e-6)
    assert m.damping == pytest.approx(want["pen_controller.manipulation.damping"], rel=1e-6)
    assert servo_gains(29.0, 0.4)["manipulation_stiffness"] == cand.value(F.FRONT_SPACE[0])
    assert reading_of_config(cfg) == "collocated"  # the same structure in a configuration


def test_a_set_that_fits_the_wrist_inertia_keeps_its_bandwidth_and_damping_ratio_on_its_own_inertia():
    cand = F.Candidate("x", "study", {_W: 41.0, _Z: 0.3, "base_inertia": 6.0e-5}, "servo")
    cfg = load_config().with_overrides(cand.overrides())
    j, m = servo_inertia(cfg), cfg.controller.manipulation
    assert j == pytest.approx(SERVO_INERTIA - 1.7584e-5 + 6.0e-5, rel=1e-6)
    assert math.sqrt(m.stiffness / j) == pytest.approx(41.0, rel=1e-6)
    assert m.damping / (2.0 * j * 41.0) == pytest.approx(0.3, rel=1e-6)


def test_the_structure_counts_one_and_the_bandwidth_and_damping_ratio_replace_the_gains():
    cand = F.Candidate("x", "study", {_W: 29.0, _Z: 0.4, "mu_static": 0.9}, "servo")
    assert cand.n_fitted == 4  # ω_w, ζ, μ_s, the structure
    names = {d.name for d in cand.dims()}
    assert {_W, _Z} <= names and not {"manipulation_stiffness", "manipulation_damping"} & names


def test_the_draw_is_reproducible_in_its_box_and_keeps_the_collocated_readings_other_values():
    a, b = F.candidates(300, 22, ("servo",)), F.candidates(300, 22, ("servo",))
    assert [c.to_dict() for c in a] == [c.to_dict() for c in b]
    coll = F.candidates(300, 22, ("collocated",))
    study = [(s, c) for s, c in zip(a, coll) if s.kind == "study"]
    assert len(study) > 100
    for s, c in study:
        assert s.reading == "servo" and s.id == c.id
        assert {k: v for k, v in s.values.items() if k not in (_W, _Z)} == {
            k: v for k, v in c.values.items() if k not in ("manipulation_stiffness", "manipulation_damping")
        }
        assert 10.0 <= s.values[_W] <= 60.0 and 0.05 <= s.values[_Z] <= 1.5
        assert s.n_fitted == len(s.values) + 1 >= 3
    # log-uniform: about half of the ζ below the geometric mean of the range
    low = sum(s.values[_Z] < math.sqrt(0.05 * 1.5) for s, _ in study) / len(study)
    assert 0.35 < low < 0.65
    # the committed searches draw as before: servo is not among the default readings
    assert all(c.reading != "servo" for c in F.candidates(300, 21))


def test_a_servo_candidate_round_trips():
    for c in F.candidates(40, 22, ("servo", "collocated")):
        back = F.Candidate.from_dict(json.loads(json.dumps(c.to_dict())))
        assert back == c and back.n_fitted == c.n_fitted and back.overrides() == c.overrides()
