"""``pen_controller``: grasp and pen-angle impedance control (study section 5) as a ROS 2 node.

A thin shell over :class:`pen_controller_node.core.controller.ImpedanceController`
(eqs 5.3, 5.10; the joint servo of eq 5.1 runs in the hand, ``pen_sim``).  It
subscribes to the perceived topics and the estimator's (never ``/sim/...``)
and, once per sample, publishes ``std_msgs/Float64MultiArray`` [T, F, F'] on
``/hand_effort_controller/commands`` (reliable), the interface of ros2_control's
``effort_controllers/JointGroupEffortController``: a real hand's ros2_control
could take these commands unchanged.

Live-tunable parameters (``ros2 param set /pen_controller reference.frequency 12.0``):
the reference, K_T, D_T and the grasp gains; a change rebuilds the controller
core (its held command restarts).  Every other parameter is read at start-up.
"""
from __future__ import annotations

import sys

from pen_common.ros import graph
from pen_common.ros.node_shell import ShellNode, spin
from pen_estimator_node.ros.estimator_node import PERCEPTION_INPUTS
from pen_estimator_node.ros.conversions import estimate_from_messages
from pen_common.ros.conversions import perception_from_messages
from pen_controller_node.core.controller import ImpedanceController
from pen_controller_node.ros.conversions import CommandMessage

ESTIMATE_INPUTS = ("/pen/pose_estimate", "/pen/twist_estimate", "/pen/estimate_status")
LIVE = ("grasp.penetration_ref", "grasp.gain", "manipulation.stiffness", "manipulation.damping",
        "reference.amplitude", "reference.frequency")


class ControllerNode(ShellNode):
    """The ``pen_controller`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(graph.CONTROLLER, live=LIVE, **kwargs)
        self.controller = ImpedanceController(self.cfg)
        self.command = CommandMessage()
        self.make_publishers()
        self.pub = self.pubs[graph.COMMAND_TOPIC]
        self.n_perception = len(PERCEPTION_INPUTS)
        self.subscribe_synced(PERCEPTION_INPUTS + ESTIMATE_INPUTS, self.on_sample)
        self.start_ready_announcements()

    def on_config_change(self, cfg) -> None:
        self.controller = ImpedanceController(cfg)

    def on_sample(self, row) -> None:
        n = self.n_perception
        perception = perception_from_messages(*row[:n])
        estimate = estimate_from_messages(*row[n:])
        self.pub.publish(self.command.fill(self.controller.update(perception, estimate)))


def main(args=None) -> int:
    return spin(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
