"""The midpoint reading of eq 4.3 and the held offset along the pen
(``pen_estimator.acceleration_instant``, ``.hold_offset_when_unsolvable``; docs/model.md,
"[A-estimator-midpoint]"): exact where its premise holds, and better than the study's
reading in the default oscillation and the section 4.3 drop, with perfect sensing."""

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Perception
from pen_estimator_node.core.estimator import READINGS, PoseEstimator
from pen_hand.core.inprocess import run
from pen_lab.core.drop import drop_config
from pen_lab.core.experiments.defaults import DROP_FIGURE_DURATION, DROP_GAP, DROP_OFFSET
from pen_lab.core.experiments.traces import contact_phases

CFG = load_config()
STUDY, MIDPOINT = (CFG.with_overrides(READINGS[k]) for k in ("study", "midpoint"))
HOLD_ONLY = CFG.with_overrides({"pen_estimator.hold_offset_when_unsolvable": True})
W, TIP, I_P, L = (CFG.get(k) for k in ("pen.width", "finger.tip_radius", "pen.inertia", "pen.length"))
R = TIP + 0.5 * W  # d + w/2
HW = 0.5 * W
TS = CFG.get("timing.sensor_period")
TS_NS = int(round(TS * 1e9))
NAN = float("nan")


def lower_alone(t_ns, theta, alpha, rate, r_lower, tangential, normal):
    """A perception with the lower contact alone, given the force on the *pen* in the pen frame."""
    c, s = math.cos(alpha), math.sin(alpha)
    fx, fy = -(c * tangential - s * normal), -(s * tangential + c * normal)  # felt = -R(α) F_pen
    return Perception(t_ns, False, True, NAN, alpha, NAN, rate, NAN, NAN, fx, fy, 0.02, r_lower, theta, 0.0, 0.0, 0.0)


def centre(theta, alpha, r_lower, s_lower):
    """The pen centre when the lower fingertip centre is at -r_lower e2 and touches at ŝ' (δ = 0)."""
    q = theta + alpha
    e2 = np.array([-math.sin(theta), math.cos(theta)])
    u, n = np.array([math.cos(q), math.sin(q)]), np.array([-math.sin(q), math.cos(q)])
    return -r_lower * e2 - s_lower * u + R * n


def pos_err(traj):
    tr, est = traj.truth, traj.estimate
    return np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"])


def test_the_default_is_the_studys_reading():
    """The reproduction is the study's: q̈ of eq 4.3 at t_k, ŝ' held and clamped at ±L/2."""
    e = CFG.estimator
    assert (e.acceleration_instant, e.hold_offset_when_unsolvable) == ("end", False)
    assert all(CFG.get(k) == v for k, v in READINGS["study"].items())


@pytest.mark.parametrize("theta, alpha", [(0.0, 0.0), (0.2, 0.3), (-0.4, -0.25)])
def test_midpoint_is_exact_when_the_force_changes_linearly_over_the_interval(theta, alpha):
    """Contact fixed on the pen, normal force ramping from N0 to N1: q̈ = (ŝ'N + (w/2)T)/I is
    linear in t, so eq 4.3's difference of the exact rates is q̈ at t_k - T_s/2, which the
    mean of the two samples' forces balances exactly.  The study's reading balances it with
    N1 instead and puts the pen off by millimetres."""
    r_lower, s_lower, tang = 0.0131, -0.021, 0.012
    n0, n1 = 0.03, 0.09
    acc0, acc1 = ((s_lower * n + HW * tang) / I_P for n in (n0, n1))
    rate1 = 0.5 * (acc0 + acc1) * TS  # the exact rate change over the interval
    samples = [
        lower_alone(0, theta, alpha, 0.0, r_lower, tang, n0),
        lower_alone(TS_NS, theta, alpha, rate1, r_lower, tang, n1),
    ]
    mid, study = PoseEstimator(MIDPOINT), PoseEstimator(STUDY)
    (m, s) = ([est.update(p) for p in samples][-1] for est in (mid, study))
    assert m.position_reliable and m.accel == s.accel == pytest.approx(rate1 / TS, rel=1e-12)
    assert m.s_lower == pytest.approx(s_lower, abs=1e-12)
    assert (m.x, m.y) == pytest.approx(tuple(centre(theta, alpha, r_lower, s_lower)), abs=1e-12)
    # the study's reading: eq 4.12 at t_k, with this sample's force only
    assert s.s_lower == pytest.approx((I_P * rate1 / TS - HW * tang) / n1, abs=1e-12)
    assert abs(s.s_lower - s_lower) > 5e-3  # 7 mm here


def test_held_offset_keeps_the_centre_where_it_was_on_the_pen_instead_of_clamping():
    """A q̈ that eq 4.10 can only balance with a contact beyond the pen's end: the study's
    reading clamps ŝ' at -L/2 (the centre jumps by centimetres), the held offset keeps
    M's last offset along the pen.  Both flag the position unreliable."""
    theta, alpha, r_lower, tang, normal = 0.1, 0.2, 0.0131, 0.0, 0.05
    first = lower_alone(0, theta, alpha, 0.0, r_lower, tang, normal)  # no history: q̈ = 0, ŝ' = 0
    wild = lower_alone(TS_NS, theta, alpha, -2.0 * L * normal / I_P * TS, r_lower, tang, normal)  # ŝ' = -2L
    clamp, hold = PoseEstimator(STUDY), PoseEstimator(HOLD_ONLY)
    e0 = clamp.update(first)
    assert e0.position_reliable and e0.s_lower == 0.0
    assert hold.update(first) == e0
    c, h = clamp.update(wild), hold.update(wild)
    assert not c.position_reliable and not h.position_reliable
    assert c.s_lower == pytest.approx(-0.5 * L)  # the clamp at the pen's end
    lam = 2 * R * math.tan(alpha)
    assert 0.5 * (h.s_upper + h.s_lower) == pytest.approx(0.5 * (e0.s_upper + e0.s_lower), abs=1e-15)
    assert h.s_upper - h.s_lower == pytest.approx(lam, abs=1e-15)  # eq 4.7 about the held M


def test_held_offset_in_a_symmetric_grasp_holds_M_not_the_lower_contact():
    """Eq 4.12's denominator vanishes (equal and opposite normal forces) while the pen rolls
    (α̂ changes): the held offset keeps (ŝ + ŝ')/2, so the centre stays put on the pen;
    holding ŝ' alone moves it by the change of λ/2."""
    theta, r = 0.0, R
    est, study = PoseEstimator(HOLD_ONLY), PoseEstimator(STUDY)

    def two(t_ns, alpha, fu, fl):
        c, s = math.cos(alpha), math.sin(alpha)
        felt = [(-(c * f[0] - s * f[1]), -(s * f[0] + c * f[1])) for f in (fu, fl)]
        return Perception(t_ns, True, True, alpha, alpha, 0.0, 0.0, *felt[0], *felt[1], r, r, theta, 0.0, 0.0, 0.0)

    a = two(0, 0.1, (0.0, -0.07), (0.0, 0.11))  # solvable: ŝ' from q̈ = 0
    b = two(TS_NS, 0.3, (0.0, -0.07), (0.0, 0.07))  # a couple: unsolvable
    for e in (est, study):
        e.update(a)
    ea_h, eb_h = est.last_estimate, est.update(b)
    ea_s, eb_s = study.last_estimate, study.update(b)
    assert ea_h is not None and ea_s is not None
    assert not eb_h.position_reliable and not eb_s.position_reliable
    assert eb_h.s_upper + eb_h.s_lower == pytest.approx(ea_h.s_upper + ea_h.s_lower, abs=1e-15)
    assert eb_s.s_lower == ea_s.s_lower  # the study's: ŝ' held, so M moves along the pen
    moved = 0.5 * (eb_s.s_upper + eb_s.s_lower) - 0.5 * (ea_s.s_upper + ea_s.s_lower)
    assert moved == pytest.approx(R * (math.tan(0.3) - math.tan(0.1)), rel=1e-12)


# ------------------------------------------------------------------ closed loop, perfect sensing
@pytest.fixture(scope="module")
def oscillation():
    """The default grasped oscillation (A = 0.7 rad, ω = 19 rad/s), 5 s, in both readings."""
    return {k: run(c, duration=5.0) for k, c in (("study", STUDY), ("midpoint", MIDPOINT))}


@pytest.fixture(scope="module")
def drop():
    """The section 4.3 drop (hand locked, 16 mm gap, pen at x = 20 mm), in both readings."""
    return {
        k: run(drop_config(gap=DROP_GAP, offset=DROP_OFFSET, base=c), duration=DROP_FIGURE_DURATION)
        for k, c in (("study", STUDY), ("midpoint", MIDPOINT))
    }


def test_midpoint_reading_halves_the_position_error_in_the_default_oscillation(oscillation):
    """Measured (default set r14-000065, issue 10 plant): rms 24.4 -> 7.9 mm, median 5.35 -> 1.25 mm,
    max 65.7 -> 42.1 mm (the round-1 set, old plant: 29.3 -> 12.2, 3.48 -> 1.01, 66.1 -> 57.6 mm)."""
    e = {k: pos_err(t) for k, t in oscillation.items()}
    rms = {k: float(np.sqrt(np.mean(v**2))) for k, v in e.items()}
    med = {k: float(np.median(v)) for k, v in e.items()}
    assert 0.015 < rms["study"] < 0.04 and 0.002 < med["study"] < 0.008  # today's, the study's reading
    assert rms["midpoint"] < 0.6 * rms["study"]
    assert med["midpoint"] < 0.5 * med["study"]
    assert e["midpoint"].max() < e["study"].max()
    # the option leaves the loop alone: the controller reads q̂ and the offset across the pen, not along it
    a, b = (oscillation[k].truth["pen_angle"] for k in ("study", "midpoint"))
    assert np.abs(a - b).max() < 1e-9


def test_eq_4_3_is_centred_at_the_middle_of_its_interval(oscillation):
    """Eq 4.3's backward difference of exact rates is q̈ averaged over [t_k - T_s, t_k]: it
    matches the true q̈ at t_k - T_s/2 far better than at t_k, where the study reads it."""
    traj = oscillation["midpoint"]
    f = traj.fine
    true_fine = np.gradient(f["pen_rate"], f["t"])
    _, steady, _ = contact_phases(traj)
    est = traj.estimate["accel"][steady]
    at_end = traj.truth["pen_accel"][steady]
    at_mid = np.interp(traj.t[steady] - 0.5 * TS, f["t"], true_fine)
    err_end, err_mid = (float(np.sqrt(np.mean((est - a) ** 2))) for a in (at_end, at_mid))
    assert err_mid < 0.3 * err_end  # measured 16.6 vs 118 rad/s² (0.14)


def test_midpoint_reading_lowers_the_worst_case_of_the_drop(drop):
    """Fig 4.4: the worst position error while the pen is felt, 49.4 -> 16.7 mm; at rest both
    are back within the δ ≈ 0 of eq 4.15."""
    worst = {}
    for k, traj in drop.items():
        felt = traj.estimate["detected"]
        e = pos_err(traj)
        worst[k] = float(e[felt].max())
        assert e[-1] < 5e-4
    assert worst["study"] > 0.04  # today's: 49 mm
    assert worst["midpoint"] < 0.5 * worst["study"]
    # the hand is locked: both readings see the same drop
    assert np.array_equal(drop["study"].truth["pen_angle"], drop["midpoint"].truth["pen_angle"])


@pytest.mark.slow
def test_midpoint_needs_the_held_offset_in_the_drop():
    """Why the midpoint reading comes with the held offset (READINGS["midpoint"]): on its own
    it puts more impact samples beyond the pen's end, and the clamp at L/2 turns them into a
    worse drop (95 mm worst, against 49 mm for the study's reading and 17 mm with the hold)."""
    alone = CFG.with_overrides({"pen_estimator.acceleration_instant": "midpoint"})
    traj = run(drop_config(gap=DROP_GAP, offset=DROP_OFFSET, base=alone), duration=DROP_FIGURE_DURATION)
    felt = traj.estimate["detected"]
    assert pos_err(traj)[felt].max() > 0.06


def test_the_report_carries_both_readings(tmp_path):
    """Figs 4.3-4.4 and report.json's drop figures hold both readings; report.md quotes both."""
    from pen_lab.core.experiments.report import drop_figures, estimator_readings
    from pen_lab.core.experiments.report_markdown import _readings_line

    d = drop_figures(CFG, tmp_path, duration=0.3)
    for name in ("fig_4_3_estimator_accel.png", "fig_4_4_estimator_position.png"):
        assert (tmp_path / name).stat().st_size > 5000
    r = d["readings"]
    assert r["study"]["max_position_error_mm"] == d["max_position_error_mm"]  # the default is the study's
    assert r["midpoint"]["max_position_error_mm"] < 0.5 * r["study"]["max_position_error_mm"]
    assert r["midpoint"]["accel_rms_error_steady"] < 0.3 * r["study"]["accel_rms_error_steady"]
    osc = estimator_readings(CFG, duration=1.0)
    assert osc["midpoint"]["rms_position_error_mm"] < osc["study"]["rms_position_error_mm"]
    line = _readings_line(r, osc)
    for src in (osc, r):
        for name in ("study", "midpoint"):
            assert f"{src[name]['max_position_error_mm']:.3g}" in line
