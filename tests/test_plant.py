"""Plant physics (study section 2): equilibria, contact times, conservation, bad input."""

import math

import numpy as np
import pytest

from pen_common.core.params import ConfigError, beta_from_restitution, load_config
from pen_common.core.records import Command
from pen_lab.core.drop import run_drop
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant, PlantFault

CFG = load_config()
M_P, G = CFG.get("pen.mass"), CFG.get("gravity")
K_C, A = CFG.get("contact.stiffness"), CFG.get("contact.exponent")
MU_D, MU_S = CFG.get("friction.mu_dynamic"), CFG.get("friction.mu_static")
TIP, W, L = CFG.get("finger.tip_radius"), CFG.get("pen.width"), CFG.get("pen.length")


def test_beta_gives_restitution_of_a_single_impact():
    """eq 2.2 with β(ε) sends a pen back at ε times its impact speed (no gravity,
    so that nothing but the contact acts during the impact)."""
    for eps in (0.2, 0.5, 0.8):
        cfg = load_config(
            overrides=[
                f"contact.restitution={eps}",
                "hand.locked=true",
                "gravity=0.0",
                "friction.enabled=false",
                "initial.finger_upper=0.1",
                f"initial.finger_lower={0.008 + TIP}",
            ]
        )
        plant = Plant(cfg)
        plant.y[K.VY] = -0.3
        v_in = None
        for _ in range(20000):
            plant.advance(1)
            active = plant.co[1, K.CO_ACTIVE]
            if active and v_in is None:
                v_in = -plant.y[K.VY]
            if v_in is not None and not active:
                break
        v_out = plant.y[K.VY]
        assert v_out / v_in == pytest.approx(eps, rel=0.03), eps
    # the energy balance the derivation rests on
    b = beta_from_restitution(0.5)
    assert b * 1.5 == pytest.approx(math.log((1 + b) / (1 - 0.5 * b)), rel=1e-12)
    assert beta_from_restitution(1.0) == 0.0


def test_static_grasp_settles_at_delta_star():
    """eq 5.5/5.6: a vertical pen squeezed with m g / (2 μ_d) per finger sits at δ*."""
    force = M_P * G / (2 * MU_D)
    delta_star = (force / K_C) ** (1 / A)
    assert delta_star == pytest.approx(5.2e-5, rel=0.02)  # the study's figure
    cfg = CFG.with_overrides({"initial.wrist_angle": math.pi / 2, "initial.pen_angle": math.pi / 2})
    plant = Plant(cfg)
    for _ in range(300):
        truth = plant.step_sample(Command(0.0, -force, -force))
    for c in truth.contacts:
        assert c.active and c.sticking
        assert c.penetration == pytest.approx(delta_star, rel=0.02)
        # friction carries half the weight each, inside the adhesion cone
        assert abs(c.tangential_force) == pytest.approx(M_P * G / 2, rel=0.01)
        assert abs(c.tangential_force) < MU_S * c.normal_force
    assert abs(truth.pen_vy) < 1e-6


def test_horizontal_grasp_sags_by_servo_stiffness():
    """eq 5.1/5.2: both fingers apply K_p,f to the centre point, so it sags
    (m_p + 2 m_f) g / (2 K_p,f) -- half the 0.5 mm the study sizes K_p,f for."""
    force = M_P * G / (2 * MU_D)
    plant = Plant(CFG)
    for _ in range(200):
        truth = plant.step_sample(Command(0.0, -force, -force))
    centre = 0.5 * (truth.finger_upper - truth.finger_lower)
    m_f, kpf = CFG.get("finger.mass"), CFG.get("hand.servo.center_stiffness")
    assert centre == pytest.approx(-(M_P + 2 * m_f) * G / (2 * kpf), rel=0.01)
    up, lo = truth.contacts
    # the lower finger carries the pen's weight on top of the squeeze
    assert lo.normal_force - up.normal_force == pytest.approx(M_P * G, rel=0.01)


def test_drop_section_4_3():
    res = run_drop(gap=0.016, offset=0.02, duration=1.0)
    dt_rec = res.t[1] - res.t[0]
    # free fall of 4 mm to the lower fingertip
    assert res.t_contact_lower == pytest.approx(res.t_free_fall, abs=dt_rec + 1e-9)
    assert res.t_free_fall == pytest.approx(math.sqrt(2 * 0.004 / G), rel=1e-9)
    # it tips towards its offset (clockwise) and then touches the upper fingertip
    assert res.t_contact_upper is not None and res.t_contact_upper > res.t_contact_lower + 0.03
    i = int(np.argmax(res.t >= res.t_contact_upper))
    row = res.rows[i]
    q, x, y = row[K.REC["pen_angle"]], row[K.REC["pen_x"]], row[K.REC["pen_y"]]
    assert q < -0.3
    # geometry at that instant: the upper fingertip centre is d + w/2 from the pen axis
    centre = 0.008 + TIP
    h = (0 - x) * -math.sin(q) + (centre - y) * math.cos(q)
    assert h == pytest.approx(TIP + W / 2, abs=2e-4)
    # friction brings it to rest, wedged between both fingers
    assert res.lost_reason is None and res.t_rest is not None and res.t_rest < 0.6
    fin = res.rows[-1]
    assert fin[K.REC["contact_upper_active"]] and fin[K.REC["contact_lower_active"]]  # both contacts
    assert fin[K.REC["contact_upper_sticking"]] and fin[K.REC["contact_lower_sticking"]]  # both sticking
    # both fingertips touch a straight pen: cos q = (2(d + w/2) - δ - δ') / (r + r')
    d_u, d_l = fin[K.REC["contact_upper_penetration"]], fin[K.REC["contact_lower_penetration"]]
    assert math.cos(res.final_angle) == pytest.approx((2 * (TIP + W / 2) - d_u - d_l) / (2 * centre), rel=1e-6)


def test_drop_rest_is_a_static_equilibrium():
    res = run_drop(duration=0.8)
    cfg = load_config().with_overrides(
        {
            "hand.locked": True,
            "initial.finger_upper": 0.008 + TIP,
            "initial.finger_lower": 0.008 + TIP,
            "initial.pen_x": 0.02,
        }
    )
    plant = Plant(cfg)
    plant.advance(int(round(0.8 / plant.dt)))
    truth = plant.truth()
    q = truth.pen_angle
    u, n = np.array([math.cos(q), math.sin(q)]), np.array([-math.sin(q), math.cos(q)])
    total = np.zeros(2)
    torque = 0.0
    for c, sigma in zip(truth.contacts, (1.0, -1.0)):
        f = -sigma * c.normal_force * n + c.tangential_force * u
        total += f
        # both forces act at the middle of the overlap, (w - δ)/2 from the axis [A-contact-point]
        torque += -sigma * c.position_on_pen * c.normal_force - sigma * (W - c.penetration) / 2 * c.tangential_force
        assert abs(c.tangential_force) <= MU_S * c.normal_force
    assert total == pytest.approx([0.0, M_P * G], abs=1e-3 * M_P * G)
    assert abs(torque) < 1e-6
    assert truth.pen_angle == pytest.approx(res.final_angle, abs=1e-9)


@pytest.mark.parametrize("x0", [0.0, 0.01])
def test_frictionless_elastic_bounce_conserves_energy(x0):
    cfg = load_config(
        overrides=[
            "hand.locked=true",
            "friction.enabled=false",
            "contact.restitution=1.0",
            "initial.finger_upper=0.1",
            f"initial.finger_lower={0.008 + TIP}",
            f"initial.pen_x={x0}",
        ]
    )
    plant = Plant(cfg)
    e0 = plant.energy()
    scale = M_P * G * 0.004  # kinetic energy at impact
    seen = False
    for _ in range(8000):
        plant.advance(1)
        active = plant.co[1, K.CO_ACTIVE]
        seen = seen or active
        if seen and not active:
            break
    assert seen and not plant.co[1, K.CO_ACTIVE]
    assert abs(plant.energy() - e0) < 0.005 * scale
    if x0:
        assert abs(plant.y[K.VQ]) > 1.0  # the off-centre impact spun the pen


def test_contact_ends_past_the_end_of_the_pen():
    """A fingertip beyond the pen's end, clear of its corner, does not touch it: the pen
    falls freely.  (3 mm beyond, the flat end's corner would touch this fingertip: the
    pen's outline, tests/test_plant_fidelity.py [A-pen-ends].)"""
    cfg = load_config(
        overrides=["hand.locked=true", f"initial.pen_x={L / 2 + 0.005}", f"initial.finger_lower={0.004 + TIP - 0.001}"]
    )
    plant = Plant(cfg)
    n = 400
    plant.advance(n)
    assert not plant.co[1, K.CO_ACTIVE]
    # exactly semi-implicit Euler's free fall: y_n = -g dt^2 n (n + 1) / 2
    assert plant.y[K.Y] == pytest.approx(-G * plant.dt**2 * n * (n + 1) / 2, rel=1e-9)


def test_non_finite_state_stops_with_time_and_quantity(monkeypatch):
    overrides = ["contact.stiffness=1e305", "initial.finger_upper=0.006"]
    with pytest.raises(ConfigError, match="stability bound"):  # refused before it runs (issue 11)...
        load_config(overrides=overrides)
    import pen_common.core.params as params

    monkeypatch.setattr(params, "step_bound", lambda *a: (float("inf"), "none"))  # ...and if it ran anyway:
    cfg = load_config(overrides=overrides)
    plant = Plant(cfg)
    with pytest.raises(PlantFault, match=r"t = .* s: .*(pen|finger|wrist)"):
        plant.advance(1000)


@pytest.mark.parametrize(
    "override, pattern",
    [
        (["nonsense.key=1"], "unknown parameter 'nonsense.key'"),
        (["pen.mass=0"], r"'pen.mass' = 0.0: out of range; allowed: a finite number > 0"),
        (["pen.mass=-0.1"], "'pen.mass'"),
        (["timing.physics_step=0"], "'timing.physics_step'"),
        (["pen.inertia=.nan"], "'pen.inertia' = nan: not finite"),
        (["friction.mu_static=0.1"], "mu_static' = 0.1: below mu_dynamic"),
        (["contact.beta_from_restitution=false", "contact.inverse_restitution=6"], "beta\\*epsilon"),
        (["hand.locked=yes please"], "'pen_sim.hand.locked' = 'yes please': wrong type"),
        (["timing.physics_step=3e-5"], "not a whole number of physics steps"),
    ],
)
def test_bad_parameters_are_refused_before_running(override, pattern):
    with pytest.raises(ConfigError, match=pattern):
        load_config(overrides=override)


def test_bad_files_are_refused(tmp_path):
    text = (load_config.__globals__["DEFAULT_CONFIG"]).read_text()
    missing = tmp_path / "missing.yaml"
    missing.write_text(text.replace("      mass: 0.0045 ", "      #mass: 0.0045 "))
    with pytest.raises(ConfigError, match="missing parameter 'pen.mass'"):
        load_config(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("pen_sim: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(broken)
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")


def test_free_hand_and_pen_conserve_momentum_and_energy():
    """No gravity, no servo, frictionless elastic contacts: the hand + pen system
    conserves angular momentum about z0 and mechanical energy (checks the
    contact reactions on the fingers and the wrist, and the Lagrangian terms)."""
    cfg = load_config(
        overrides=[
            "gravity=0.0",
            "friction.enabled=false",
            "contact.restitution=1.0",
            "hand.servo.center_stiffness=0.0",
            "hand.servo.center_damping=0.0",
            "hand.servo.finger_damping=0.0",
        ]
    )
    plant = Plant(cfg)
    plant.y[K.VQ] = 3.0  # spin the pen inside the preloaded grasp
    plant.y[K.VTH] = -0.5
    P = plant.P
    m_p, i_p, m_f, i_f, i_b = P[K.P_PEN_M], P[K.P_PEN_I], P[K.P_FIN_M], P[K.P_FIN_I], P[K.P_BASE_I]

    def momentum(y):
        wrist = (i_b + 2 * i_f + m_f * (y[K.RU] ** 2 + y[K.RL] ** 2)) * y[K.VTH]
        return i_p * y[K.VQ] + m_p * (y[K.X] * y[K.VY] - y[K.Y] * y[K.VX]) + wrist

    def energy(y):
        hand = 0.5 * (i_b + 2 * i_f + m_f * (y[K.RU] ** 2 + y[K.RL] ** 2)) * y[K.VTH] ** 2
        hand += 0.5 * m_f * (y[K.VRU] ** 2 + y[K.VRL] ** 2)
        return plant.energy() + hand

    plant.advance(1)
    l0, e0 = momentum(plant.y), energy(plant.y)
    contacts = 0
    for _ in range(40):
        plant.advance(100)
        contacts += int(plant.co[0, K.CO_ACTIVE] + plant.co[1, K.CO_ACTIVE])
        assert momentum(plant.y) == pytest.approx(l0, rel=2e-4)
    assert contacts > 0
    assert energy(plant.y) == pytest.approx(e0, rel=5e-3)


def test_truth_reports_each_kernel_output_under_its_own_name():
    """Plant.truth builds its records positionally from the kernel's arrays: each field must be the
    column of its name (contacts of the same instant, the state, the applied efforts)."""
    plant = Plant(CFG)
    plant.set_command(Command(0.001, -0.2, -0.3, 0))
    plant.advance(2000)  # in the grasp: both contacts active, forces felt
    truth = plant.truth()
    co, aux, y = plant._co_now, plant._aux_now, plant.y
    columns = {
        "normal_force": K.CO_FN,
        "tangential_force": K.CO_FT,
        "penetration": K.CO_DELTA,
        "penetration_rate": K.CO_DELTA_RATE,
        "slip_velocity": K.CO_SLIP,
        "spring": K.CO_SPRING,
        "position_on_pen": K.CO_S,
        "angle": K.CO_ALPHA,
        "angle_rate": K.CO_ALPHA_RATE,
        "force_x": K.CO_FX,
        "force_y": K.CO_FY,
    }
    for i, contact in enumerate(truth.contacts):
        assert contact.active is bool(co[i, K.CO_ACTIVE]) and contact.sticking is bool(co[i, K.CO_STICK])
        for name, j in columns.items():
            value = getattr(contact, name)
            assert type(value) is float and value == co[i, j], name
    assert truth.contacts[0].active and truth.contacts[1].active
    state = {
        "pen_x": y[K.X],
        "pen_y": y[K.Y],
        "pen_angle": y[K.Q],
        "pen_vx": y[K.VX],
        "pen_vy": y[K.VY],
        "pen_rate": y[K.VQ],
        "wrist_angle": y[K.TH],
        "finger_upper": y[K.RU],
        "finger_lower": y[K.RL],
        "wrist_rate": y[K.VTH],
        "finger_upper_rate": y[K.VRU],
        "finger_lower_rate": y[K.VRL],
        "pen_accel": aux[K.AUX_QACC],
        "wrist_torque": aux[K.AUX_TORQUE],
        "finger_upper_force": aux[K.AUX_FU],
        "finger_lower_force": aux[K.AUX_FL],
    }
    for name, value in state.items():
        assert type(getattr(truth, name)) is float and getattr(truth, name) == value, name
    assert truth.t_ns == 2000 * plant.dt_ns and truth.wrist_torque == 0.001
