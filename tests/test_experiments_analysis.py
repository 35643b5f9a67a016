"""Resonance (eq 6.6), loop squareness and the claim scores on data of known answer."""

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments import claims
from pen_lab.core.experiments.resonance import (
    peak,
    resonant_frequency,
    resonant_frequency_cfg,
    self_consistent,
    study_band,
)
from pen_lab.core.experiments.shapes import ELLIPSE_SQUARENESS, loop_area, squareness


def test_eq_6_6_gives_the_studys_band():
    # section 6.1: delta from 6e-5 to 8e-5 m -> 18.3 to 22.7 rad/s
    lo, hi = study_band()
    assert lo == pytest.approx(18.3, abs=0.05)
    assert hi == pytest.approx(22.7, abs=0.05)
    # and with the default configuration's geometry and contact law, the same
    lo2, hi2 = study_band(load_config())
    assert (lo2, hi2) == pytest.approx((lo, hi), rel=1e-3)


def test_eq_6_6_shape():
    w = resonant_frequency(np.array([-1e-5, 0.0, 5e-5, 1e-4]), 2e5, 8.89e-3, 8e-3, 1.5, 7.0999e-6)
    assert np.isnan(w[0]) and np.isnan(w[1])  # no contact, no restoring torque
    assert w[3] > w[2] > 0  # stiffer with deeper penetration (a > 0)
    # omega_r^2 scales as delta^a for delta << d + w/2
    assert (w[3] / w[2]) ** 2 == pytest.approx(2**1.5, rel=0.01)
    assert resonant_frequency_cfg(load_config(), 6e-5) == pytest.approx(18.3, abs=0.05)


def test_peak_and_self_consistent_crossing():
    w = np.arange(1.0, 11.0)
    v = -((w - 6.0) ** 2)
    assert peak(w, v) == (6.0, 0.0)
    held = w != 6.0
    assert peak(w, v, held)[0] in (5.0, 7.0)
    assert self_consistent(w, np.full(10, 4.5)) == [pytest.approx(4.5)]


def test_squareness_of_known_loops():
    s = np.linspace(0, 2 * math.pi, 2001)[:-1]
    assert squareness(np.sin(s), np.cos(s)) == pytest.approx(ELLIPSE_SQUARENESS, abs=1e-3)
    # triangle wave in q: q_dot is +-const -> a rectangle in (q, q_dot)
    tri = 2 / math.pi * np.arcsin(np.sin(s))
    tri_rate = np.gradient(tri, s)
    assert squareness(tri, tri_rate) > 0.95
    # a figure-eight encloses two lobes of opposite sign: far from square
    assert squareness(np.sin(s), np.sin(2 * s)) < 0.1
    assert loop_area([0, 1, 1, 0], [0, 0, 1, 1]) == pytest.approx(1.0)


def _row(w, q, th, lost=False, period=None, sq=float("nan")):
    return {
        "omega": w,
        "q_max": q,
        "theta_max": th,
        "pen_lost": lost,
        "fault": None,
        "period": {"period": period, "label": f"period-{period}" if period else "aperiodic"},
        "squareness": sq,
    }


def study_like_rows():
    """A frequency response with every feature the study claims."""
    rows = []
    for w in claims.SCORE_OMEGAS:
        if w < 4:
            rows.append(_row(w, 0.7, 0.7))
        elif w <= 25:
            rows.append(_row(w, 1.0 + 0.5 * math.exp(-(((w - 19) / 4) ** 2)), 0.5, sq=0.9))
        elif w < 45:
            rows.append(_row(w, 0.8, 0.4, lost=True))
        else:
            rows.append(_row(w, 0.1, 0.15, period=2 if w == 58 else 1))
    return rows


def test_claims_all_reproduced_on_study_like_data():
    sc = claims.score_claims(study_like_rows())
    assert {k: v.verdict for k, v in sc.items()} == {k: "reproduced" for k in "abcdef"}
    assert claims.total(sc) == pytest.approx(6.0)


def test_claims_fail_when_the_feature_is_absent():
    rows = study_like_rows()
    # pen turning with the hand everywhere, never lost, period 1 at 58, sinusoidal portraits
    flat = [_row(r["omega"], 0.5, 0.5, period=1, sq=ELLIPSE_SQUARENESS) for r in rows]
    sc = claims.score_claims(flat)
    for k in "acdef":
        assert sc[k].verdict == "not", k
    # a peak at 8 rad/s is not "near 19"
    peaked = [_row(r["omega"], 2.0 if r["omega"] == 8 else 1.0, 0.5) for r in rows]
    assert claims.score_claims(peaked)["b"].score < claims.REPRODUCED
    # missing frequencies are "not tested", not failures
    assert claims.score_claims([_row(19.0, 1, 1)])["c"].verdict == "not tested"


def test_a_loop_with_lobes_is_not_square():
    s = np.linspace(0, 2 * math.pi, 4001)[:-1]
    # q with an extra wiggle: q_dot changes sign 4 times per period
    q = np.sin(s) + 0.4 * np.sin(3 * s)
    from pen_lab.core.experiments.shapes import reversals

    assert reversals(np.gradient(q, s)) > 2
    assert squareness(q, np.gradient(q, s)) == 0.0
    assert reversals(np.cos(s)) == 2


def test_a_held_point_too_short_for_a_squareness_is_not_called_lost():
    """A --quick report said "at 4: lost" of a point held for less than one forcing period (found by a review)."""
    from pen_lab.core.experiments.claims import score_claims

    rows = [
        {"omega": w, "q_max": 0.9, "theta_max": 0.7, "pen_lost": w == 12.0, "fault": None, "squareness": float("nan")}
        for w in (4.0, 12.0, 20.0)
    ]
    detail = score_claims(rows)["f"].detail
    assert "4: n/a (too short)" in detail and "12: lost" in detail, detail
