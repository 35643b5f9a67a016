"""The fast CDR decoder gives the very message ``deserialize_message`` gives, on every type the nodes decode."""

from __future__ import annotations

import array
import functools
import random

import pytest

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, String  # noqa: E402

from pen_common.ros import cdr_decode, graph  # noqa: E402
from pen_common.ros.node_shell import message_class  # noqa: E402


def _same(a, b) -> None:
    """Equal field for field, and of the same Python type at every level."""
    assert type(a) is type(b)
    if hasattr(a, "get_fields_and_field_types"):
        assert a._check_fields == b._check_fields
        for name in a.get_fields_and_field_types():
            _same(getattr(a, name), getattr(b, name))
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, array.array):
        assert a.typecode == b.typecode and a.tobytes() == b.tobytes()
    else:
        assert a == b or (a != a and b != b)  # NaN is NaN


def _header(rng: random.Random) -> Header:
    frame = rng.choice(["", "world", "pen", "ü-frame", "x" * rng.randint(0, 40)])
    return Header(stamp=Time(sec=rng.randint(-(2**31), 2**31 - 1), nanosec=rng.randint(0, 999_999_999)), frame_id=frame)


def _floats(rng: random.Random, n: int) -> list[float]:
    return [rng.choice([rng.uniform(-1e3, 1e3), 0.0, -0.0, float("inf"), float("nan"), 1e-300]) for _ in range(n)]


def _samples(rng: random.Random) -> list:
    out = []
    for _ in range(30):
        n = rng.randint(0, 6)
        out.append(
            JointState(
                header=_header(rng),
                name=[rng.choice(["a", "joint_1", "", "é"]) for _ in range(rng.randint(0, 6))],
                position=_floats(rng, n),
                velocity=_floats(rng, rng.choice([0, n])),
                effort=_floats(rng, rng.randint(0, 3)),
            )
        )
        w = WrenchStamped(header=_header(rng))
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = _floats(rng, 3)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = _floats(rng, 3)
        p = PoseStamped(header=_header(rng))
        p.pose.position.x, p.pose.position.y, p.pose.position.z = _floats(rng, 3)
        q = p.pose.orientation
        q.x, q.y, q.z, q.w = _floats(rng, 4)
        t = TwistStamped(header=_header(rng))
        t.twist.linear.x, t.twist.angular.z = _floats(rng, 2)
        a = AccelStamped(header=_header(rng))
        a.accel.angular.y = _floats(rng, 1)[0]
        status = [
            DiagnosticStatus(
                level=bytes([rng.randint(0, 3)]),
                name=rng.choice(["pen_estimator", ""]),
                message=rng.choice(["ok", "grasp lost", ""]),
                hardware_id=rng.choice(["", "hw"]),
                values=[KeyValue(key=f"k{i}", value=str(rng.random())) for i in range(rng.randint(0, 5))],
            )
            for _ in range(rng.randint(0, 3))
        ]
        dims = [MultiArrayDimension(label="joints", size=rng.randint(0, 9), stride=rng.randint(0, 9))]
        f = Float64MultiArray(data=_floats(rng, rng.randint(0, 7)))
        f.layout.dim = dims[: rng.randint(0, 1)]
        f.layout.data_offset = rng.randint(0, 2**32 - 1)
        out += [w, p, t, a, DiagnosticArray(header=_header(rng), status=status), f]
        out += [Clock(clock=_header(rng).stamp), String(data=rng.choice(["", "urdf <robot/>"]))]
    return out


def test_decodes_what_rclpy_decodes_on_every_type_of_the_graph():
    rng = random.Random(7)
    samples = _samples(rng)
    types = {message_class(t.type) for t in graph.TOPIC.values()} | {type(m) for m in samples}
    for m in samples:
        data = serialize_message(m)
        _same(cdr_decode.decoder(type(m))(data), deserialize_message(data, type(m)))
    for cls in types:  # the default message of every topic's type, decoded or left to rclpy
        data = serialize_message(cls())
        _same(cdr_decode.decoder(cls)(data), deserialize_message(data, cls))


def _rclpy_decode(data: bytes, cls):
    return deserialize_message(data, cls)


def _outcome(decode, data: bytes):
    try:
        return decode(data)
    except Exception:
        return None


def test_truncated_or_garbled_samples_refused_as_rclpy_refuses_them():
    """Every cut and a thousand random byte changes: refused by both, or the same message from both."""
    rng = random.Random(11)
    for m in _samples(rng)[:16]:
        cls = type(m)
        data = serialize_message(m)
        variants = [data[:cut] for cut in range(len(data))]
        for _ in range(60):
            bad = bytearray(data)
            for _ in range(rng.randint(1, 3)):
                bad[rng.randrange(4, len(bad))] = rng.randrange(256)
            variants.append(bytes(bad))
        ours_decode = cdr_decode.decoder(cls)
        rclpy_decode = functools.partial(_rclpy_decode, cls=cls)
        for v in variants:
            ours, theirs = _outcome(ours_decode, v), _outcome(rclpy_decode, v)
            assert (ours is None) == (theirs is None), (cls.__name__, v)
            if ours is not None:
                _same(ours, theirs)


def test_every_type_the_nodes_decode_is_read_by_the_fast_path():
    """No fallback to rclpy for the types of the nodes' inputs (a silent fallback would cost the CPU back)."""
    for cls in (JointState, WrenchStamped, PoseStamped, TwistStamped, DiagnosticArray, Clock, Float64MultiArray):
        cdr_decode._struct_reader(cls)  # raises Unsupported for a type it would leave to rclpy
