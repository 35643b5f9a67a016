"""The controller's command message, as ros2_control's effort controllers take it.

``/hand_effort_controller/commands`` is ``std_msgs/Float64MultiArray`` with
``data = [T, F_upper, F_lower]`` in the joint order of
:data:`pen_common.core.records.JOINT_NAMES` (``wrist_joint``,
``upper_finger_joint``, ``lower_finger_joint``) and an empty layout: the shape
``effort_controllers/JointGroupEffortController`` accepts.  No stamp is
needed: in lockstep exactly one command answers each sample, in order, over a
reliable topic; in real time the hand applies the latest one.  Pure, no rclpy.
"""
from __future__ import annotations

from std_msgs.msg import Float64MultiArray

from pen_common.core.records import Command


class CommandMessage:
    """A pre-allocated command message."""

    def __init__(self):
        self.msg = Float64MultiArray()

    def fill(self, c: Command) -> Float64MultiArray:
        self.msg.data = [c.wrist_torque, c.finger_upper_force, c.finger_lower_force]
        return self.msg


def command_from_message(msg) -> Command:
    """Command of a ``Float64MultiArray`` (3 efforts; ValueError otherwise)."""
    return Command.from_list(msg.data)
