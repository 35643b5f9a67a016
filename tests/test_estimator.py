"""Pose estimator (study section 4, eqs 4.1-4.18): exact on consistent synthetic
contacts, the section 4.3 drop against ground truth, the angle bound with perfect
sensing, and the symmetric grasp."""

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Perception
from pen_estimator_node.core.estimator import PoseEstimator
from pen_hand.core.inprocess import run
from pen_lab.core.drop import drop_config
from pen_lab.core.experiments.traces import contact_phases

CFG = load_config()
W, TIP, I_P = CFG.get("pen.width"), CFG.get("finger.tip_radius"), CFG.get("pen.inertia")
R = TIP + 0.5 * W  # d + w/2
NAN = float("nan")
TS_NS = int(round(CFG.get("timing.sensor_period") * 1e9))


def rot(a, v):
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def perception(t_ns, theta, alpha, alpha_rate, r, r_lower, f_upper_pen=None, f_lower_pen=None):
    """Perception of a pen turned by α on a hand at θ, given the forces on the *pen* in
    the pen frame (None: that contact is not felt).  The felt force is their
    reaction, rotated from frame 1 into frame 2 (the inverse of eqs 4.5-4.6)."""
    fu = -rot(alpha, f_upper_pen) if f_upper_pen is not None else (NAN, NAN)
    fl = -rot(alpha, f_lower_pen) if f_lower_pen is not None else (NAN, NAN)
    up, lo = f_upper_pen is not None, f_lower_pen is not None
    return Perception(
        t_ns,
        up,
        lo,
        alpha if up else NAN,
        alpha if lo else NAN,
        alpha_rate if up else NAN,
        alpha_rate if lo else NAN,
        fu[0],
        fu[1],
        fl[0],
        fl[1],
        r,
        r_lower,
        theta,
        0.0,
        0.0,
        0.0,
    )


def frames(theta, alpha):
    q = theta + alpha
    e2 = np.array([-math.sin(theta), math.cos(theta)])
    u = np.array([math.cos(q), math.sin(q)])
    n = np.array([-math.sin(q), math.cos(q)])
    return q, e2, u, n


def two_samples(est, theta, alpha, accel, **kw):
    """Feed the same contact twice, the rate stepping by accel*T_s (eq 4.3)."""
    est.update(perception(0, theta, alpha, 0.0, **kw))
    return est.update(perception(TS_NS, theta, alpha, accel * TS_NS * 1e-9, **kw))


@pytest.mark.parametrize("theta, alpha", [(0.0, 0.0), (0.2, 0.3), (-0.5, -0.25)])
def test_lower_contact_alone_gives_the_exact_centre(theta, alpha):
    """eqs 4.4, 4.10 (one contact), 4.13, 4.15-4.18 with δ = 0: h = R/cos α̂ is the
    y2 distance from the fingertip centre to M, so the centre comes out exact."""
    q, e2, u, n = frames(theta, alpha)
    r_lower, s_lower = 0.0131, -0.021
    c = -r_lower * e2
    p = c - s_lower * u + R * n  # pen axis R above the fingertip centre
    normal, tangential = 0.06, 0.012  # on the pen: pushed up (+y1), friction along x1
    accel = (s_lower * normal + 0.5 * W * tangential) / I_P  # eq 4.10, lower contact only
    e = two_samples(PoseEstimator(CFG), theta, alpha, accel, r=0.02, r_lower=r_lower, f_lower_pen=(tangential, normal))
    assert e.detected and e.position_reliable
    assert e.angle == pytest.approx(q, abs=1e-15)
    assert e.accel == pytest.approx(accel, rel=1e-9)
    assert e.s_lower == pytest.approx(s_lower, abs=1e-12)
    assert e.s_upper == pytest.approx(s_lower + 2 * R * math.tan(alpha), abs=1e-12)  # eqs 4.4, 4.7
    assert (e.x, e.y) == pytest.approx(tuple(p), abs=1e-12)


def test_upper_contact_alone_gives_the_exact_centre():
    theta, alpha = 0.1, -0.2
    q, e2, u, n = frames(theta, alpha)
    r, s = 0.0135, 0.017
    p = r * e2 - s * u - R * n
    normal, tangential = 0.05, -0.01
    accel = (-s * normal - 0.5 * W * tangential) / I_P
    e = two_samples(PoseEstimator(CFG), theta, alpha, accel, r=r, r_lower=0.02, f_upper_pen=(tangential, -normal))
    assert e.s_upper == pytest.approx(s, abs=1e-12)
    assert (e.x, e.y) == pytest.approx(tuple(p), abs=1e-12)


@pytest.mark.parametrize("theta, alpha", [(0.0, 0.0), (0.3, 0.4), (-0.2, -0.6)])
def test_two_contacts_give_the_exact_centre(theta, alpha):
    """eqs 4.12 (denominator |F'_n| - |F_n|, typo of 4.11 corrected) and 4.14."""
    q, e2, u, n = frames(theta, alpha)
    p = np.array([0.004, -0.0007])
    t_u, t_l = (R + p @ n) / math.cos(alpha), (-R + p @ n) / math.cos(alpha)
    r, r_lower = t_u, -t_l
    s, s_lower = (t_u * e2 - p) @ u, (t_l * e2 - p) @ u
    f_u, f_l = np.array([0.01, -0.07]), np.array([-0.004, 0.11])  # on the pen, pen frame
    accel = (s * f_u[1] - 0.5 * W * f_u[0] + s_lower * f_l[1] + 0.5 * W * f_l[0]) / I_P  # eq 4.10
    e = two_samples(PoseEstimator(CFG), theta, alpha, accel, r=r, r_lower=r_lower, f_upper_pen=f_u, f_lower_pen=f_l)
    assert e.position_reliable
    assert (e.s_upper, e.s_lower) == pytest.approx((s, s_lower), abs=1e-12)
    assert (e.x, e.y) == pytest.approx(tuple(p), abs=1e-12)


def test_symmetric_grasp_holds_s_and_flags_the_position():
    """Equal and opposite normal forces: eq 4.12's denominator is 0; ŝ' is held, the
    estimate stays finite and says it is unreliable."""
    est = PoseEstimator(CFG)
    eps = CFG.get("pen_estimator.min_force_difference")
    kw = dict(r=R, r_lower=R)
    a = est.update(perception(0, 0.0, 0.0, 0.0, f_upper_pen=(0.0, -0.07), f_lower_pen=(0.0, 0.07), **kw))
    b = est.update(
        perception(TS_NS, 0.0, 0.0, 0.0, f_upper_pen=(0.0, -0.07), f_lower_pen=(0.0, 0.07 + 0.5 * eps), **kw)
    )
    for e in (a, b):
        assert e.detected and not e.position_reliable
        assert all(math.isfinite(v) for v in (e.x, e.y, e.s_upper, e.s_lower))
        assert e.s_lower == 0.0  # held from the home belief
    c = est.update(
        perception(2 * TS_NS, 0.0, 0.0, 0.0, f_upper_pen=(0.0, -0.07), f_lower_pen=(0.0, 0.07 + 2 * eps), **kw)
    )
    assert c.position_reliable


def test_no_contact_holds_the_last_detected_pose():
    est = PoseEstimator(CFG)
    theta, alpha = 0.1, 0.2
    seen = two_samples(est, theta, alpha, 0.0, r=0.02, r_lower=0.0131, f_lower_pen=(0.0, 0.05))
    gone = est.update(Perception(2 * TS_NS, False, False, *[NAN] * 8, 0.03, 0.03, 0.5, 0.0, 0.0, 3.0))
    assert not gone.detected
    assert (gone.x, gone.y, gone.angle, gone.rate) == (seen.x, seen.y, seen.angle, seen.rate)
    assert gone.accel == 0.0


@pytest.fixture(scope="module")
def drop():
    """The section 4.3 drop (hand locked, 16 mm surface gap, pen at x = 20 mm), perfect sensing."""
    return run(drop_config(gap=0.016, offset=0.02), duration=0.5)


def test_drop_angle_follows_truth_while_the_pen_is_felt(drop):
    """§4.3: q̂ is smooth through the whole event, not being computed from q̈."""
    tr, est = drop.truth, drop.estimate
    felt = est["detected"]
    err = np.abs(est["angle"] - tr["pen_angle"])
    assert felt.sum() > 40 and (~felt).sum() >= 3  # free fall first, felt after landing
    assert err[felt].max() < 5e-4  # measured 2.8e-4 rad
    # the pen turns by about 0.7 rad while q̂ follows it
    assert np.abs(tr["pen_angle"]).max() > 0.6


def test_drop_acceleration_follows_in_sustained_contact_not_at_impacts(drop):
    """Fig 4.3: eq 4.3 roughly follows the true q̈ but misses it where q̈ is large or
    changes fast (the contact events)."""
    tr, est = drop.truth, drop.estimate
    felt, steady, event = contact_phases(drop)
    err = est["accel"] - tr["pen_accel"]
    rms_true = np.sqrt(np.mean(tr["pen_accel"][steady] ** 2))
    assert steady.sum() > 30
    assert np.sqrt(np.mean(err[steady] ** 2)) < 0.2 * rms_true  # measured 0.10
    assert np.corrcoef(est["accel"][steady], tr["pen_accel"][steady])[0, 1] > 0.97  # measured 0.993
    assert np.abs(err[event]).max() > 5 * rms_true  # measured 1213 vs 40 rad/s^2


def test_drop_position_degrades_at_impacts_and_recovers_at_rest(drop):
    """Fig 4.4: the position, computed from the estimated q̈, is off by centimetres
    around the impacts while the angle stays right; at rest it is back within the
    δ ≈ 0 approximation of eq 4.15."""
    tr, est = drop.truth, drop.estimate
    felt = est["detected"]
    pos_err = np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"])
    worst = np.argmax(np.where(felt, pos_err, 0.0))
    assert pos_err[worst] > 0.02  # measured 93 mm
    assert abs(est["angle"][worst] - tr["pen_angle"][worst]) < 5e-4  # while q̂ is right
    assert pos_err[-1] < 5e-4  # at rest, measured 0.16 mm
    assert not est["position_reliable"][felt].all()  # eq 4.12 clamped at an impact


def test_angle_error_bound_with_perfect_sensing_in_the_grasped_oscillation():
    """With perfect sensing q̂ = θ̂ + α̂ (eq 4.1) is exact: the plant reports the
    contact angle of the same instant as the wrist angle, so the only error left
    is rounding (α is wrapped with atan2, and q goes through a quaternion)."""
    traj = run(CFG, duration=1.0)
    tr, est = traj.truth, traj.estimate
    assert est["detected"].all()
    err = np.abs(est["angle"] - tr["pen_angle"])
    assert err.max() < 1e-12  # measured 1.1e-16 rad
