"""The node graph as data: nodes, topics, QoS, frames (no rclpy).

One table, :data:`TOPICS`, says what every topic is: its message type, who
publishes it, who subscribes to it, its rate, QoS, frame and units.  The nodes
create their endpoints from it, the recorder records every topic in it, the
orchestrator waits until every endpoint in it is matched, and the README's
topic table is written from it (:func:`markdown_table`).

Naming follows what a ROS user expects: ground truth of the simulator under
``/sim/...`` (neither the estimator nor the controller subscribes to it), the
perceived variables where a real hand's drivers would publish them
(``/joint_states`` as ros2_control's joint_state_broadcaster does, one
``WrenchStamped`` per fingertip force/torque sensor), and the commands in the
shape ros2_control's ``effort_controllers/JointGroupEffortController`` accepts
(``std_msgs/Float64MultiArray`` on ``/<controller>/commands``, reliable).

Also here: :func:`node_config`, the validated :class:`~pen_common.core.params.Config`
of one node built from its declared ROS parameters with the same rules as
:func:`pen_common.core.params.load_config`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pen_common.core.params import SCHEMA, SHARED, Config, ConfigError, _check_value, _cross_checks, node_specs

SIM, SENSORS, ESTIMATOR, CONTROLLER, RECORDER = "pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand"
#: the four processes of the graph, in start order; the recorder (``pen_hand``) runs in the orchestrator
NODES = (SIM, SENSORS, ESTIMATOR, CONTROLLER)
#: section of the parameter file each node reads (besides ``/**``)
SECTION = {SIM: "pen_sim", SENSORS: "pen_sensors", ESTIMATOR: "pen_estimator",
           CONTROLLER: "pen_controller", RECORDER: "pen_hand"}
#: ``python -m`` module of each node process
MODULE = {SIM: "pen_sim_node.ros.sim_node", SENSORS: "pen_sim_node.ros.sensor_node",
          ESTIMATOR: "pen_estimator_node.ros.estimator_node", CONTROLLER: "pen_controller_node.ros.controller_node"}

WORLD = "world"
UPPER_FINGERTIP, LOWER_FINGERTIP = "upper_fingertip", "lower_fingertip"
#: virtual joints of /tactile/contacts: position α, velocity α̇, effort F_n of each contact
CONTACT_JOINTS = ("upper_fingertip_contact", "lower_fingertip_contact")
#: the pen's planar "joint" in /sim/joint_states (lossless truth of x, y and q)
PEN_JOINTS = ("pen_x", "pen_y", "pen_yaw")
#: entries of /sim/contacts per fingertip, in order, with what position / velocity / effort hold
SIM_CONTACT_ENTRIES = (
    ("contact", "α [rad]", "α̇ [rad/s]", "F_n [N]"),
    ("normal", "δ [m]", "δ̇ [m/s]", "NaN"),
    ("friction", "s_x [m]", "v_x [m/s]", "F_t [N]"),
    ("point", "s [m]", "NaN", "NaN"),
    ("active", "1 or 0", "NaN", "NaN"),
    ("sticking", "1 or 0", "NaN", "NaN"),
)

COMMAND_TOPIC = "/hand_effort_controller/commands"
DIAGNOSTICS_TOPIC = "/diagnostics"
CLOCK_TOPIC = "/clock"
#: /diagnostics rate: the grasp state is also in /sim/contacts every sample
DIAGNOSTICS_RATE_HZ = 10.0
#: status name of a node's "all my endpoints are matched" message on /diagnostics
READY_STATUS = "graph"
#: status name of the simulator's grasp state on /diagnostics
GRASP_STATUS = "pen_sim: grasp"
#: status name of the simulator's final word (finished / lost / fault)
RUN_STATUS = "pen_sim: run"


@dataclass(frozen=True)
class Qos:
    """A QoS profile as plain data (``node_shell.qos_profile`` makes the rclpy one).

    All data topics are RELIABLE, VOLATILE, KEEP_LAST: in lockstep no sample
    may be lost, and ``depth`` (10 s at 100 Hz) lets a slow subscriber such as
    the recorder, which does not gate the loop, fall behind without losing one.  ros2_control's effort
    controllers subscribe reliable (SystemDefaultsQoS); ``ros2 topic echo``
    matches reliable publishers with either reliability.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 1000

    def describe(self) -> str:
        return f"{self.reliability}, {self.durability}, {self.history} {self.depth}"


DATA_QOS = Qos()


@dataclass(frozen=True)
class Topic:
    name: str
    type: str               # ROS 2 interface name, e.g. "sensor_msgs/msg/JointState"
    publisher: str
    subscribers: tuple
    rate: str
    frame: str
    units: str
    qos: Qos = DATA_QOS
    per_sample: bool = True  # one message per sensor period (lockstep: exactly one per sample)


_TRUTH_SUBS = (SENSORS, RECORDER)
_PERCEIVED_SUBS = (ESTIMATOR, CONTROLLER, RECORDER)
_ESTIMATE_SUBS = (CONTROLLER, RECORDER)

TOPICS: tuple[Topic, ...] = (
    Topic(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", SIM, (RECORDER,), "100 Hz (one tick per sample)", "—",
          "sim time t_k = k T_s [s, ns]"),
    Topic("/sim/joint_states", "sensor_msgs/msg/JointState", SIM, _TRUTH_SUBS, "100 Hz", "—",
          "truth: wrist_joint θ [rad], upper/lower_finger_joint r, r' [m]; rates; effort = applied T [N m], "
          "F [N] (servo included); pen_x, pen_y [m], pen_yaw q [rad] and rates (effort NaN)"),
    Topic("/sim/contacts", "sensor_msgs/msg/JointState", SIM, _TRUTH_SUBS, "100 Hz", "—",
          "truth per fingertip (upper_, lower_): fingertip_contact (α [rad], α̇ [rad/s], F_n [N]), "
          "fingertip_normal (δ [m], δ̇ [m/s]), fingertip_friction (s_x [m], v_x [m/s], F_t [N]), "
          "fingertip_point (s [m]), fingertip_active, fingertip_sticking (1 or 0); see below"),
    Topic("/sim/fingertip/upper/wrench", "geometry_msgs/msg/WrenchStamped", SIM, _TRUTH_SUBS, "100 Hz",
          UPPER_FINGERTIP, "truth: force of the pen on the finger, hand-frame-2 axes [N]"),
    Topic("/sim/fingertip/lower/wrench", "geometry_msgs/msg/WrenchStamped", SIM, _TRUTH_SUBS, "100 Hz",
          LOWER_FINGERTIP, "truth: force of the pen on the finger, hand-frame-2 axes [N]"),
    Topic("/sim/pen/pose", "geometry_msgs/msg/PoseStamped", SIM, (RECORDER,), "100 Hz", WORLD,
          "truth: pen centre [m], yaw q as a quaternion"),
    Topic("/sim/pen/twist", "geometry_msgs/msg/TwistStamped", SIM, (RECORDER,), "100 Hz", WORLD,
          "truth: pen centre velocity [m/s], q̇ [rad/s]"),
    Topic("/sim/pen/accel", "geometry_msgs/msg/AccelStamped", SIM, (RECORDER,), "100 Hz", WORLD,
          "truth: angular.z = q̈ [rad/s^2] (linear: NaN, not computed)"),
    Topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", SIM, (RECORDER,), "10 Hz + events", "—",
          "grasp state held / slipping / lost, stick / slip / apart per contact; end of the run; "
          "each node's 'NODE: graph' status at start-up",
          per_sample=False),
    Topic("/joint_states", "sensor_msgs/msg/JointState", SENSORS, _PERCEIVED_SUBS, "100 Hz", "—",
          "perceived θ̂ [rad], r̂, r̂' [m] and rates; effort = applied T [N m], F, F' [N]"),
    Topic("/fingertip/upper/wrench", "geometry_msgs/msg/WrenchStamped", SENSORS, _PERCEIVED_SUBS, "100 Hz",
          UPPER_FINGERTIP, "perceived force of the pen on the finger, hand-frame-2 axes [N]; NaN when not felt"),
    Topic("/fingertip/lower/wrench", "geometry_msgs/msg/WrenchStamped", SENSORS, _PERCEIVED_SUBS, "100 Hz",
          LOWER_FINGERTIP, "perceived force of the pen on the finger, hand-frame-2 axes [N]; NaN when not felt"),
    Topic("/tactile/contacts", "sensor_msgs/msg/JointState", SENSORS, _PERCEIVED_SUBS, "100 Hz", "—",
          "upper/lower_fingertip_contact: position α̂ [rad], velocity α̂̇ [rad/s], effort F̂_n [N]; NaN when not felt"),
    Topic("/pen/pose_estimate", "geometry_msgs/msg/PoseStamped", ESTIMATOR, _ESTIMATE_SUBS, "100 Hz", WORLD,
          "p̂ [m], q̂ as a quaternion (eqs 4.1, 4.13-4.18)"),
    Topic("/pen/twist_estimate", "geometry_msgs/msg/TwistStamped", ESTIMATOR, _ESTIMATE_SUBS, "100 Hz", WORLD,
          "p̂̇ [m/s], q̂̇ [rad/s] (eq 4.2)"),
    Topic("/pen/estimate_status", "diagnostic_msgs/msg/DiagnosticArray", ESTIMATOR, _ESTIMATE_SUBS, "100 Hz",
          "—", "detected, position_reliable, q̂̈ [rad/s^2] (eq 4.3), ŝ, ŝ' [m] (eqs 4.7-4.12)"),
    Topic(COMMAND_TOPIC, "std_msgs/msg/Float64MultiArray", CONTROLLER, (SIM, RECORDER), "100 Hz", "—",
          "[T [N m], F_upper [N], F_lower [N]] in joint order wrist, upper, lower finger (eqs 5.3, 5.10)"),
)

TOPIC = {t.name: t for t in TOPICS}

#: ROS's own topics every node publishes; the recorder records them too (as ``ros2 bag record -a``)
INFRASTRUCTURE_TOPICS = (("/rosout", "rcl_interfaces/msg/Log"),
                         ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"))


def published_by(node: str) -> list[Topic]:
    return [t for t in TOPICS if t.publisher == node]


def subscribed_by(node: str) -> list[Topic]:
    return [t for t in TOPICS if node in t.subscribers]


def markdown_table() -> str:
    """The README's topic table."""
    rows = ["| topic | type | rate | QoS | publisher | subscribers | frame | units / content |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for t in TOPICS:
        subs = ", ".join(t.subscribers)
        if t.name == CLOCK_TOPIC:
            subs += " + every node's use_sim_time clock"
        rows.append(f"| `{t.name}` | `{t.type.replace('/msg/', '/')}` | {t.rate} | {t.qos.describe()} | "
                    f"{t.publisher} | {subs} | {t.frame} | {t.units} |")
    return "\n".join(rows)


def stamp_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(sec) * 1_000_000_000 + int(nanosec)


def split_ns(t_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of integer nanoseconds (t_ns >= 0)."""
    return divmod(int(t_ns), 1_000_000_000)


def node_config(node: str, values: Mapping[str, Any], source: str = "ROS parameters") -> Config:
    """The validated Config of one node from its parameter values.

    Parameters
    ----------
    node : str
        ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` or ``pen_hand``.
    values : mapping
        Every parameter of :func:`pen_common.core.params.node_specs` (shared ones
        included) under its dotted ROS name.

    Raises
    ------
    ConfigError
        As :func:`pen_common.core.params.validate`: naming the parameter, its value
        and what is allowed.
    """
    section = SECTION[node]
    sections: dict[str, dict[str, Any]] = {SHARED: {}, section: {}}
    for key, spec in node_specs(section).items():
        where = SHARED if key in SCHEMA[SHARED] else section
        if key not in values:
            raise ConfigError(f"{source}: missing parameter '{key}'; allowed: {spec.allowed()}")
        sections[where][key] = _check_value(where, key, values[key], spec)
    cfg = Config(sections, source=source)
    _cross_checks(cfg)
    return cfg


class StampSync:
    """Collects one message per input topic for the same stamp (no rclpy).

    A node whose step needs several topics of one sample (the sensor node
    four, the controller seven) calls :meth:`add` from each subscription's
    callback; it returns the complete tuple once the last one of that stamp
    arrives.  Stamps older than a completed one are dropped (in real-time mode
    a late partial sample is superseded; in lockstep none is ever partial).
    """

    def __init__(self, n_inputs: int, keep: int = 8):
        self.n = n_inputs
        self.keep = keep
        self.pending: dict[int, list] = {}
        self.last_done = -1
        self.dropped = 0

    def add(self, slot: int, t_ns: int, msg):
        if t_ns <= self.last_done:
            self.dropped += 1
            return None
        row = self.pending.get(t_ns)
        if row is None:
            row = self.pending[t_ns] = [None] * (self.n + 1)
            row[self.n] = 0
            if len(self.pending) > self.keep:
                oldest = min(self.pending)
                del self.pending[oldest]
                self.dropped += 1
        if row[slot] is None:
            row[self.n] += 1
        row[slot] = msg
        if row[self.n] < self.n:
            return None
        del self.pending[t_ns]
        for old in [s for s in self.pending if s < t_ns]:
            del self.pending[old]
            self.dropped += 1
        self.last_done = t_ns
        return row[: self.n]
