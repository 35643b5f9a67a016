"""Messages of the simulator (``/clock``, ``/sim/...``, ``/diagnostics``) and of
the sensor layer (``/joint_states``, ``/fingertip/*/wrench``,
``/tactile/contacts``), and back to records.

Pure conversions, no rclpy import and no arithmetic beyond copying: every
record field crosses as a float64 message field (lossless), the pen's yaw of
``/sim/pen/pose`` goes through :mod:`pen_common.core.wire` (its lossless copy is
``pen_yaw`` in ``/sim/joint_states``).  The publishers fill pre-allocated
messages in place (:class:`TruthMessages`, :class:`PerceptionMessages`) so a
sample costs no allocation beyond the arrays.

The decoders (``*_from_messages``) accept rclpy messages and the ones
``rosbags`` deserialises from a bag alike (same field names; arrays may be
numpy arrays), so the recorder and :mod:`pen_hand.ros.bag` rebuild the records
with the same code the nodes use.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from pen_common.core import wire
from pen_common.core.records import FINGERS, JOINT_NAMES, LOWER, UPPER, ContactTruth, PlantTruth
from pen_common.ros import graph
from pen_common.ros.stamps import set_stamp, stamp_ns

NAN = float("nan")

SIM_JOINT_NAMES = list(JOINT_NAMES) + list(graph.PEN_JOINTS)
SIM_CONTACT_NAMES = [f"{finger}_fingertip_{entry[0]}" for finger in FINGERS for entry in graph.SIM_CONTACT_ENTRIES]
_N_ENTRIES = len(graph.SIM_CONTACT_ENTRIES)


# ------------------------------------------------------------------ truth
class TruthMessages:
    """Pre-allocated messages of one ground-truth sample, by topic."""

    def __init__(self):
        self.clock = Clock()
        self.joints = JointState()
        self.joints.name = SIM_JOINT_NAMES
        self.contacts = JointState()
        self.contacts.name = SIM_CONTACT_NAMES
        self.wrench = [WrenchStamped(), WrenchStamped()]
        for w, frame in zip(self.wrench, (graph.UPPER_FINGERTIP, graph.LOWER_FINGERTIP)):
            w.header.frame_id = frame
        self.pose = PoseStamped()
        self.twist = TwistStamped()
        self.accel = AccelStamped()
        for m in (self.pose, self.twist, self.accel):
            m.header.frame_id = graph.WORLD
        self.accel.accel.linear.x = NAN
        self.accel.accel.linear.y = NAN
        self.by_topic = {
            graph.CLOCK_TOPIC: self.clock,
            "/sim/joint_states": self.joints,
            "/sim/contacts": self.contacts,
            "/sim/fingertip/upper/wrench": self.wrench[UPPER],
            "/sim/fingertip/lower/wrench": self.wrench[LOWER],
            "/sim/pen/pose": self.pose,
            "/sim/pen/twist": self.twist,
            "/sim/pen/accel": self.accel,
        }

    def fill(self, t: PlantTruth) -> dict:
        """Copy ``t`` into the messages; returns ``{topic: message}``."""
        for m in (
            self.clock.clock,
            self.joints.header.stamp,
            self.contacts.header.stamp,
            self.wrench[0].header.stamp,
            self.wrench[1].header.stamp,
            self.pose.header.stamp,
            self.twist.header.stamp,
            self.accel.header.stamp,
        ):
            set_stamp(m, t.t_ns)
        j = self.joints
        j.position = [t.wrist_angle, t.finger_upper, t.finger_lower, t.pen_x, t.pen_y, t.pen_angle]
        j.velocity = [t.wrist_rate, t.finger_upper_rate, t.finger_lower_rate, t.pen_vx, t.pen_vy, t.pen_rate]
        j.effort = [t.wrist_torque, t.finger_upper_force, t.finger_lower_force, NAN, NAN, NAN]
        pos, vel, eff = [], [], []
        for c in t.contacts:
            pos += [
                c.angle,
                c.penetration,
                c.spring,
                c.position_on_pen,
                1.0 if c.active else 0.0,
                1.0 if c.sticking else 0.0,
            ]
            vel += [c.angle_rate, c.penetration_rate, c.slip_velocity, NAN, NAN, NAN]
            eff += [c.normal_force, NAN, c.tangential_force, NAN, NAN, NAN]
        self.contacts.position = pos
        self.contacts.velocity = vel
        self.contacts.effort = eff
        for w, c in zip(self.wrench, t.contacts):
            w.wrench.force.x = c.force_x
            w.wrench.force.y = c.force_y
        p = self.pose.pose
        p.position.x = t.pen_x
        p.position.y = t.pen_y
        p.orientation.z, p.orientation.w = wire.yaw_to_quaternion(t.pen_angle)
        tw = self.twist.twist
        tw.linear.x = t.pen_vx
        tw.linear.y = t.pen_vy
        tw.angular.z = t.pen_rate
        self.accel.accel.angular.z = t.pen_accel
        return self.by_topic


def truth_from_messages(joints, contacts, wrench_upper, wrench_lower, accel=None) -> PlantTruth:
    """PlantTruth of one sample from ``/sim/joint_states``, ``/sim/contacts``,
    the two ``/sim/fingertip/*/wrench`` and (optionally) ``/sim/pen/accel``.

    Without ``accel`` the pen's q̈ is NaN: the sensor node does not take it, no
    receptor senses the pen's acceleration.
    """
    p, v, e = joints.position, joints.velocity, joints.effort
    cp, cv, ce = contacts.position, contacts.velocity, contacts.effort
    out = []
    for i, w in enumerate((wrench_upper, wrench_lower)):
        b = i * _N_ENTRIES
        out.append(
            ContactTruth(
                active=bool(cp[b + 4] == 1.0),
                sticking=bool(cp[b + 5] == 1.0),
                normal_force=float(ce[b]),
                tangential_force=float(ce[b + 2]),
                penetration=float(cp[b + 1]),
                penetration_rate=float(cv[b + 1]),
                slip_velocity=float(cv[b + 2]),
                spring=float(cp[b + 2]),
                position_on_pen=float(cp[b + 3]),
                angle=float(cp[b]),
                angle_rate=float(cv[b]),
                force_x=float(w.wrench.force.x),
                force_y=float(w.wrench.force.y),
            )
        )
    return PlantTruth(
        t_ns=stamp_ns(joints),
        pen_x=float(p[3]),
        pen_y=float(p[4]),
        pen_angle=float(p[5]),
        pen_vx=float(v[3]),
        pen_vy=float(v[4]),
        pen_rate=float(v[5]),
        pen_accel=float(accel.accel.angular.z) if accel is not None else NAN,
        wrist_angle=float(p[0]),
        finger_upper=float(p[1]),
        finger_lower=float(p[2]),
        wrist_rate=float(v[0]),
        finger_upper_rate=float(v[1]),
        finger_lower_rate=float(v[2]),
        wrist_torque=float(e[0]),
        finger_upper_force=float(e[1]),
        finger_lower_force=float(e[2]),
        contacts=(out[0], out[1]),
    )


# ------------------------------------------------------------- diagnostics
def contact_state(c: ContactTruth) -> str:
    """``stick``, ``slip`` or ``apart`` (friction state of Fig 2.3)."""
    if not c.active:
        return "apart"
    return "stick" if c.sticking else "slip"


def grasp_state(t: PlantTruth, lost_reason: str | None) -> str:
    """``held`` (every touching fingertip sticks), ``slipping`` (one slides, or
    none touches yet the pen is not lost) or ``lost`` (docs/model.md, "Lost")."""
    if lost_reason is not None:
        return "lost"
    states = [contact_state(c) for c in t.contacts]
    if "slip" in states or states == ["apart", "apart"]:
        return "slipping"
    return "held"


_LEVEL = {"held": DiagnosticStatus.OK, "slipping": DiagnosticStatus.WARN, "lost": DiagnosticStatus.ERROR}


def grasp_diagnostics(t: PlantTruth, lost_reason: str | None, extra: dict | None = None) -> DiagnosticArray:
    """``/diagnostics`` message: the grasp state and each contact's stick/slip
    (and the ``extra`` values, written with ``repr``)."""
    msg = DiagnosticArray()
    set_stamp(msg.header.stamp, t.t_ns)
    state = grasp_state(t, lost_reason)
    values = [KeyValue(key="grasp", value=state)]
    for name, c in zip(FINGERS, t.contacts):
        values.append(KeyValue(key=f"{name}_contact", value=contact_state(c)))
        values.append(KeyValue(key=f"{name}_normal_force_N", value=repr(c.normal_force)))
    for key, value in (extra or {}).items():
        values.append(KeyValue(key=key, value=repr(value)))
    msg.status = [
        DiagnosticStatus(
            level=_LEVEL[state],
            name=graph.GRASP_STATUS,
            hardware_id="pen_hand",
            message=state if lost_reason is None else f"lost: {lost_reason}",
            values=values,
        )
    ]
    return msg


def run_diagnostics(t_ns: int, outcome: dict) -> DiagnosticArray:
    """``/diagnostics`` message of the run's end: ``outcome`` keys and values as text."""
    msg = DiagnosticArray()
    set_stamp(msg.header.stamp, t_ns)
    bad = outcome.get("fault") or outcome.get("pen_lost")
    text = (
        "fault: " + outcome["fault"]
        if outcome.get("fault")
        else f"lost at t = {outcome['t_lost']!r} s: {outcome['lost_reason']}"
        if outcome.get("pen_lost")
        else "finished"
    )
    msg.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.ERROR if bad else DiagnosticStatus.OK,
            name=graph.RUN_STATUS,
            hardware_id="pen_hand",
            message=text,
            values=[KeyValue(key=k, value=repr(v)) for k, v in outcome.items()],
        )
    ]
    return msg
