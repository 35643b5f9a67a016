"""The hand's interface as messages: what a real hand (or the ``pen_sensors``
node) publishes, and back to :class:`~pen_common.core.records.Perception`.

* ``/joint_states`` (``sensor_msgs/JointState``): θ̂, r̂, r̂' with rates and
  the applied efforts, joint names :data:`pen_common.core.records.JOINT_NAMES`;
* ``/fingertip/{upper,lower}/wrench`` (``geometry_msgs/WrenchStamped``): the
  force of the pen on each finger in the hand frame 2;
* ``/tactile/contacts`` (``sensor_msgs/JointState`` of the virtual contact
  joints): α̂, α̂̇ and F̂_n, NaN angle and rate when a contact is not felt.

Pure conversions, no rclpy import: the estimator and controller nodes depend
on this package, not on the simulator's.  The decoders accept rclpy messages
and the ones ``rosbags`` deserialises from a bag alike.
"""

from __future__ import annotations

import ast
import math

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from pen_common.core.perception import normal_force
from pen_common.core.records import JOINT_NAMES, LOWER, UPPER, Perception
from pen_common.ros import graph
from pen_common.ros.stamps import set_stamps, stamp_ns

NAN = float("nan")


def parse_value(text: str):
    """A diagnostics value written with ``repr`` back to Python (None, bool, int, float, str)."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        if text == "nan":
            return NAN
        if text in ("inf", "-inf"):
            return float(text)
        return text


class PerceptionMessages:
    """Pre-allocated messages of one perceived sample, by topic."""

    def __init__(self):
        self.joints = JointState()
        self.joints.name = list(JOINT_NAMES)
        self.wrench = [WrenchStamped(), WrenchStamped()]
        for w, frame in zip(self.wrench, (graph.UPPER_FINGERTIP, graph.LOWER_FINGERTIP)):
            w.header.frame_id = frame
        self.tactile = JointState()
        self.tactile.name = list(graph.CONTACT_JOINTS)
        # keyed in graph.PERCEPTION_INPUTS order
        self.by_topic = dict(
            zip(graph.PERCEPTION_INPUTS, (self.joints, self.wrench[UPPER], self.wrench[LOWER], self.tactile))
        )

    def fill(self, p: Perception, applied: tuple[float, float, float]) -> dict:
        """Copy ``p`` into the messages; ``applied`` = the efforts the hand's joint
        drivers report (T, F, F'), as ros2_control's effort state interfaces do."""
        set_stamps((self.joints, self.wrench[0], self.wrench[1], self.tactile), p.t_ns)
        j = self.joints
        j.position = [p.wrist_angle, p.finger_upper, p.finger_lower]
        j.velocity = [p.wrist_rate, p.finger_upper_rate, p.finger_lower_rate]
        j.effort = [float(applied[0]), float(applied[1]), float(applied[2])]
        wu, wl = self.wrench[UPPER].wrench.force, self.wrench[LOWER].wrench.force
        wu.x, wu.y = p.force_upper_x, p.force_upper_y
        wl.x, wl.y = p.force_lower_x, p.force_lower_y
        t = self.tactile
        t.position = [p.alpha_upper, p.alpha_lower]
        t.velocity = [p.alpha_rate_upper, p.alpha_rate_lower]
        t.effort = [normal_force(p, UPPER), normal_force(p, LOWER)]
        return self.by_topic


def perception_from_messages(joints, wrench_upper, wrench_lower, tactile) -> Perception:
    """Perception of one sample from ``/joint_states``, ``/fingertip/*/wrench`` and
    ``/tactile/contacts`` (a contact is felt when its α̂ is not NaN)."""
    jp, jv = joints.position, joints.velocity
    tp, tv = tactile.position, tactile.velocity
    au, al = float(tp[0]), float(tp[1])
    fu, fl = wrench_upper.wrench.force, wrench_lower.wrench.force
    return Perception(
        stamp_ns(joints),
        not math.isnan(au),
        not math.isnan(al),
        au,
        al,
        float(tv[0]),
        float(tv[1]),
        float(fu.x),
        float(fu.y),
        float(fl.x),
        float(fl.y),
        float(jp[1]),
        float(jp[2]),
        float(jp[0]),
        float(jv[1]),
        float(jv[2]),
        float(jv[0]),
    )


def applied_efforts(joints) -> tuple[float, float, float]:
    """(T, F, F') of a ``/joint_states`` message."""
    e = joints.effort
    return float(e[0]), float(e[1]), float(e[2])
