"""pen_common.core.wire: what a Pose message keeps of the estimate (docs/architecture.md, step 3)."""

import math

import numpy as np
import pytest

from pen_common.core import wire
from pen_common.core.records import Estimate


def test_yaw_quaternion_is_a_unit_rotation_about_z():
    for yaw in np.linspace(-math.pi, math.pi, 101):
        z, w = wire.yaw_to_quaternion(yaw)
        assert abs(z * z + w * w - 1.0) < 1e-15
        # rotating x by the quaternion gives (cos yaw, sin yaw): 1 - 2z², 2wz
        assert abs((1 - 2 * z * z) - math.cos(yaw)) < 1e-15
        assert abs(2 * w * z - math.sin(yaw)) < 1e-15


def test_yaw_roundtrip_is_exact_to_a_few_ulp_inside_minus_pi_pi():
    rng = np.random.default_rng(1)
    yaws = np.concatenate([rng.uniform(-math.pi, math.pi, 2000), [0.0, 1e-300, -1e-12, 0.7, math.pi]])
    for yaw in yaws:
        back = wire.yaw_roundtrip(float(yaw))
        assert abs(back - yaw) <= 4 * np.spacing(max(abs(yaw), 1e-300)) + 1e-300, yaw
    # near zero the relative accuracy is kept (2 atan2, not the general formula)
    assert abs(wire.yaw_roundtrip(1e-12) / 1e-12 - 1) < 1e-15


def test_yaw_roundtrip_forgets_whole_turns():
    for yaw in (4.0, -4.0, 7.5, 2 * math.pi + 0.1):
        back = wire.yaw_roundtrip(yaw)
        assert -math.pi < back <= math.pi
        assert abs(math.remainder(back - yaw, 2 * math.pi)) < 1e-14


def test_estimate_roundtrip_changes_only_the_angle_and_copies():
    e = Estimate(
        t_ns=123456789,
        detected=True,
        position_reliable=False,
        x=0.1 + 1e-17,
        y=-2.5e-4,
        angle=0.3 + 2 * math.pi,
        vx=1e-9,
        vy=-3.0,
        rate=17.25,
        accel=-1234.5,
        s_upper=0.01,
        s_lower=-0.02,
    )
    r = wire.estimate_roundtrip(e)
    assert r is not e and e.angle == 0.3 + 2 * math.pi  # input untouched
    assert abs(r.angle - 0.3) < 1e-14
    for name in ("t_ns", "detected", "position_reliable", "x", "y", "vx", "vy", "rate", "accel", "s_upper", "s_lower"):
        assert getattr(r, name) == getattr(e, name), name  # float64-exact
    assert type(r.t_ns) is int and type(r.detected) is bool


def test_the_reference_goes_on_the_wire_exactly_and_a_bad_one_is_refused():
    from pen_common.core.validate import InvalidMessage
    from pen_common.ros.command_msgs import ReferenceMessage, reference_from

    msg = ReferenceMessage().fill(1_230_000_000, (0.3 + 1e-17, -2.75))
    assert reference_from(msg) == (1_230_000_000, 0.3 + 1e-17, -2.75)  # float64-exact, the tick's stamp
    msg.velocity = [math.nan]
    with pytest.raises(InvalidMessage, match="non-finite"):
        reference_from(msg)
    msg.velocity, msg.name = [0.0], ["wrist_joint"]
    with pytest.raises(InvalidMessage, match="pen_yaw"):
        reference_from(msg)


def test_yaw_roundtrip_is_the_quaternion_and_back_bit_for_bit():
    # yaw_roundtrip writes out yaw_to_quaternion then quaternion_to_yaw (the graph's two halves)
    rng = np.random.default_rng(3)
    yaws = np.concatenate([rng.uniform(-10.0, 10.0, 2000), [0.0, -0.0, np.pi, -np.pi, 1e-300, 7.0 * np.pi]])
    for yaw in yaws.tolist():
        assert wire.yaw_roundtrip(yaw).hex() == wire.quaternion_to_yaw(*wire.yaw_to_quaternion(yaw)).hex()
