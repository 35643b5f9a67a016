"""The controller's command as messages: ros2_control's shape, and a stamped twin that says its age.

* ``/hand_effort_controller/commands``: ``std_msgs/Float64MultiArray`` with
  ``data = [T, F_upper, F_lower]`` in the joint order of
  :data:`pen_common.core.records.JOINT_NAMES` (``wrist_joint``,
  ``upper_finger_joint``, ``lower_finger_joint``) and an empty layout: what
  ``effort_controllers/JointGroupEffortController`` accepts, so a real hand's
  ros2_control can take it unchanged.  It carries no time.
* ``/hand_effort_controller/commands_stamped``: ``sensor_msgs/JointState``
  with ``header.stamp`` = the control tick the command stands for (the sample
  it answers), ``name`` = the joint names and ``effort`` = the same three
  efforts (``position`` and ``velocity`` empty).  The simulated hand takes this
  one, so it knows each command's age and, in lockstep, which sample it
  answers (docs/model.md, "Time").

Both are published for every command, with the same efforts; beside them the
reference the controller in use gives at that tick (``/pen/reference``:
``sensor_msgs/JointState`` of the joint ``pen_yaw``, ``position`` = [q_r],
``velocity`` = [q̇_r], the command's stamp), so that a live change of the
reference is recorded.  Decoders accept rclpy messages and the ones
``rosbags`` deserialises alike.
"""

from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from pen_common.core.records import JOINT_NAMES, Command
from pen_common.core.validate import InvalidMessage, check_efforts, check_finite, check_stamp
from pen_common.ros import graph
from pen_common.ros.stamps import set_stamp

__all__ = ["CommandMessages", "ReferenceMessage", "command_from_message", "command_from_stamped", "reference_from"]


class CommandMessages:
    """The two pre-allocated messages of one command (unstamped and stamped)."""

    def __init__(self):
        self.array = Float64MultiArray()
        self.stamped = JointState()
        self.stamped.name = list(JOINT_NAMES)

    def fill(self, c: Command) -> tuple[Float64MultiArray, JointState]:
        """Copy ``c`` into both messages; returns (unstamped, stamped)."""
        efforts = [c.wrist_torque, c.finger_upper_force, c.finger_lower_force]
        self.array.data = efforts
        set_stamp(self.stamped.header.stamp, c.t_ns)
        self.stamped.effort = efforts
        return self.array, self.stamped


class ReferenceMessage:
    """The pre-allocated ``/pen/reference`` message: q_r, q̇_r at a tick."""

    def __init__(self):
        self.msg = JointState()
        self.msg.name = [graph.REFERENCE_JOINT]

    def fill(self, t_ns: int, reference: tuple[float, float]) -> JointState:
        set_stamp(self.msg.header.stamp, t_ns)
        self.msg.position = [float(reference[0])]
        self.msg.velocity = [float(reference[1])]
        return self.msg


def reference_from(msg) -> tuple[int, float, float]:
    """(tick [ns], q_r [rad], q̇_r [rad/s]) of a ``/pen/reference`` message (InvalidMessage otherwise)."""
    s = msg.header.stamp
    t_ns = check_stamp(int(s.sec), int(s.nanosec))
    if list(msg.name) != [graph.REFERENCE_JOINT] or len(msg.position) != 1 or len(msg.velocity) != 1:
        raise InvalidMessage(
            f"{graph.REFERENCE_TOPIC} must be joint {graph.REFERENCE_JOINT} with one position and velocity"
        )
    values = [float(msg.position[0]), float(msg.velocity[0])]
    check_finite(graph.REFERENCE_TOPIC, values)
    return t_ns, values[0], values[1]


def command_from_message(msg, limits: tuple[float, float, float] | None = None) -> Command:
    """Command of a ``Float64MultiArray`` (3 finite efforts within ``limits``, no time: t_ns = 0;
    :class:`pen_common.core.validate.InvalidMessage`, a ValueError, otherwise)."""
    return Command(*check_efforts(msg.data, limits), 0)


def command_from_stamped(msg, limits: tuple[float, float, float] | None = None) -> Command:
    """Command of the stamped ``JointState`` twin (3 finite efforts in joint order, within ``limits``;
    :class:`pen_common.core.validate.InvalidMessage`, a ValueError, otherwise).

    Whatever arrives over DDS is untrusted: a wrong joint list, a wrong number
    of efforts, a non-finite one, one beyond the hand's limit or an invalid
    stamp is refused with the reason (:mod:`pen_common.core.validate`; the
    simulator counts it as rejected and holds the last good command).
    """
    s = msg.header.stamp
    t_ns = check_stamp(int(s.sec), int(s.nanosec))
    return Command(*check_efforts(msg.effort, limits, msg.name), t_ns)
