"""PredictiveController (delay-tolerant grasp and pen-angle control, beyond §7.2).

Unit tests of the parts, then closed-loop in-process tests with delay and jitter.
"""

import dataclasses
import math

import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Estimate, Perception
from pen_controller_node.core.predictive import PredictiveController, squeeze_force
from pen_hand.core.inprocess import run

CFG = load_config(overrides={"pen_controller.kind": "predictive"})
GAINS = CFG.controller.predictive
REACH = CFG.get("finger.tip_radius") + 0.5 * CFG.get("pen.width")
M_P, G = CFG.get("pen.mass"), CFG.get("gravity")
MS = 1_000_000


def per(t_ns=0, r=REACH, r_lower=REACH, theta=0.0, theta_rate=0.0):
    return Perception(
        t_ns, True, True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, -0.1, r, r_lower, theta, 0.0, 0.0, theta_rate
    )


def est(t_ns=0, x=0.0, y=0.0, angle=0.0, rate=0.0):
    return Estimate(t_ns, True, True, x, y, angle, 0.0, 0.0, rate, 0.0, 0.0, 0.0)


def test_feed_forward_squeeze_meets_the_eq_5_5_friction_requirement():
    g = GAINS
    need = M_P * G / (2 * g.mu_dynamic)  # eq 5.5
    assert squeeze_force(M_P, G, g) == pytest.approx(g.squeeze_factor * need)
    assert squeeze_force(M_P, G, g) >= need  # σ >= 1
    # and it holds against the friction the plant really has (pen_sim's μ_d)
    assert squeeze_force(M_P, G, g) >= M_P * G / (2 * CFG.get("friction.mu_dynamic"))
    # at δ̂ = δ_ff (where that force sits in a still contact, eq 5.6) the command is exactly -F_ff
    c = PredictiveController(CFG)
    d = c.squeeze_penetration
    assert g.contact_stiffness * d**g.contact_exponent == pytest.approx(c.squeeze)
    f_u, f_l = c.grasp(per(r=REACH - d, r_lower=REACH - d), est())
    assert (f_u, f_l) == pytest.approx((-c.squeeze, -c.squeeze), rel=1e-9)
    # deeper than δ_ff opens (less squeeze), shallower closes harder, bounded by max_squeeze
    f_deep, _ = c.grasp(per(r=REACH - 2 * d, r_lower=REACH - 2 * d), est())
    f_apart, _ = c.grasp(per(r=REACH + 0.05, r_lower=REACH + 0.05), est())
    assert -c.squeeze < f_deep < 0.0
    assert f_apart == pytest.approx(-g.max_squeeze)


def test_grasp_correction_is_inside_the_small_gain_bound():
    # loop gain K_g / (dF_n/dδ at δ_ff) < 1: the grasp loop is stable for any delay
    g = GAINS
    c = PredictiveController(CFG, g)
    k_n = g.contact_exponent * g.contact_stiffness * c.squeeze_penetration ** (g.contact_exponent - 1)
    assert g.grasp_gain / k_n < 0.5
    # the study's eq 5.7 gain is outside it at its own operating point δ* (eq 5.6): the reason
    # it loses a still grasp with 30 ms of delay
    d_star = (M_P * G / (2 * g.mu_dynamic * g.contact_stiffness)) ** (1 / g.contact_exponent)
    k_star = g.contact_exponent * g.contact_stiffness * d_star ** (g.contact_exponent - 1)
    assert CFG.get("pen_controller.grasp.gain") / k_star > 1.0


def _unpredicted_torque(g, c, p, e, t):
    q_r, q_r_rate = c.reference(t)
    return (
        g.stiffness * (q_r - e.angle)
        + g.damping * (q_r_rate - e.rate)
        - g.wrist_damping * (p.wrist_rate - g.wrist_ratio * q_r_rate)
        - g.wrist_stiffness * (p.wrist_angle - g.wrist_ratio * q_r)
    )


def test_zero_delay_and_zero_age_reduce_to_the_unpredicted_law():
    g = dataclasses.replace(GAINS, motor_latency=0.0, hold_lead=0.0, latency_search=0.0)
    c = PredictiveController(CFG, g)
    t_ns = 0
    for k, (theta, thd, q, qd) in enumerate([(0.1, 2.0, 0.3, -5.0), (-0.2, -1.0, 0.5, 7.0), (0.4, 3.0, -0.6, 1.0)]):
        t_ns = k * 10 * MS
        p, e = per(t_ns, theta=theta, theta_rate=thd), est(t_ns, angle=q, rate=qd)
        cmd = c.update(p, e, t_ns)
        assert c.horizon == 0.0
        assert c.predicted == (theta, thd, q, qd)
        assert cmd.wrist_torque == pytest.approx(_unpredicted_torque(g, c, p, e, t_ns * 1e-9), rel=1e-12, abs=1e-15)


def test_prediction_changes_the_command_when_the_data_are_old():
    g = GAINS
    c = PredictiveController(CFG, g)
    p, e = per(0, theta=0.1, theta_rate=2.0), est(0, angle=0.3, rate=-5.0)
    cmd = c.update(p, e, 50 * MS)  # data 50 ms old
    assert c.horizon == pytest.approx(0.05 + g.motor_latency + g.hold_lead * 0.01)
    assert cmd.wrist_torque != pytest.approx(_unpredicted_torque(g, c, p, e, c.horizon))


def test_forward_model_rolls_a_free_wrist_under_the_sent_torques_after_the_motor_latency():
    g = dataclasses.replace(GAINS, motor_latency=0.03, coupling_scale=0.0, coupling_damping=0.0, model_step=1e-4)
    c = PredictiveController(CFG, g)
    inertia = c.wrist_inertia(per())
    torque = 1e-3
    c.sent.append((0, torque))  # issued at t = 0, acts from t = 30 ms
    th, thd, q, qd = c.predict((0.0, 1.0, 0.0, 0.0), 0, 100 * MS, inertia)
    acting = 0.07
    assert thd == pytest.approx(1.0 + torque / inertia * acting, rel=1e-6)
    assert th == pytest.approx(0.1 + 0.5 * torque / inertia * acting**2, rel=2e-3)
    assert (q, qd) == (0.0, 0.0)  # no coupling: the pen does not move
    # before the latency has passed the torque has not acted
    th, thd, *_ = c.predict((0.0, 1.0, 0.0, 0.0), 0, 30 * MS, inertia)
    assert thd == pytest.approx(1.0)


def test_forward_model_rolling_mode_is_eq_6_6():
    # with the wrist held (huge inertia) the pen oscillates at ω_r² = k_c / I_p (eq 6.6)
    g = dataclasses.replace(GAINS, coupling_damping=0.0, model_step=1e-5, max_horizon=1.0)
    c = PredictiveController(CFG, g)
    w_r = math.sqrt(c.coupling / CFG.get("pen.inertia"))
    assert 18.0 < w_r < 25.0  # the study's 18.3-22.7 rad/s band, at δ_ff
    half_period = math.pi / w_r
    _, _, q, _ = c.predict((0.0, 0.0, 0.1, 0.0), 0, int(half_period * 1e9), 1e3)
    assert q == pytest.approx(-0.1, abs=2e-3)


def test_latency_identifier_recovers_the_motor_latency_of_a_model_plant():
    # the plant is the forward model itself, driven by the controller's commands 40 ms late and
    # sensed 20 ms late; the identifier starts from the prior (50 ms) and must find 40 ms
    g = GAINS
    c = PredictiveController(CFG, g)
    plant = PredictiveController(CFG, dataclasses.replace(g, motor_latency=0.04))
    inertia = c.wrist_inertia(per())
    state, history = (0.0, 0.0, 0.0, 0.0), [(0, (0.0, 0.0, 0.0, 0.0))]
    for k in range(150):
        now = k * 10 * MS
        t_s, sensed = history[max(0, k - 2)]
        cmd = c.update(per(t_s, theta=sensed[0], theta_rate=sensed[1]), est(t_s, angle=sensed[2], rate=sensed[3]), now)
        plant.sent.append((now, cmd.wrist_torque))
        state = plant.predict(state, now, now + 10 * MS, inertia)
        history.append((now + 10 * MS, state))
    assert c.latency_ns == 40 * MS
    assert max(abs(x) for x in state) > 0.1  # the test excited the model
    # what the node logs per sample: the latency in use and the horizon (20 ms sensed late + 40 ms
    # motor latency + the hold lead of half a period)
    assert c.notes() == {"motor_latency_ns": 40 * MS, "horizon_ns": 65 * MS}


def test_reference_and_hold():
    c = PredictiveController(CFG.with_overrides({"timing.control_period": 0.02}))
    a, w, tr = CFG.get("reference.amplitude"), CFG.get("reference.frequency"), c.gains.ramp_time
    t = tr + 0.1
    assert c.reference(t) == pytest.approx((a * math.sin(w * t), a * w * math.cos(w * t)))
    # the soft start: 0 at t = 0, the rate is the derivative of the angle, continuous at T_r
    assert c.reference(0.0) == (0.0, 0.0)
    for t in (0.3 * tr, 0.7 * tr, tr - 1e-7):
        h = 1e-7
        assert c.reference(t)[1] == pytest.approx((c.reference(t + h)[0] - c.reference(t - h)[0]) / (2 * h), rel=1e-4)
    assert c.reference(tr - 1e-9) == pytest.approx(c.reference(tr + 1e-9), abs=1e-6)
    first = c.update(per(0), est(0), 0)
    held = c.update(per(10 * MS, theta=0.5), est(10 * MS, angle=0.5), 10 * MS)
    # zero-order hold over the 20 ms control period: the same efforts, answering its own tick
    assert held.as_list() == first.as_list() and (first.t_ns, held.t_ns) == (0, 10 * MS)
    c.reset()
    assert len(c.sent) == 0 and c.count == 0


# ------------------------------------------------------------------------ closed loop
@pytest.mark.parametrize("inbound,outbound", [(0, 0), (2, 3), (5, 5)])
def test_closed_loop_keeps_the_pen_with_delay(inbound, outbound):
    cfg = CFG.with_overrides({"pen_sensors.delay_samples": inbound, "pen_sim.hand.command_delay_samples": outbound})
    s = run(cfg, duration=3.0, record_rate_hz=None).summary()
    assert not s["pen_lost"], s["lost_reason"]
    assert s["q_max"] > 0.5  # it still wiggles
    assert s["q_max"] > s["theta_max"]  # the pen turns further than the wrist


def test_closed_loop_keeps_the_pen_with_jitter_on_both_channels():
    from pen_lab.core.experiments.delays import delay_overrides

    cfg = CFG.with_overrides(delay_overrides(10, jitter_samples=3))  # 100 ms + 0-30 ms on each side
    s = run(cfg, duration=5.0, record_rate_hz=None).summary()
    assert not s["pen_lost"], s["lost_reason"]
    # the hand's playout turned the jittered motor delay into a steady one
    assert s["command_age_ms_p50"] == s["command_age_ms_p99"]


def test_study_controller_loses_the_pen_where_the_predictive_keeps_it():
    cfg = CFG.with_overrides(
        {"pen_controller.kind": "study", "pen_sensors.delay_samples": 2, "pen_sim.hand.command_delay_samples": 2}
    )
    assert run(cfg, duration=3.0, record_rate_hz=None).summary()["pen_lost"]
