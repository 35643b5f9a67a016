"""The checks of :mod:`pen_common.core.validate` applied to the messages of each input topic.

A node calls :func:`check_input` on every message of a per-sample input
before it enters a sample (:meth:`pen_common.ros.node_shell.ShellNode.subscribe_synced`);
the bag reader calls it too, so the summary of a bag that holds refused
messages is built from the messages the nodes used.  Accepts rclpy messages
and the ones ``rosbags`` deserialises alike (no rclpy import).
"""

from __future__ import annotations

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
    return t_ns
