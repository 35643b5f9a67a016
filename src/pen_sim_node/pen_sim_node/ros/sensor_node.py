"""``pen_sensors``: the hand's senses (study section 3.3) as a ROS 2 node.

A thin shell over :class:`pen_sim_node.core.sensors.SensorLayer`.  Per sample it
takes the simulator's truth (``/sim/joint_states``, ``/sim/contacts``,
``/sim/fingertip/*/wrench``, all of one stamp) and publishes what the hand
perceives, where a real hand's drivers would:

* ``/joint_states`` (``sensor_msgs/JointState``, joints ``wrist_joint``,
  ``upper_finger_joint``, ``lower_finger_joint``): θ̂, r̂, r̂', their rates, and
  the applied efforts (ros2_control's joint_state_broadcaster convention);
* ``/fingertip/upper/wrench``, ``/fingertip/lower/wrench``
  (``geometry_msgs/WrenchStamped``, frames ``upper_fingertip`` /
  ``lower_fingertip`` with the hand frame 2's axes): the force of the pen on
  each finger, NaN when not felt;
* ``/tactile/contacts`` (``sensor_msgs/JointState`` of the virtual joints
  ``upper_fingertip_contact``, ``lower_fingertip_contact``): position α̂,
  velocity α̂̇, effort F̂_n; NaN when not felt.

Each message carries the sample's stamp t_k; noise, quantisation and delay are
the core's (``pen_sensors`` parameters).
"""

from __future__ import annotations

import sys

from pen_common.ros import graph
from pen_common.ros.node_shell import ShellNode
from pen_common.ros.perception_msgs import PerceptionMessages
from pen_common.ros.spin import spin
from pen_sim_node.core.sensors import SensorLayer
from pen_sim_node.ros.truth_msgs import truth_from_messages


class SensorNode(ShellNode):
    """The ``pen_sensors`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(graph.SENSORS, **kwargs)
        self.sensors = SensorLayer(self.cfg)
        self.msgs = PerceptionMessages()
        self.make_publishers()
        self.publish_list = [(self.pubs[name], msg) for name, msg in self.msgs.by_topic.items()]
        self.subscribe_synced(graph.TRUTH_INPUTS, self.on_sample)
        self.start_ready_announcements()

    def on_sample(self, row) -> None:
        truth = truth_from_messages(*row)
        perception = self.sensors.sample(truth)
        self.msgs.fill(perception, (truth.wrist_torque, truth.finger_upper_force, truth.finger_lower_force))
        self.publish_all(self.publish_list)


def main(args=None) -> int:
    return spin(SensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
