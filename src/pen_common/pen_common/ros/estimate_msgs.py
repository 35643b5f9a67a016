"""Messages of the pose estimator and back to :class:`~pen_common.core.records.Estimate`.

Pure conversions, no rclpy import:

* ``/pen/pose_estimate`` (``geometry_msgs/PoseStamped``, frame ``world``):
  p̂ and q̂, the yaw as the quaternion of :func:`pen_common.core.wire.yaw_to_quaternion`;
* ``/pen/twist_estimate`` (``geometry_msgs/TwistStamped``, frame ``world``):
  p̂̇ and q̂̇ (eq 4.2);
* ``/pen/estimate_status`` (``diagnostic_msgs/DiagnosticArray``): what a pose
  cannot say, level OK (tracking), WARN (position unreliable: symmetric grasp,
  eq 4.12) or STALE (no contact felt: pose held), with the values
  ``detected``, ``position_reliable``, ``angular_acceleration`` (q̂̈, eq 4.3),
  ``s_upper``, ``s_lower`` (ŝ, ŝ', eqs 4.7-4.12) written with ``repr``
  (lossless for float64).

Decoding the quaternion with :func:`pen_common.core.wire.quaternion_to_yaw` gives
exactly :func:`pen_common.core.wire.estimate_roundtrip`'s angle, so the controller
node sees what the in-process controller sees.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped

from pen_common.core import wire
from pen_common.core.records import Estimate
from pen_common.ros import graph
from pen_common.ros.stamps import set_stamps, stamp_ns

STATUS_NAME = "pen_estimator: estimate"
STATUS_KEYS = graph.ESTIMATE_STATUS_KEYS


class EstimateMessages:
    """Pre-allocated messages of one estimate, by topic."""

    def __init__(self):
        self.pose = PoseStamped()
        self.twist = TwistStamped()
        self.pose.header.frame_id = graph.WORLD
        self.twist.header.frame_id = graph.WORLD
        self.status = DiagnosticArray()
        self.values = [KeyValue(key=k, value="") for k in STATUS_KEYS]
        self.entry = DiagnosticStatus(name=STATUS_NAME, hardware_id="pen", values=self.values)
        self.status.status = [self.entry]
        # keyed in graph.ESTIMATE_INPUTS order
        self.by_topic = dict(zip(graph.ESTIMATE_INPUTS, (self.pose, self.twist, self.status)))

    def fill(self, e: Estimate) -> dict:
        set_stamps((self.pose, self.twist, self.status), e.t_ns)
        p = self.pose.pose
        p.position.x = e.x
        p.position.y = e.y
        p.orientation.z, p.orientation.w = wire.yaw_to_quaternion(e.angle)
        t = self.twist.twist
        t.linear.x = e.vx
        t.linear.y = e.vy
        t.angular.z = e.rate
        if not e.detected:
            self.entry.level, self.entry.message = DiagnosticStatus.STALE, "no contact felt: pose held"
        elif not e.position_reliable:
            self.entry.level, self.entry.message = DiagnosticStatus.WARN, "position unreliable (eq 4.12)"
        else:
            self.entry.level, self.entry.message = DiagnosticStatus.OK, "tracking"
        v = self.values
        v[0].value = "true" if e.detected else "false"
        v[1].value = "true" if e.position_reliable else "false"
        v[2].value = repr(float(e.accel))
        v[3].value = repr(float(e.s_upper))
        v[4].value = repr(float(e.s_lower))
        return self.by_topic


def estimate_from_messages(pose, twist, status) -> Estimate:
    """Estimate of one sample from the three estimator topics (rclpy or rosbags messages)."""
    p, t = pose.pose, twist.twist
    values = {kv.key: kv.value for kv in status.status[0].values}
    return Estimate(
        t_ns=stamp_ns(pose),
        detected=values["detected"] == "true",
        position_reliable=values["position_reliable"] == "true",
        x=float(p.position.x),
        y=float(p.position.y),
        angle=wire.quaternion_to_yaw(p.orientation.z, p.orientation.w),
        vx=float(t.linear.x),
        vy=float(t.linear.y),
        rate=float(t.angular.z),
        accel=float(values["angular_acceleration"]),
        s_upper=float(values["s_upper"]),
        s_lower=float(values["s_lower"]),
    )
