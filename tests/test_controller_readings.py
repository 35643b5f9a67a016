"""Readings of eq 5.10 (``pen_controller.manipulation.*``, docs/model.md [A-readings]): what is fed
back, whether D_T sees q̇_r, the unit of K_T and D_T, and the rate; the defaults are the literal reading."""

import math

import pytest

from pen_common.core.params import ConfigError, load_config
from pen_common.core.records import Estimate, Perception
from pen_controller_node.core.controller import ImpedanceController
from pen_hand.core.inprocess import check_continuous, run

CFG = load_config()
K_T, D_T = CFG.get("manipulation.stiffness"), CFG.get("manipulation.damping")
A, OMEGA = CFG.get("reference.amplitude"), CFG.get("reference.frequency")
R = CFG.get("finger.tip_radius") + 0.5 * CFG.get("pen.width")
T_NS = 30_000_000  # a tick where q_r and q̇_r are both non-zero


def per(theta=0.0, theta_rate=0.0):
    return Perception(T_NS, True, True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, -0.1, R, R, theta, 0.0, 0.0, theta_rate)


def est(angle=0.0, rate=0.0):
    return Estimate(T_NS, True, True, 0.0, 0.0, angle, 0.0, 0.0, rate, 0.0, 0.0, 0.0)


def torque(overrides, theta=0.2, theta_rate=-1.5, angle=0.5, rate=3.0):
    c = ImpedanceController(CFG.with_overrides(overrides))
    return c.compute(per(theta, theta_rate), est(angle, rate), T_NS).wrist_torque


def reference():
    t = T_NS * 1e-9
    return A * math.sin(OMEGA * t), A * OMEGA * math.cos(OMEGA * t)


def test_the_default_reading_is_eq_5_10_on_the_pen_estimate_in_si_sampled():
    m = CFG.controller.manipulation
    assert (m.feedback, m.rate_reference, m.gain_units, m.rate) == ("pen", True, "N_m_per_rad", "sampled")
    q_r, q_r_rate = reference()
    assert torque({}) == K_T * (q_r - 0.5) + D_T * (q_r_rate - 3.0)  # bit for bit: the literal eq 5.10


def test_wrist_feedback_uses_the_wrist_angle_and_rate_not_the_pen_estimate():
    q_r, q_r_rate = reference()
    assert torque({"manipulation.feedback": "wrist"}) == pytest.approx(K_T * (q_r - 0.2) + D_T * (q_r_rate + 1.5))
    # the pen estimate no longer matters
    assert torque({"manipulation.feedback": "wrist"}, angle=-1.0, rate=9.0) == torque(
        {"manipulation.feedback": "wrist"}
    )
    # a blend halfway is the mean of the two laws (the law is linear in what it feeds back)
    half = torque({"manipulation.feedback": "blend", "manipulation.blend_weight": 0.5})
    assert half == pytest.approx(0.5 * (torque({}) + torque({"manipulation.feedback": "wrist"})))
    assert torque({"manipulation.feedback": "blend", "manipulation.blend_weight": 1.0}) == pytest.approx(torque({}))


def test_without_rate_reference_the_damping_acts_on_the_fed_back_rate_alone():
    q_r, _ = reference()
    got = torque({"manipulation.feedback": "wrist", "manipulation.rate_reference": False})
    assert got == pytest.approx(K_T * (q_r - 0.2) - D_T * (-1.5))


def test_gains_in_n_mm_per_rad_scale_the_torque_by_1e_minus_3():
    for feedback in ("pen", "wrist"):
        si = torque({"manipulation.feedback": feedback})
        mm = torque({"manipulation.feedback": feedback, "manipulation.gain_units": "N_mm_per_rad"})
        assert mm == pytest.approx(1e-3 * si, rel=1e-12)
    # the study's K_T = 10 read as N mm/rad is 0.01 N m/rad
    c = ImpedanceController(
        CFG.with_overrides({"manipulation.stiffness": 10.0, "manipulation.gain_units": "N_mm_per_rad"})
    )
    assert c.stiffness == pytest.approx(0.01)


def test_a_bad_reading_is_refused_naming_the_parameter():
    with pytest.raises(ConfigError, match="manipulation.feedback"):
        load_config(overrides={"manipulation.feedback": "finger"})
    with pytest.raises(ConfigError, match="manipulation.gain_units"):
        load_config(overrides={"manipulation.gain_units": "N_cm_per_rad"})
    with pytest.raises(ConfigError, match="manipulation.blend_weight"):
        load_config(overrides={"manipulation.blend_weight": 1.5})


def collocated(omega_w=29.0, zeta=0.4):
    """The collocated servo of docs/model.md [A-readings]: K = J ω_w², D = 2 ζ J ω_w."""
    r0 = CFG.get("initial.finger_upper")
    j = (
        CFG.get("base.inertia")
        + 2 * (CFG.get("finger.inertia") + CFG.get("finger.mass") * r0**2)
        + CFG.get("pen.inertia")
    )
    return {
        "manipulation.feedback": "wrist",
        "manipulation.rate_reference": False,
        "manipulation.stiffness": j * omega_w**2,
        "manipulation.damping": 2 * zeta * j * omega_w,
    }


def test_wrist_feedback_at_19_rad_s_holds_the_pen_swinging_further_than_the_wrist():
    traj = run(CFG.with_overrides({**collocated(), "reference.frequency": 19.0}), duration=3.0, record_rate_hz=100.0)
    s = traj.summary()
    assert not s["pen_lost"]
    assert s["q_max"] > 1.2 * s["theta_max"]  # the pen rolls on the fingertips (measured 1.20 vs 0.90 rad over 5 s)


class Recording(ImpedanceController):
    """The study's controller, keeping every command it gives between samples."""

    def reset(self):
        super().reset()
        self.between = []

    def between_samples(self, perception, estimate, now_ns):
        cmd = super().between_samples(perception, estimate, now_ns)
        self.between.append((now_ns, cmd.wrist_torque))
        return cmd


def test_continuous_rate_changes_the_command_at_every_physics_step():
    cfg = CFG.with_overrides({"manipulation.rate": "continuous"})
    rec = Recording(cfg)
    traj = run(cfg, duration=0.05, record_rate_hz=100.0, controller=rec)
    steps = round(cfg.get("timing.sensor_period") / cfg.get("timing.physics_step"))
    advanced = round(traj.summary()["duration_sim_s"] / cfg.get("timing.sensor_period"))
    assert advanced == 5 and len(rec.between) == advanced * (steps - 1)  # the sample's own step, then one per step
    stamps = [t for t, _ in rec.between]
    dt_ns = round(cfg.get("timing.physics_step") * 1e9)
    assert all(b - a in (dt_ns, 2 * dt_ns) for a, b in zip(stamps, stamps[1:]))  # every step but the sample's own
    torques = [tq for _, tq in rec.between]
    assert all(a != b for a, b in zip(torques, torques[1:]))  # q_r(t) moves the command every step
    # the sampled default holds one command per sample: the runs differ
    sampled = Recording(CFG)
    run(CFG, duration=0.05, record_rate_hz=100.0, controller=sampled)
    assert sampled.between == []


def test_continuous_is_refused_where_it_cannot_be_honoured():
    cfg = CFG.with_overrides({"manipulation.rate": "continuous", "hand.command_delay_samples": 2})
    with pytest.raises(ConfigError, match="manipulation.rate.*command_delay_samples"):
        check_continuous(cfg, ImpedanceController(cfg))
    cfg = CFG.with_overrides({"manipulation.rate": "continuous", "pen_controller.kind": "predictive"})
    from pen_controller_node.core.select import make_controller

    with pytest.raises(ConfigError, match="manipulation.rate"):
        check_continuous(cfg, make_controller(cfg))
    assert check_continuous(CFG, ImpedanceController(CFG)) is None
