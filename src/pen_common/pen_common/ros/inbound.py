"""The checks of :mod:`pen_common.core.validate` applied to the messages of each input topic.

A node calls :func:`check_input` on every message of a per-sample input
before it enters a sample (:meth:`pen_common.ros.node_shell.ShellNode.subscribe_synced`);
the bag reader calls it too, so the summary of a bag that holds refused
messages is built from the messages the nodes used.  Accepts rclpy messages
and the ones ``rosbags`` deserialises alike (no rclpy import).
"""

from __future__ import annotations

import math

from pen_common.core.records import JOINT_NAMES
from pen_common.core.validate import InvalidMessage, check_finite, check_joint_state, check_stamp
from pen_common.ros import graph

__all__ = ["check_input", "InvalidMessage"]

_SIM_JOINTS = JOINT_NAMES + graph.PEN_JOINTS
_N_SIM_CONTACT = 2 * len(graph.SIM_CONTACT_ENTRIES)


def _wrench(topic: str, msg) -> None:
    f, t = msg.wrench.force, msg.wrench.torque
    # NaN: the contact is not felt (the interface's convention); infinite: never
    values = [float(v) for v in (f.x, f.y, f.z, t.x, t.y, t.z)]
    check_finite(f"{topic} wrench", [0.0 if v != v else v for v in values])


def _felt_whole(topic: str, msg) -> None:
    """A contact of ``/tactile/contacts`` felt (α̂ finite) is felt whole: its α̂̇ and F̂_n finite too.  The
    estimator uses the rate and force of every felt contact: one NaN among them would make the pen's
    estimate NaN from then on (eq 4.2, held in a symmetric grasp).  A contact not felt (α̂ NaN) is not
    read further, whatever its other values."""
    for j, joint in enumerate(graph.CONTACT_JOINTS):
        alpha, rate, force = float(msg.position[j]), float(msg.velocity[j]), float(msg.effort[j])
        if alpha == alpha and not (rate == rate and force == force):
            raise InvalidMessage(
                f"{topic} {joint}: felt (position {alpha!r}) with velocity {rate!r} and effort {force!r}: "
                "allowed: a felt contact's velocity and effort finite, or position NaN (not felt)"
            )


def _estimate_status(topic: str, msg) -> None:
    """``/pen/estimate_status`` as the controller reads it (:func:`pen_common.ros.estimate_msgs.estimate_from_messages`):
    an entry holding every key of :data:`graph.ESTIMATE_STATUS_KEYS`, the flags "true" or "false", the numbers
    a float each (NaN allowed: no contact felt; infinite never).  Anything else raised in the controller's
    callback and ended the node."""
    if not len(msg.status):
        raise InvalidMessage(f"{topic} has no status entry; allowed: one with {', '.join(graph.ESTIMATE_STATUS_KEYS)}")
    values = {kv.key: kv.value for kv in msg.status[0].values}
    missing = [k for k in graph.ESTIMATE_STATUS_KEYS if k not in values]
    if missing:
        raise InvalidMessage(
            f"{topic} lacks the keys {missing}; allowed: an entry with all of {graph.ESTIMATE_STATUS_KEYS}"
        )
    flags, numbers = graph.ESTIMATE_STATUS_KEYS[:2], graph.ESTIMATE_STATUS_KEYS[2:]
    for k in flags:
        if values[k] not in ("true", "false"):
            raise InvalidMessage(f"{topic} {k} = {values[k]!r}; allowed: 'true' or 'false'")
    for k in numbers:
        try:
            v = float(values[k])
        except ValueError:
            v = math.inf
        if math.isinf(v):
            raise InvalidMessage(f"{topic} {k} = {values[k]!r}; allowed: a finite number, or nan")


def _pose_or_twist(topic: str, msg) -> None:
    """The estimate's pose or twist as read: no infinite value (NaN is a pose not yet known)."""
    if topic == "/pen/pose_estimate":
        p = msg.pose
        values = [p.position.x, p.position.y, p.orientation.z, p.orientation.w]
    else:
        t = msg.twist
        values = [t.linear.x, t.linear.y, t.angular.z]
    check_finite(topic, [0.0 if v != v else float(v) for v in values])


def check_input(topic: str, msg, now_ns: int | None = None) -> int:
    """The stamp [ns] of ``msg`` received on ``topic``, after checking it (InvalidMessage otherwise).

    ``now_ns``: the receiver's clock (sim time); a stamp more than
    :data:`pen_common.core.validate.FUTURE_SLACK_NS` ahead of it is refused.
    """
    s = msg.header.stamp
    t_ns = check_stamp(int(s.sec), int(s.nanosec), now_ns)
    if topic == "/joint_states":
        check_joint_state(topic, msg.name, JOINT_NAMES, (msg.position, msg.velocity, msg.effort), finite=True)
    elif topic == "/tactile/contacts":
        check_joint_state(topic, msg.name, graph.CONTACT_JOINTS, (msg.position, msg.velocity, msg.effort), finite=False)
        _felt_whole(topic, msg)
    elif topic == "/sim/joint_states":
        check_joint_state(topic, msg.name, _SIM_JOINTS, (msg.position, msg.velocity), finite=True)
        if len(msg.effort) != len(_SIM_JOINTS):
            raise InvalidMessage(f"{topic} must have {len(_SIM_JOINTS)} efforts, got {len(msg.effort)}")
    elif topic == "/sim/contacts":
        for arr in (msg.position, msg.velocity, msg.effort):
            if len(arr) != _N_SIM_CONTACT:
                raise InvalidMessage(f"{topic} must have {_N_SIM_CONTACT} values per field, got {len(arr)}")
    elif topic.endswith("/wrench"):
        _wrench(topic, msg)
    elif topic == "/pen/estimate_status":
        _estimate_status(topic, msg)
    elif topic in ("/pen/pose_estimate", "/pen/twist_estimate"):
        _pose_or_twist(topic, msg)
    return t_ns
