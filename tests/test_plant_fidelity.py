"""Plant fidelity (issue 10): the pen's ends, the continuous stick switch, located
events, Newton's third law at the contact point, the memory of δ̇₋."""

import math

import numpy as np
import pytest

from pen_common.core.params import ConfigError, load_config
from pen_common.core.records import Command
from pen_lab.core.drop import apparent_restitution, run_drop
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant

CFG = load_config()
M_P = CFG.get("pen.mass")
K_C, A = CFG.get("contact.stiffness"), CFG.get("contact.exponent")
MU_D = CFG.get("friction.mu_dynamic")
TIP, W, L = CFG.get("finger.tip_radius"), CFG.get("pen.width"), CFG.get("pen.length")
BETA = CFG.derived["contact.beta"]


# ------------------------------------------------------------------ item 1: the pen's ends
def _end_impact(speed, end_radius, offset=0.0, locate=True):
    """The pen, along x at ``speed``, drives its right end into the still lower fingertip
    (its centre ``offset`` above the pen's axis); no gravity.  Returns (onset δ, peak F_n)."""
    r_lower = 0.02
    gap = 1e-3
    cfg = load_config(
        overrides=[
            "hand.locked=true",
            "gravity=0.0",
            "initial.finger_upper=0.1",
            f"initial.finger_lower={r_lower}",
            f"initial.pen_x={-(L / 2 + TIP + gap)}",
            f"initial.pen_y={-r_lower - offset}",
            f"pen.end_radius={end_radius}",
            f"timing.locate_events={'true' if locate else 'false'}",
        ]
    )
    plant = Plant(cfg)
    plant.y[K.VX] = speed
    onset, peak, seen = None, 0.0, False
    for _ in range(int(round((gap / speed + 0.02) / plant.dt))):
        plant.advance(1)
        active = plant.co[1, K.CO_ACTIVE] != 0.0
        if active and onset is None:
            onset = float(plant.cm[1, K.CM_ONSET])
        peak = max(peak, float(plant.co[1, K.CO_FN]))
        seen = seen or active
        if seen and not active:
            break
    assert onset is not None, "no contact"
    return onset, peak


def _elastic_peak(speed, mass=M_P):
    """Largest F_n = k δ^a of an elastic impact of ``mass`` at ``speed`` (eq 2.1):
    k δ^(a+1)/(a+1) = m v²/2."""
    delta = ((A + 1) * mass * speed**2 / (2 * K_C)) ** (1 / (A + 1))
    return K_C * delta**A


@pytest.mark.parametrize("end_radius", [0.0, W / 2])
@pytest.mark.parametrize("speed", [0.05, 0.2, 0.5])
def test_a_pen_end_is_felt_at_first_touch(speed, end_radius):
    """A pen end driven into a fingertip begins contact at first touch (δ < 1e-6 m at
    onset), and the force stays within what eq 2.1 gives for that approach speed: at
    most (1 + β) times the elastic peak of the pen's mass, since eq 2.2's K ≤ k(1 + β)
    in compression, and more than a quarter of it (the impact is felt at all)."""
    onset, peak = _end_impact(speed, end_radius)
    assert 0.0 <= onset < 1e-6
    elastic = _elastic_peak(speed)
    assert 0.25 * elastic < peak <= (1 + BETA) * elastic


@pytest.mark.parametrize("end_radius", [0.0, W / 2])
def test_a_corner_or_a_cap_is_felt_at_first_touch(end_radius):
    """The same off the axis, 3.5 mm above it: the fingertip meets the corner (ρ = 0) or the cap (ρ = w/2)."""
    onset, peak = _end_impact(0.2, end_radius, offset=0.0035)
    assert 0.0 <= onset < 1e-6
    assert 0.0 < peak <= (1 + BETA) * _elastic_peak(0.2)


def test_without_event_location_the_onset_is_at_a_whole_step():
    """``timing.locate_events: false`` (the behaviour before issue 10): the contact is
    found at the first whole step inside, up to v dt deep."""
    onset, _ = _end_impact(0.5, 0.0, locate=False)
    dt = CFG.get("timing.physics_step")
    assert onset <= 0.5 * dt + 1e-12
    located, _ = _end_impact(0.5, 0.0)
    assert located < onset or onset < 1e-6


def test_a_fingertip_clear_of_the_outline_does_not_touch_it():
    """Beyond the end, a fingertip 1 mm below the side's line touches the pen's corner
    (ρ = 0) but clears a hemispherical cap (ρ = w/2): the outline is what is felt."""
    base = ["hand.locked=true", "gravity=0.0", "initial.finger_upper=0.1"]
    # fingertip centre 3 mm beyond the end, its top 1 mm above the pen's lower face
    place = [f"initial.pen_x={-(L / 2 + 0.003)}", f"initial.finger_lower={W / 2 + TIP - 0.001}"]
    corner = Plant(load_config(overrides=[*base, *place, "pen.end_radius=0.0"]))
    cap = Plant(load_config(overrides=[*base, *place, f"pen.end_radius={W / 2}"]))
    # (a plant's contact outputs are those of its state at t = 0 until it advances)
    assert corner.co[1, K.CO_ACTIVE] and not cap.co[1, K.CO_ACTIVE]
    # the corner's normal points from the corner (L/2, −w/2 in the pen frame) to the fingertip centre
    gap = math.hypot(0.003, TIP - 0.001)
    assert corner.co[1, K.CO_DELTA] == pytest.approx(TIP - gap, rel=1e-6)


def test_the_end_radius_is_at_most_half_the_width():
    with pytest.raises(ConfigError, match="pen.end_radius"):
        load_config(overrides=[f"pen.end_radius={W}"])


# ------------------------------------------------------------------ item 2: continuous stick switch
def _stick_switches(plant, n_steps, drive=None):
    """(F_t by eq 2.5 just before, by eq 2.3 just after) at every sliding → adhesion
    switch of an ongoing contact (F_t before ≠ 0) over ``n_steps`` steps of ``plant``;
    ``drive(plant, k)`` may set the command before step k."""
    seen = plant.cm[:, K.CM_STICKS].copy()
    pairs = []
    for k in range(n_steps):
        if drive is not None:
            drive(plant, k)
        plant.advance(1)
        for i in range(2):
            if plant.cm[i, K.CM_STICKS] != seen[i]:
                seen[i] = plant.cm[i, K.CM_STICKS]
                if plant.cm[i, K.CM_SLIDE_FORCE] != 0.0:
                    pairs.append((plant.cm[i, K.CM_SLIDE_FORCE], plant.cm[i, K.CM_STICK_FORCE]))
    return np.array(pairs)


def _jumps(pairs):
    return np.abs(pairs[:, 1] - pairs[:, 0]) / np.abs(pairs[:, 0])


def test_sticking_starts_with_the_sliding_force():
    """At every sliding → adhesion switch of the drop (1 s) and of a 5 s grasped
    oscillation, eq 2.3's force at the switch equals eq 2.5's: |ΔF_t| < 1 % of the
    force before it (eq 2.6's s_x = −F/K_s alone misses by exp(η tanh(γ s_x) v_x))."""
    from pen_lab.core.drop import drop_config

    dt = CFG.get("timing.physics_step")
    drop = Plant(drop_config())
    drop_pairs = _stick_switches(drop, int(round(1.0 / dt)))
    grasp = Plant(CFG)
    squeeze = M_P * CFG.get("gravity") / (2 * MU_D)
    per = int(round(1e-3 / dt))

    def drive(plant, k):  # exercises.driven_grasp's driver
        if k % per == 0:
            t = k * dt
            y = plant.y
            torque = 0.01 * (0.3 * math.sin(19.0 * t) - y[K.TH]) - 2e-4 * y[K.VTH]
            plant.set_command(Command(torque, -squeeze, -squeeze, 0))

    grasp_pairs = _stick_switches(grasp, int(round(5.0 / dt)), drive)
    for pairs in (drop_pairs, grasp_pairs):
        assert len(pairs) > 0
        assert _jumps(pairs).max() < 0.01, _jumps(pairs)


def test_stick_extension_solves_eq_2_3_with_its_factor():
    """s_x(t₀) makes −K_s s exp(η tanh(γ s) v) equal the sliding force, where eq 2.6's
    s = −F/K_s alone misses by the factor exp(η tanh(γ s) v)."""
    P = Plant(CFG).P
    for force, slip in ((0.02, 9e-4), (-0.02, 9e-4), (0.05, -5e-4), (1e-4, 9.9e-4)):
        s = K.stick_extension(force, slip, P)
        assert K.adhesion_force(s, slip, P) == pytest.approx(force, rel=1e-12)
    naive = K.adhesion_force(-0.02 / P[K.P_KS], 9e-4, P)
    # what eq 2.6 alone gives: off by the factor, 3.7 % with the default K_s, η, γ at v = 9e-4 m/s
    assert abs(naive / 0.02 - 1) > 0.02


# ------------------------------------------------------------------ item 4: Newton's third law
def _held_grasp_momentum_error(dt, duration=0.5):
    """Free hand + pen (no gravity, no servo), friction on, squeezed and spinning:
    largest |L(t) − L(0)| relative to the largest term of L about z0."""
    cfg = load_config(
        overrides=[
            "gravity=0.0",
            "hand.servo.center_stiffness=0.0",
            "hand.servo.center_damping=0.0",
            "hand.servo.finger_damping=0.0",
            f"timing.physics_step={dt!r}",
        ]
    )
    plant = Plant(cfg)
    squeeze = 0.0735
    plant.set_command(Command(0.0, -squeeze, -squeeze, 0))
    plant.y[K.VQ] = 2.0
    plant.y[K.VTH] = -0.5
    P = plant.P
    m_p, i_p, m_f, i_f, i_b = P[K.P_PEN_M], P[K.P_PEN_I], P[K.P_FIN_M], P[K.P_FIN_I], P[K.P_BASE_I]

    def momentum(y):
        terms = (
            i_p * y[K.VQ],
            m_p * (y[K.X] * y[K.VY] - y[K.Y] * y[K.VX]),
            (i_b + 2 * i_f + m_f * (y[K.RU] ** 2 + y[K.RL] ** 2)) * y[K.VTH],
        )
        return sum(terms), max(abs(v) for v in terms)

    l0, scale = momentum(plant.y)
    per = int(round(1e-3 / dt))
    worst, sticks = 0.0, 0
    for _ in range(int(round(duration / 1e-3))):
        plant.advance(per)
        worst = max(worst, abs(momentum(plant.y)[0] - l0))
        sticks += int(plant.co[0, K.CO_STICK] + plant.co[1, K.CO_STICK])
    assert plant.co[0, K.CO_ACTIVE] and plant.co[1, K.CO_ACTIVE]
    return worst / scale, sticks


def test_friction_conserves_angular_momentum_to_the_integrator_s_order():
    """Both bodies feel the tangential force at one point, so no torque δ·F_t leaks:
    the angular momentum error of the free hand + pen with friction is the integrator's,
    and halves with the step (first order)."""
    errors = []
    for dt in (2.5e-5, 1.25e-5, 6.25e-6):
        err, sticks = _held_grasp_momentum_error(dt)
        errors.append(err)
        assert sticks > 0  # friction acted (sticking part of the time)
    assert errors[0] < 2e-4
    for coarse, fine in zip(errors, errors[1:]):
        assert 0.35 < fine / coarse < 0.65, errors


# ------------------------------------------------------------------ item 3: located events
def test_halving_the_step_converges_with_located_events():
    """The first 0.3 s of the drop (free fall, impact, slide, stick): halving the step
    moves q(t) by less than 0.1 % rms, less at each halving."""

    def q(dt):
        base = load_config(overrides=[f"timing.physics_step={dt!r}"])
        res = run_drop(duration=0.3, base=base, record_every=int(round(1e-3 / dt)))
        return res.rows[:, K.REC["pen_angle"]]

    qs = [q(dt) for dt in (5e-5, 2.5e-5, 1.25e-5, 6.25e-6)]
    rms = [np.sqrt(np.mean((b - a) ** 2)) / np.sqrt(np.mean(b**2)) for a, b in zip(qs, qs[1:])]
    assert rms[-1] < 1e-3, rms
    assert rms[0] > rms[1] > rms[2], rms


# ------------------------------------------------------------------ item 5: the memory of δ̇₋
def test_the_approach_speed_is_refreshed_per_compression_on_request():
    """A pen resting on the lower fingertip since t = 0 (δ̇₋ at its floor) is struck
    down at 0.3 m/s: the literal per-event memory keeps the floor (and eq 2.2's damping
    k β/δ̇₋ 30 times that of a fresh impact), per-compression takes the new impact's
    speed, so its rebound is close to ε (the per-event pen does not leave at all)."""
    g = CFG.get("gravity")
    rest = (M_P * g / K_C) ** (1 / A)  # static penetration under the pen's weight
    out = {}
    for memory in ("per_event", "per_compression"):
        cfg = load_config(
            overrides=[
                "hand.locked=true",
                "friction.enabled=false",
                "initial.finger_upper=0.1",
                f"initial.finger_lower={W / 2 + TIP - rest}",
                f"contact.approach_speed_memory={memory}",
            ]
        )
        plant = Plant(cfg)
        plant.advance(400)
        assert plant.co[1, K.CO_ACTIVE] and abs(plant.y[K.VY]) < 1e-3
        floor = cfg.get("contact.approach_speed_floor")
        plant.y[K.VY] = -0.3
        seen_max, rebound = 0.0, 0.0
        for _ in range(4000):
            plant.advance(1)
            seen_max = max(seen_max, plant.cm[1, K.CM_APPROACH])
            rebound = max(rebound, plant.y[K.VY])
            if not plant.co[1, K.CO_ACTIVE]:
                break
        out[memory] = (seen_max, rebound / 0.3)
    assert out["per_event"][0] == pytest.approx(floor)
    assert out["per_compression"][0] == pytest.approx(0.3, rel=0.02)
    eps = CFG.get("contact.restitution")
    # held by the servo and under gravity the rebound is a little below ε (0.176 at ε = 0.2, 0.48 at 0.53)
    assert out["per_compression"][1] == pytest.approx(eps, rel=0.15)
    assert out["per_event"][1] < 0.5 * out["per_compression"][1]


def test_apparent_restitution_under_gravity_is_below_epsilon():
    """Eq 2.2 returns ε δ̇₋ from an isolated impact; under gravity the 4 mm centred drop
    rebounds with less, because gravity acts through the contact's duration."""
    b = apparent_restitution()
    assert b.impact_speed == pytest.approx(math.sqrt(2 * CFG.get("gravity") * 0.004), rel=2e-3)
    assert 0.0 < b.apparent_restitution < b.restitution
