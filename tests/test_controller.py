"""Impedance controller (study section 5): eq 5.3 from the estimated penetration,
eq 5.10 towards q_r = A sin(ωt), zero-order hold at the control period, and the
optional eq 5.1 in the controller (timing study)."""

import math

import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Estimate, Perception
from pen_controller_node.core.controller import ImpedanceController

CFG = load_config()
R = CFG.get("finger.tip_radius") + 0.5 * CFG.get("pen.width")
D_R, K_D = CFG.get("pen_controller.grasp.penetration_ref"), CFG.get("pen_controller.grasp.gain")
K_T, D_T = CFG.get("manipulation.stiffness"), CFG.get("manipulation.damping")
A, OMEGA = CFG.get("reference.amplitude"), CFG.get("reference.frequency")
NAN = float("nan")


def per(t_ns=0, r=R, r_lower=R, theta=0.0, r_rate=0.0, r_lower_rate=0.0):
    return Perception(
        t_ns, True, True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, -0.1, r, r_lower, theta, r_rate, r_lower_rate, 0.0
    )


def est(x=0.0, y=0.0, angle=0.0, rate=0.0, t_ns=0):
    return Estimate(t_ns, True, True, x, y, angle, 0.0, 0.0, rate, 0.0, 0.0, 0.0)


def test_grasp_force_is_eq_5_3_of_the_estimated_penetration():
    c = ImpedanceController(CFG)
    for delta in (0.0, 5.2e-5, D_R, 1.5e-4):
        du, dl = c.estimated_penetration(per(r=R - delta, r_lower=R - delta), est())
        assert (du, dl) == pytest.approx((delta, delta), abs=1e-15)
    cmd = c.compute(per(r=R - 5.2e-5, r_lower=R - 5.2e-5), est(), 0)
    # δ̂ = δ* < δ_r: both fingers close (negative = closing) with K_p,δ (δ_r - δ̂) (eq 5.3)
    assert cmd.finger_upper_force == pytest.approx(-K_D * (D_R - 5.2e-5))
    # with the study's δ_r = 8e-5 m that is m g / (2 μ_d), the study's design of eq 5.7 (the default's
    # δ_r is fitted, issue 13: it squeezes harder)
    study = ImpedanceController(CFG.with_overrides({"pen_controller.grasp.penetration_ref": 8.0e-5}))
    m, g, mu = CFG.get("pen.mass"), CFG.get("gravity"), CFG.get("friction.mu_dynamic")
    squeeze = study.compute(per(r=R - 5.2e-5, r_lower=R - 5.2e-5), est(), 0).finger_upper_force
    assert squeeze == pytest.approx(-m * g / (2 * mu), rel=0.02)
    assert cmd.finger_lower_force == pytest.approx(cmd.finger_upper_force)
    # too deep: the finger opens
    assert c.compute(per(r=R - 2 * D_R, r_lower=R - 2 * D_R), est(), 0).finger_upper_force == pytest.approx(K_D * D_R)


def test_penetration_follows_the_estimated_pose_not_the_fingers_alone():
    c = ImpedanceController(CFG)
    # the pen believed 0.1 mm higher: the upper fingertip is deeper in it, the lower one out of it
    du, dl = c.estimated_penetration(per(r=R, r_lower=R), est(y=1e-4))
    assert (du, dl) == pytest.approx((1e-4, -1e-4), abs=1e-15)
    # hand and pen turned together: nothing changes
    theta = 0.6
    du, dl = c.estimated_penetration(per(r=R - 3e-5, r_lower=R - 3e-5, theta=theta), est(angle=theta))
    assert (du, dl) == pytest.approx((3e-5, 3e-5), abs=1e-15)
    # pen turned by α relative to the hand: the fingers must open by R (1/cos α - 1) to just touch
    alpha = 0.5
    rr = R / math.cos(alpha)
    assert c.estimated_penetration(per(r=rr, r_lower=rr), est(angle=alpha)) == pytest.approx((0.0, 0.0), abs=1e-15)


def test_wrist_torque_is_eq_5_10_towards_the_sine_reference():
    c = ImpedanceController(CFG)
    t = 0.123
    q_r, q_r_rate = A * math.sin(OMEGA * t), A * OMEGA * math.cos(OMEGA * t)
    assert c.reference(t) == pytest.approx((q_r, q_r_rate))
    cmd = c.compute(per(t_ns=int(t * 1e9)), est(angle=0.2, rate=-1.0), int(t * 1e9))
    assert cmd.t_ns == int(t * 1e9)  # stamped with the tick it answers
    assert cmd.wrist_torque == pytest.approx(K_T * (q_r - 0.2) + D_T * (q_r_rate + 1.0), rel=1e-12)


def test_command_is_held_between_control_updates():
    ts = CFG.get("timing.sensor_period")
    cfg = CFG.with_overrides({"timing.control_period": 3 * ts})
    c = ImpedanceController(cfg)
    ticks = [int(round(k * ts * 1e9)) for k in range(9)]
    cmds = [c.update(per(t_ns=tk), est(angle=0.01 * k), tk) for k, tk in enumerate(ticks)]
    for k in range(9):
        # the efforts are held; each re-emission answers its own tick
        assert cmds[k].as_list() == cmds[3 * (k // 3)].as_list() and cmds[k].t_ns == ticks[k]
    assert cmds[0].as_list() != cmds[3].as_list() != cmds[6].as_list()


def test_reference_follows_the_control_tick_not_the_sample_stamp():
    # a perception sensed 30 ms ago: the study's law still tracks q_r at the tick it answers
    c = ImpedanceController(CFG)
    now = int(0.25e9)
    cmd = c.compute(per(t_ns=now - int(30e6)), est(), now)
    q_r, q_r_rate = c.reference(0.25)
    assert cmd.wrist_torque == pytest.approx(K_T * q_r + D_T * q_r_rate, rel=1e-12)


def test_finger_servo_in_the_controller_is_eq_5_1():
    kp, kd, kv = 729.0, 10.4, 10.0
    cfg = CFG.with_overrides(
        {
            "pen_controller.finger_servo.enabled": True,
            "pen_controller.grasp.gain": 0.0,
            "pen_controller.manipulation.stiffness": 0.0,
            "pen_controller.manipulation.damping": 0.0,
        }
    )
    c = ImpedanceController(cfg)
    # fingers shifted up by 1 mm and moving up: both pushed back down (upper closes, lower opens)
    cmd = c.compute(per(r=R + 1e-3, r_lower=R - 1e-3, r_rate=0.01, r_lower_rate=-0.01), est(), 0)
    assert cmd.finger_upper_force == pytest.approx(-kp * 1e-3 - kd * 0.01 - kv * 0.01)
    assert cmd.finger_lower_force == pytest.approx(kp * 1e-3 + kd * 0.01 + kv * 0.01)
    # off by default: the hand runs it
    assert not ImpedanceController(CFG).servo
