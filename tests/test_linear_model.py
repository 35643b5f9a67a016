"""Linear model of the closed loop (pen_lab.core.linear_model): fast checks that can fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from pen_common.core.params import load_config
from pen_lab.core import linear_model as lm
from pen_lab.core.linear_model import (
    IDEAL,
    Gains,
    Linearisation,
    LoopCase,
    LoopParameters,
    continuous_model,
    continuous_poles,
    delay_margin,
    discrete_closed_loop,
    discrete_poles,
    ideal_characteristic_polynomial,
    most_unstable_pair,
    operating_point,
    rolling_stiffness,
    spectral_radius,
)


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def params(cfg):
    return LoopParameters.from_config(cfg)


@pytest.fixture(scope="module")
def gains(cfg):
    return Gains.from_config(cfg)


def test_the_gains_follow_the_reading_of_eq_5_10_the_controller_uses(cfg):
    """The linear model's feedback is the controller's: w K_T on q and (1 - w) K_T on θ (eq 5.10 on
    w q̂ + (1 - w) θ̂), K_T and D_T in the configured units; the literal reading is w = 1."""
    k, d = cfg.get("manipulation.stiffness"), cfg.get("manipulation.damping")
    lit = Gains.from_config(cfg)
    assert (lit.stiffness, lit.damping, lit.wrist_stiffness, lit.wrist_damping) == (k, d, 0.0, 0.0)
    wrist = Gains.from_config(cfg.with_overrides({"pen_controller.manipulation.feedback": "wrist"}))
    assert (wrist.stiffness, wrist.damping, wrist.wrist_stiffness, wrist.wrist_damping) == (0.0, 0.0, k, d)
    blend = Gains.from_config(
        cfg.with_overrides(
            {"pen_controller.manipulation.feedback": "blend", "pen_controller.manipulation.blend_weight": 0.25}
        )
    )
    assert blend.stiffness == pytest.approx(0.25 * k) and blend.wrist_stiffness == pytest.approx(0.75 * k)
    assert blend.damping == pytest.approx(0.25 * d) and blend.wrist_damping == pytest.approx(0.75 * d)
    mm = Gains.from_config(cfg.with_overrides({"pen_controller.manipulation.gain_units": "N_mm_per_rad"}))
    assert mm.stiffness == pytest.approx(1e-3 * k) and mm.damping == pytest.approx(1e-3 * d)
    extra = Gains.from_config(cfg, wrist_damping=1e-4, grasp_damping=2.0)  # an extra term adds to the reading's
    assert extra.wrist_damping == 1e-4 and extra.grasp_damping == 2.0
    # the poles move with the reading: the wrist servo's loop is not the literal one
    assert not np.allclose(wrist.feedback(), lit.feedback())


def test_from_config_reads_the_file(cfg, params, gains):
    assert params.pen_inertia == cfg.get("pen.inertia") == pytest.approx(7.0999e-6)
    assert params.contact_stiffness == cfg.get("pen_sim.contact.stiffness") == 2e5
    assert params.inverse_restitution == pytest.approx(cfg.derived["contact.beta"])
    assert params.servo_finger_damping == cfg.get("hand.servo.finger_damping")
    assert params.sample_period == cfg.get("timing.sensor_period")
    assert gains.grasp_gain == cfg.get("grasp.gain") and gains.stiffness == cfg.get("manipulation.stiffness")
    assert dataclasses.is_dataclass(params) and all(
        isinstance(getattr(params, f.name), float) for f in dataclasses.fields(params)
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.pen_mass = 1.0


def test_operating_point_balances_eq_5_3_and_gravity(params, gains):
    op = operating_point(params, gains)
    assert op.force_lower - op.force_upper == pytest.approx(params.pen_mass * params.gravity, rel=1e-9)
    assert op.force_upper + op.force_lower == pytest.approx(
        2 * gains.grasp_gain * (gains.penetration_ref - op.mean_penetration), rel=1e-9
    )
    # eq 5.6-5.7: with the study's δ_r = 8e-5 m and without gravity the grasp settles near δ* = 5.2e-5 m
    op0 = operating_point(params, gains.replace(penetration_ref=8.0e-5), gravity=False)
    assert op0.mean_penetration == pytest.approx(5.2e-5, rel=0.03)
    # the sag of docs/model.md: (m_p + 2 m_f) g / (2 K_p,f) for the finger centre point
    c0 = 0.5 * (op.r_upper - op.r_lower)
    assert c0 == pytest.approx(-0.2496e-3, rel=1e-3)


def test_ideal_characteristic_polynomial_has_no_s3_term_and_matches_the_state_model(params, gains):
    coeffs = ideal_characteristic_polynomial(params, gains)
    assert coeffs[1] == 0.0 and np.all(coeffs[[0, 2, 3, 4]] > 0)
    s = continuous_poles(LoopCase(params, gains, IDEAL, loop="angle"))
    assert len(s) == 4
    np.testing.assert_allclose(np.poly(s), coeffs / coeffs[0], rtol=1e-7, atol=1e-12)
    # zero s³ coefficient: the poles sum to 0, so with D_T > 0 one pair must be in the right half-plane
    assert abs(s.sum().real) < 1e-8 * np.abs(s).max()
    assert s.real.max() > 0


def test_undamped_ideal_loop_has_its_poles_on_the_imaginary_axis(params, gains):
    kc = rolling_stiffness(params, operating_point(params, gains, gravity=False).mean_penetration)
    op = operating_point(params, gains, gravity=False)
    iw = lm.wrist_inertia(params, op)
    flutter = kc * (iw + params.pen_inertia) ** 2 / (4 * iw * params.pen_inertia)
    below = continuous_poles(LoopCase(params, gains.replace(stiffness=0.5 * flutter, damping=0.0), IDEAL, loop="angle"))
    assert np.abs(below.real).max() < 1e-6 * np.abs(below).max()
    above = continuous_poles(LoopCase(params, gains.replace(stiffness=2.0 * flutter, damping=0.0), IDEAL, loop="angle"))
    assert above.real.max() > 1.0


def test_reviewer_pole_figures(params, gains):
    # study gains K_T = 10, D_T = 0: a pair of modulus ~100 rad/s growing at ~70 /s
    s = continuous_poles(LoopCase(params, Gains.study(), IDEAL, loop="angle"))
    p = s[np.argmax(s.real)]
    assert 60 < p.real < 80 and 90 < abs(p) < 110
    # calibrated gains: a pair at 19-27 rad/s growing at ~6 /s without dissipation
    s = continuous_poles(LoopCase(params, gains, IDEAL, loop="angle"))
    p = s[np.argmax(s.real)]
    assert 19 < abs(p.imag) < 27 and 4 < p.real < 8
    # Coulomb friction (describing function) reduces it; slow enough slip damps it
    g20 = most_unstable_pair(LoopCase(params, gains, Linearisation(slip_speed=0.02), loop="angle"))[1]
    g5 = most_unstable_pair(LoopCase(params, gains, Linearisation(slip_speed=0.005), loop="angle"))[1]
    assert 0 < g20 < p.real and g5 < 0


def test_discrete_poles_are_expm_of_the_continuous_ones_without_feedback(params, gains):
    open_loop = gains.replace(grasp_gain=0.0, stiffness=0.0, damping=0.0)
    # keep the operating point of the real grasp
    dbar = operating_point(params, gains).mean_penetration
    for loop in ("grasp", "angle"):
        s = continuous_poles(LoopCase(params, open_loop, Linearisation(), dbar, loop=loop))
        z = discrete_poles(LoopCase(params, open_loop, Linearisation(), dbar, loop=loop))
        zs = np.exp(s * params.sample_period)
        # match as multisets
        for zi in zs:
            assert np.min(np.abs(z - zi)) < 1e-7
        assert len(z) == len(zs)


def test_delay_buffers_only_the_total_delay_matters(params, gains):
    lin = Linearisation(slip_speed=0.005)
    rho = [spectral_radius(discrete_poles(LoopCase(params, gains, lin, delay_in=i, delay_out=3 - i))) for i in range(4)]
    np.testing.assert_allclose(rho, rho[0], rtol=1e-9)
    acl = discrete_closed_loop(LoopCase(params, gains, lin, delay_in=2, delay_out=1))
    n_plant = 10  # p_x dropped (lin.axial False)
    assert acl.shape == (n_plant + 2 * 6 + 1 * 3,) * 2


def test_squeeze_mode_of_the_grasp_block_matches_a_hand_built_sampled_loop():
    """Both fingers together (r = r'), no gravity: m r̈ + (K_v,f + c_n) ṙ + k_n r = -K_p,δ r_{k-1} (held).

    That subspace is invariant (the centre-point servo and the pen's sag drop out),
    so every pole of the hand-built loop must be a pole of the full grasp block.
    """
    p = LoopParameters()
    g = Gains(grasp_gain=1500.0, stiffness=0.0, damping=0.0)
    lin = Linearisation(gravity=False)
    _, _, _, op = continuous_model(LoopCase(p, g, lin))
    a = p.contact_exponent
    kn = a * p.contact_stiffness * op.delta_upper ** (a - 1)
    cn = p.inverse_restitution * op.force_upper / p.approach_speed
    a_c = np.array([[0, 1], [-kn / p.finger_mass, -(p.servo_finger_damping + cn) / p.finger_mass]])
    b_c = np.array([[0], [1 / p.finger_mass]])
    M = sla.expm(np.block([[a_c, b_c], [np.zeros((1, 3))]]) * p.sample_period)
    phi, gam = M[:2, :2], M[:2, 2:]
    # z = [r, ṙ, v_{k-1}], v_k = -K r_k, u_k = v_{k-1}
    acl = np.block([[phi, gam], [np.array([[-g.grasp_gain, 0.0]]), np.zeros((1, 1))]])
    z_hand = np.linalg.eigvals(acl)
    z_full = discrete_poles(LoopCase(p, g, lin, loop="grasp", delay_out=1))
    for zi in z_hand:
        assert np.min(np.abs(z_full - zi)) < 1e-9
    assert spectral_radius(z_hand) > 0.5  # not a trivial match


def test_small_gain_grasp_is_delay_independent(params, gains):
    soft = gains.replace(grasp_gain=1000.0, penetration_ref=1.25e-4)
    op = operating_point(params, soft)
    kn = params.contact_exponent * params.contact_stiffness * op.delta_upper ** (params.contact_exponent - 1)
    assert soft.grasp_gain < kn
    assert delay_margin(LoopCase(params, soft), max_samples=30)["grasp"].first_unstable is None
    assert delay_margin(LoopCase(params, gains), max_samples=30)["grasp"].first_unstable is not None


def test_sub_loops_refuse_coupled_gains(params, gains):
    class Coupled(Gains):
        def feedback(self):
            G = super().feedback()
            G[0, 4] = 1.0  # torque from the penetration
            return G

    with pytest.raises(ValueError):
        continuous_poles(LoopCase(params, Coupled(), loop="angle"))
    assert len(continuous_poles(LoopCase(params, Coupled(), loop="both"))) == 10


def test_grasp_delay_margins_bound_the_simulated_critical_delay(cfg, params, gains):
    """Still grasp (A = 0), 5 s in-process runs, total delay split half in / half out.

    The linear margin is necessary, not sufficient: beyond it the pen is lost; within it the
    nonlinear grasp (slip, contact loss) may be lost earlier (default set: linear 6 samples,
    simulated loss from 3; the round-1 set: 2 and 2)."""
    from pen_hand.core.inprocess import run

    soft = gains.replace(grasp_gain=1000.0, penetration_ref=1.25e-4)
    m_stiff = delay_margin(LoopCase(params, gains), max_samples=30)["grasp"]
    m_soft = delay_margin(LoopCase(params, soft), max_samples=30)["grasp"]
    assert m_stiff.samples < 30 <= m_soft.samples  # the soft grasp: stable at any delay tested

    def lost(over, total):
        c = cfg.with_overrides(
            {
                **over,
                "reference.amplitude": 0.0,
                "pen_sensors.delay_samples": total // 2,
                "pen_sim.hand.command_delay_samples": total - total // 2,
            }
        )
        return run(c, duration=5.0, record_rate_hz=None).summary()["pen_lost"]

    assert lost({}, m_stiff.samples + 1)  # beyond the stiff margin
    assert not lost({"grasp.gain": 1000.0, "grasp.penetration_ref": 1.25e-4}, m_stiff.samples + 1)  # the soft one
    assert not lost({}, 1)  # within the stiff margin


def test_candidate_delay_tolerant_gains_have_a_100_ms_linear_margin(params):
    """docs/analysis_draft.md §5: soft grasp + collocated low-bandwidth wrist PD, no q feedback."""
    g = Gains(
        grasp_gain=1000.0, penetration_ref=2e-4, stiffness=0.0, damping=0.0, wrist_stiffness=3e-4, wrist_damping=1e-4
    )
    for V in (0.005, 0.07):
        lin = Linearisation(slip_speed=V)
        rho = {
            n: spectral_radius(
                discrete_poles(LoopCase(params, g, lin, loop="angle", delay_in=n // 2, delay_out=n - n // 2))
            )
            for n in (10, 22, 23)
        }
        assert rho[10] < 1 and rho[22] < 1 <= rho[23]  # simulated: kept at 220 ms, lost at 230 ms
        assert delay_margin(LoopCase(params, g, lin), max_samples=3)["grasp"].first_unstable is None
    # the study's structure has none
    assert delay_margin(LoopCase(params, Gains(), Linearisation(slip_speed=0.07)), max_samples=5)["angle"].samples == -1
