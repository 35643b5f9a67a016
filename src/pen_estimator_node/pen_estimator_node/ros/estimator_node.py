"""``pen_estimator``: the pen's pose from the perceived variables (study section 4) as a ROS 2 node.

A thin shell over :class:`pen_estimator_node.core.estimator.PoseEstimator`
(eqs 4.1-4.18).  It subscribes to the perceived topics only (``/joint_states``,
``/fingertip/*/wrench``, ``/tactile/contacts``; never ``/sim/...``), and per
sample publishes ``/pen/pose_estimate``, ``/pen/twist_estimate`` and
``/pen/estimate_status`` with the sample's stamp
(:mod:`pen_common.ros.estimate_msgs`).
"""

from __future__ import annotations

import sys

from pen_common.ros import graph
from pen_common.ros.estimate_msgs import EstimateMessages
from pen_common.ros.node_shell import ShellNode
from pen_common.ros.perception_msgs import perception_from_messages
from pen_common.ros.spin import spin
from pen_estimator_node.core.estimator import PoseEstimator


class EstimatorNode(ShellNode):
    """The ``pen_estimator`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(graph.ESTIMATOR, **kwargs)
        self.estimator = PoseEstimator(self.cfg)
        self.msgs = EstimateMessages()
        self.make_publishers()
        self.publish_list = [(self.pubs[name], msg) for name, msg in self.msgs.by_topic.items()]
        self.subscribe_synced(graph.PERCEPTION_INPUTS, self.on_sample)
        self.start_ready_announcements()

    def on_sample(self, row) -> None:
        self.msgs.fill(self.estimator.update(perception_from_messages(*row)))
        self.publish_all(self.publish_list)


def main(args=None) -> int:
    return spin(EstimatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
