"""``pen_controller``: the hand's controller (study section 5, or the delay-tolerant one) as a ROS 2 node.

A thin shell over the controller core that ``pen_controller.kind`` selects
(:func:`pen_controller_node.core.select.make_controller`: ``study`` = eqs 5.3
and 5.10; ``predictive`` = the delay-tolerant controller; the joint servo of
eq 5.1 runs in the hand).  It subscribes to the perceived topics and the
estimator's (never ``/sim/...``) and, once per perceived sample, publishes the
command twice: ``std_msgs/Float64MultiArray`` [T, F, F'] on
``/hand_effort_controller/commands`` (what ros2_control's
``effort_controllers/JointGroupEffortController`` takes) and its stamped twin
on ``/hand_effort_controller/commands_stamped`` (``sensor_msgs/JointState``,
header stamp = the control tick it answers).

The control tick ``now`` (the reference's time and the command's stamp):
``clock_mode: lockstep`` counts the perceived samples (sample k is at
k T_s: exactly one arrives per tick, so the tick is known without reading a
clock and the graph stays bit-identical to the in-process loop);
``clock_mode: realtime`` reads the node's clock (sim time on ``/clock``).

Live-tunable parameters (``ros2 param set /pen_controller reference.frequency 12.0``):
the reference, K_T, D_T and the grasp gains; a change rebuilds the controller
core (its held command restarts).  Every other parameter is read at start-up.
"""

from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor

from pen_common.ros import graph
from pen_common.ros.command_msgs import CommandMessages
from pen_common.ros.estimate_msgs import estimate_from_messages
from pen_common.ros.node_shell import ShellNode
from pen_common.ros.perception_msgs import perception_from_messages
from pen_common.ros.spin import spin
from pen_controller_node.core.select import make_controller

__all__ = ["ControllerNode", "LIVE", "main"]

LIVE = (
    "grasp.penetration_ref",
    "grasp.gain",
    "manipulation.stiffness",
    "manipulation.damping",
    "reference.amplitude",
    "reference.frequency",
)


class ControllerNode(ShellNode):
    """The ``pen_controller`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        extra = {
            "clock_mode": (
                "lockstep",
                ParameterDescriptor(
                    description="lockstep: the control tick is the count of perceived samples times T_s; realtime: "
                    "the node's clock (sim time); allowed: lockstep or realtime",
                    read_only=True,
                ),
            )
        }
        super().__init__(graph.CONTROLLER, live=LIVE, extra=extra, **kwargs)
        self.mode = self.get_parameter("clock_mode").value
        if self.mode not in ("lockstep", "realtime"):
            self._die(f"parameter 'clock_mode' = {self.mode!r}: allowed: lockstep or realtime")
        self.period_ns = int(round(self.cfg.world.timing.sensor_period * 1e9))
        self.ticks = 0
        self.controller = make_controller(self.cfg)
        self.messages = CommandMessages()
        self.make_publishers()
        self.pub = self.pubs[graph.COMMAND_TOPIC]
        self.pub_stamped = self.pubs[graph.STAMPED_COMMAND_TOPIC]
        self.n_perception = len(graph.PERCEPTION_INPUTS)
        self.subscribe_synced(graph.PERCEPTION_INPUTS + graph.ESTIMATE_INPUTS, self.on_sample)
        self.start_ready_announcements()

    def on_config_change(self, cfg) -> None:
        self.controller = make_controller(cfg)

    def now_ns(self) -> int:
        """The control tick of the sample being answered [ns] (see the module docstring)."""
        if self.mode == "lockstep":
            return self.ticks * self.period_ns
        return self.get_clock().now().nanoseconds

    def on_sample(self, row) -> None:
        n = self.n_perception
        perception = perception_from_messages(*row[:n])
        estimate = estimate_from_messages(*row[n:])
        command = self.controller.update(perception, estimate, self.now_ns())
        self.timing.note(perception.t_ns, "command_stamp", command.t_ns)
        self.ticks += 1
        unstamped, stamped = self.messages.fill(command)
        self.pub.publish(unstamped)
        self.pub_stamped.publish(stamped)


def main(args=None) -> int:
    """``ros2 run pen_controller_node pen_controller``."""
    return spin(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
