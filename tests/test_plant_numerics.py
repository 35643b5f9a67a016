"""Plant numerics: the adhesion spring integrated semi-implicitly (eq 2.4), stick/slip
switching free of chatter [A-restick] (docs/model.md, "Integrator stability" and
"Friction, eqs 2.3-2.6 and Fig 2.3")."""

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Command
from pen_lab.core.drop import drop_config
from pen_lab.core.exercises import driven_grasp
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant

DT = load_config().get("timing.physics_step")
#: a squeeze per finger of the order of eq 5.5's (m g / (2 μ_d) with the default pen), for runs without gravity
SQUEEZE = 0.0735


def _rotated_grasp(duration, angle=0.7, offset=0.02, kick=0.0):
    """Symmetric grasp without gravity, hand and pen rotated by ``angle``, the pen's centre
    ``offset`` along its axis from the wrist axis, squeezed by ``SQUEEZE``; the pen's axial
    velocity relative to the hand [m/s] every 1 ms (``kick``: its initial value)."""
    cfg = load_config(
        overrides=[
            "gravity=0.0",
            f"initial.wrist_angle={angle}",
            f"initial.pen_angle={angle}",
            f"initial.pen_x={offset * math.cos(angle)!r}",
            f"initial.pen_y={offset * math.sin(angle)!r}",
        ]
    )
    plant = Plant(cfg)
    plant.set_command(Command(0.0, -SQUEEZE, -SQUEEZE, 0))
    plant.y[K.VX] += kick * math.cos(angle)
    plant.y[K.VY] += kick * math.sin(angle)
    per = int(round(1e-3 / plant.dt))
    axial = []
    for _ in range(int(round(duration / 1e-3))):
        plant.advance(per)
        y = plant.y
        axial.append(y[K.VX] * math.cos(y[K.TH]) + y[K.VY] * math.sin(y[K.TH]))
    assert plant.co[0, K.CO_STICK] and plant.co[1, K.CO_STICK]  # held by adhesion throughout
    return np.array(axial)


def test_a_rotated_off_centre_grasp_without_gravity_stays_still():
    """Nothing loads the adhesion springs, so the pen must stay where it is.  With s_x advanced
    by the slip speed of the step's start (explicit Euler for the spring) its rounding error grew
    as e^(ω_s² h t / 2) = e^(11.1 t) into a 150 Hz axial limit cycle of 3 mm/s from about 3 s."""
    axial = _rotated_grasp(10.0)
    assert np.abs(axial).max() < 1e-12, np.abs(axial).max()


def test_the_adhesion_spring_mode_does_not_grow():
    """The same grasp with the pen kicked along its axis at 1e-5 m/s (below v_lim: it stays stuck):
    the adhesion spring's oscillation (2 K_s on m_p, 150 Hz) keeps its amplitude over 2 s, where
    the explicit rule multiplied it by e^(11.1 · 2) ≈ 4e9."""
    axial = _rotated_grasp(2.0, kick=1e-5)
    first, last = np.abs(axial[:100]).max(), np.abs(axial[-100:]).max()
    assert 0.5e-5 < first < 1.5e-5
    assert last < 1.02 * first, (first, last)


def _switches(plant):
    """All mode switches of both contacts so far (begin, end, stick, slip)."""
    return plant.contact_switches()


def _drop_switches(dt):
    plant = Plant(drop_config(base=load_config(overrides=[f"timing.physics_step={dt!r}"])))
    plant.advance(int(round(1.0 / dt)))
    return _switches(plant)


def _grasp_switches(dt):
    plant, _ = driven_grasp(load_config(overrides=[f"timing.physics_step={dt!r}"]), duration=5.0)
    assert plant.lost_reason() is None
    return _switches(plant)


@pytest.mark.parametrize("count", [_drop_switches, _grasp_switches], ids=["drop", "grasp"])
def test_the_switch_count_converges_as_the_step_halves(count):
    """The section 4.3 drop (1 s) and a 5 s grasped oscillation switch as often at dt as at
    dt/2 and dt/4 (within 10 %): the switches are the physics', not the step's."""
    counts = [count(dt) for dt in (DT, DT / 2, DT / 4)]
    assert counts[0] > 10, counts
    for coarse, fine in zip(counts, counts[1:]):
        assert abs(fine - coarse) < 0.1 * coarse, counts


def _closed_loop_switches(dt, restick):
    from pen_hand.core import inprocess

    cfg = load_config(overrides=[f"timing.physics_step={dt!r}", f"friction.restick={restick}"])
    run = inprocess.run(cfg, duration=5.0, record_rate_hz=None)
    assert not run.pen_lost
    return run.meta["contact_switches"]


def test_the_default_closed_loop_does_not_chatter():
    """The default closed loop (5 s at 19 rad/s): with Fig 2.3 read literally (``at_once``) a
    contact that breaks away below v_lim sticks again at once, and while its normal force fades
    (the upper fingertip lifting off) it breaks and sticks again at every step, so the count
    doubles when the step halves (1233 at 2e-5 s, 2295 at 1e-5 s); waiting for the slip to
    reverse (``after_reversal``, the default) makes it the same at both steps."""
    literal = [_closed_loop_switches(dt, "at_once") for dt in (DT, DT / 2)]
    assert literal[1] > 1.5 * literal[0], literal
    counts = [_closed_loop_switches(dt, "after_reversal") for dt in (DT, DT / 2)]
    assert abs(counts[1] - counts[0]) < 0.1 * counts[0], counts
    assert counts[0] < 0.5 * literal[0], (counts, literal)


def _angular_momentum(plant):
    """(L about z0 of pen + hand, the largest of its three terms) at the plant's state."""
    y, P = plant.y, plant.P
    m_p, i_p, m_f, i_f, i_b = P[K.P_PEN_M], P[K.P_PEN_I], P[K.P_FIN_M], P[K.P_FIN_I], P[K.P_BASE_I]
    terms = (
        i_p * y[K.VQ],
        m_p * (y[K.X] * y[K.VY] - y[K.Y] * y[K.VX]),
        (i_b + 2 * i_f + m_f * (y[K.RU] ** 2 + y[K.RL] ** 2)) * y[K.VTH],
    )
    return sum(terms), max(abs(v) for v in terms)


def _free_hand_drift(dt, duration=1.0):
    """Free hand + pen with friction (no gravity, no servo), squeezed, the pen spinning against
    the hand: (largest |L(t) − L(0)| / the largest term of L over ``duration``, switches)."""
    cfg = load_config(
        overrides=[
            "gravity=0.0",
            "hand.servo.center_stiffness=0.0",
            "hand.servo.center_damping=0.0",
            "hand.servo.finger_damping=0.0",
            f"timing.physics_step={dt!r}",
        ]
    )
    assert cfg.get("timing.locate_events")
    plant = Plant(cfg)
    plant.set_command(Command(0.0, -SQUEEZE, -SQUEEZE, 0))
    plant.y[K.VQ], plant.y[K.VTH] = 2.0, -0.5
    l0, scale = _angular_momentum(plant)
    per = int(round(1e-3 / dt))
    worst = 0.0
    for _ in range(int(round(duration / 1e-3))):
        plant.advance(per)
        worst = max(worst, abs(_angular_momentum(plant)[0] - l0))
    assert plant.cm[:, K.CM_STICKS].sum() > 0  # friction stuck as well as slid
    return worst / scale, _switches(plant)


def test_free_hand_momentum_drift_halves_with_the_step():
    """With located events, over 1 s the angular momentum about z0 drifts by the integrator's
    first-order error, which halves with the step, and the contacts switch the same number of
    times at every step."""
    drifts, counts = zip(*(_free_hand_drift(dt) for dt in (DT, DT / 2, DT / 4)))
    assert drifts[0] < 1e-5, drifts
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 0.4 < fine / coarse < 0.6, drifts
    assert counts[0] == counts[1] == counts[2], counts
