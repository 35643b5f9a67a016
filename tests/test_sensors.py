"""Sensor layer (study section 3.3): the 14 perceived variables, contact felt only
with a normal force, noise, quantisation and inbound delay."""

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.records import LOWER, UPPER, Command
from pen_lab.core.drop import drop_config
from pen_sim_node.core.plant import Plant
from pen_sim_node.core.sensors import SensorLayer, normal_force, resolve_force, tangential_force

CFG = load_config()


def _drop_truths(n=40, **over):
    """Truth samples of the section 4.3 drop (sliding contacts at unequal angles)."""
    cfg = drop_config().with_overrides(over) if over else drop_config()
    plant = Plant(cfg)
    out = [plant.truth()]
    for _ in range(n):
        plant.advance(plant.steps_per_sample)
        out.append(plant.truth())
    return cfg, out


def test_contact_quantities_exist_only_while_a_normal_force_is_felt():
    cfg, truths = _drop_truths()
    sensors = SensorLayer(cfg)
    seen_none = seen_lower_only = False
    for truth in truths:
        p = sensors.sample(truth)
        for felt, c, names in (
            (p.contact_upper, truth.contacts[0], ("alpha_upper", "alpha_rate_upper", "force_upper_x", "force_upper_y")),
            (p.contact_lower, truth.contacts[1], ("alpha_lower", "alpha_rate_lower", "force_lower_x", "force_lower_y")),
        ):
            assert felt == (c.active and c.normal_force > 0.0)
            values = [getattr(p, n) for n in names]
            assert all(math.isnan(v) for v in values) if not felt else all(math.isfinite(v) for v in values)
        # proprioception (variables 9-14) is always there
        assert all(
            math.isfinite(v)
            for v in (
                p.finger_upper,
                p.finger_lower,
                p.wrist_angle,
                p.finger_upper_rate,
                p.finger_lower_rate,
                p.wrist_rate,
            )
        )
        assert p.t_ns == truth.t_ns
        seen_none |= not (p.contact_upper or p.contact_lower)
        seen_lower_only |= p.contact_lower and not p.contact_upper
    assert seen_none and seen_lower_only  # the drop starts in free fall, then lands on the lower finger


def test_resolved_forces_are_the_contact_normal_and_friction():
    """Variables 5-8: the frame-2 force on the finger resolved along the contact gives
    |F_n| and the reaction of the friction on the pen, for both fingers."""
    cfg, truths = _drop_truths(60)
    sensors = SensorLayer(cfg)
    checked = 0
    for truth in truths:
        p = sensors.sample(truth)
        for finger, felt in ((UPPER, p.contact_upper), (LOWER, p.contact_lower)):
            if not felt:
                assert math.isnan(normal_force(p, finger))
                continue
            c = truth.contacts[finger]
            assert normal_force(p, finger) == pytest.approx(c.normal_force, rel=1e-12, abs=1e-15)
            assert tangential_force(p, finger) == pytest.approx(-c.tangential_force, rel=1e-12, abs=1e-15)
            checked += abs(c.tangential_force) > 1e-4 and abs(c.angle) > 0.1
    assert checked > 10  # sliding contacts with the pen tilted were among them


def test_resolve_force_geometry():
    # pen turned by α relative to the hand; the upper finger is pushed along +n, the lower along -n
    a = 0.4
    n = np.array([-math.sin(a), math.cos(a)])
    u = np.array([math.cos(a), math.sin(a)])
    f = 0.3 * n + 0.05 * u
    assert resolve_force(*f, a, UPPER) == pytest.approx((0.3, 0.05))
    assert resolve_force(*(-f), a, LOWER) == pytest.approx((0.3, -0.05))


def test_force_threshold_hides_a_light_touch():
    plant = Plant(CFG)
    truth = plant.step_sample(Command(0.0, -0.07, -0.07))
    fn = min(c.normal_force for c in truth.contacts)
    assert fn > 0
    below = SensorLayer(CFG.with_overrides({"pen_sensors.force_threshold": 0.5 * fn})).sample(truth)
    above = SensorLayer(
        CFG.with_overrides({"pen_sensors.force_threshold": 2.0 * max(c.normal_force for c in truth.contacts)})
    ).sample(truth)
    assert below.contact_upper and below.contact_lower
    assert not above.contact_upper and not above.contact_lower and math.isnan(above.alpha_upper)


def test_noise_is_seeded_gaussian_with_the_configured_std():
    std = {
        "angle": 1e-3,
        "angle_rate": 0.02,
        "force": 5e-3,
        "position": 1e-5,
        "velocity": 1e-3,
        "wrist_angle": 2e-3,
        "wrist_rate": 0.05,
    }
    cfg = CFG.with_overrides({f"pen_sensors.noise.{k}": v for k, v in std.items()})
    truth = Plant(cfg).truth()
    clean = SensorLayer(CFG).sample(truth)
    s1, s2 = SensorLayer(cfg), SensorLayer(cfg)
    rows = []
    for _ in range(4000):
        a, b = s1.sample(truth), s2.sample(truth)
        assert a == b  # same seed, same stream (the grasp: no NaN fields)
        rows.append(a)

    def spread(name):
        x = np.array([getattr(r, name) for r in rows]) - getattr(clean, name)
        return x.mean(), x.std()

    for name, key in (
        ("alpha_upper", "angle"),
        ("alpha_rate_lower", "angle_rate"),
        ("force_upper_y", "force"),
        ("force_lower_x", "force"),
        ("finger_upper", "position"),
        ("finger_lower_rate", "velocity"),
        ("wrist_angle", "wrist_angle"),
        ("wrist_rate", "wrist_rate"),
    ):
        mean, sd = spread(name)
        assert sd == pytest.approx(std[key], rel=0.06), name  # 4000 draws: ~1.1 % std error of a std
        assert abs(mean) < 4 * std[key] / math.sqrt(4000), name
    s1.reset()
    assert s1.sample(truth) == rows[0]  # reset restarts the stream


def test_quantisation_rounds_to_the_step():
    cfg = CFG.with_overrides(
        {
            "pen_sensors.quantization.angle": 1e-3,
            "pen_sensors.quantization.force": 1e-2,
            "pen_sensors.quantization.position": 1e-4,
        }
    )
    _, truths = _drop_truths(40)
    sensors = SensorLayer(cfg)
    for truth in truths[5:]:
        p = sensors.sample(truth)
        for name, step in (
            ("wrist_angle", 1e-3),
            ("finger_upper", 1e-4),
            ("finger_lower", 1e-4),
            ("alpha_lower", 1e-3),
            ("force_lower_y", 1e-2),
        ):
            v = getattr(p, name)
            if math.isfinite(v):
                assert abs(v / step - round(v / step)) < 1e-9, name
                assert abs(v - getattr(SensorLayer(CFG).sample(truth), name)) <= 0.5 * step + 1e-15


def test_inbound_delay_delivers_old_samples_stamped_when_they_were_sensed():
    delay = 3
    _, truths = _drop_truths(20)
    clean = SensorLayer(CFG)
    delayed = SensorLayer(CFG.with_overrides({"pen_sensors.delay_samples": delay}))
    fresh = [clean.sample(t) for t in truths]
    late = [delayed.sample(t) for t in truths]
    for k, p in enumerate(late):
        src = fresh[max(k - delay, 0)]
        assert p.t_ns == truths[max(k - delay, 0)].t_ns  # the time it stands for
        for name in ("contact_lower", "finger_upper", "wrist_rate"):
            assert getattr(p, name) == getattr(src, name)
        assert (math.isnan(p.alpha_lower) and math.isnan(src.alpha_lower)) or p.alpha_lower == src.alpha_lower
