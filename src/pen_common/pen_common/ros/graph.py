"""The node graph as data: nodes, topics, QoS, frames (no rclpy).

Why this file is over 300 lines: :data:`TOPICS`, the graph's one table, is 220 of them, one documented topic each.

One table, :data:`TOPICS`, says what every topic is: its message type, who
publishes it, who subscribes to it, its rate, QoS, frame and units.  The nodes
create their endpoints from it, the recorder records every topic in it, the
orchestrator waits until every endpoint in it is matched, and
docs/reference/topics.md is written from it (:func:`markdown_table`).  Beside it, the
nodes themselves: each node's module and ``ros2 run`` executable
(:data:`MODULE`, :data:`EXECUTABLE`), its remappings (:data:`REMAPPINGS`)
and the parameters a run sets on it (:func:`run_parameters`): what both
``pen-hand run`` and ``launch/pen_hand.launch.py`` start.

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

import dataclasses
from dataclasses import dataclass

SIM, SENSORS, ESTIMATOR, CONTROLLER, RECORDER = "pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand"
#: the four node processes of the graph, in start order; the recorder (``pen_hand``) is a process of its own beside them
NODES = (SIM, SENSORS, ESTIMATOR, CONTROLLER)
#: section of the parameter file each node reads (besides ``/**``)
SECTION = {
    SIM: "pen_sim",
    SENSORS: "pen_sensors",
    ESTIMATOR: "pen_estimator",
    CONTROLLER: "pen_controller",
    RECORDER: "pen_hand",
}
#: ``python -m`` module of each node process (and of the recorder's own executable)
MODULE = {
    SIM: "pen_sim_node.ros.sim_node",
    SENSORS: "pen_sim_node.ros.sensor_node",
    ESTIMATOR: "pen_estimator_node.ros.estimator_node",
    CONTROLLER: "pen_controller_node.ros.controller_node",
    RECORDER: "pen_hand.ros.recorder",
}
#: the node (process) name of each module of :data:`MODULE`: whom a ``python -m MODULE`` process runs
NODE_OF_MODULE = {module: node for node, module in MODULE.items()}
#: ``ros2 run`` package and executable of each node (console scripts of the packages' setup.py;
#: the orchestrator runs the same modules with ``python -m``, the launch file these executables)
EXECUTABLE = {
    SIM: ("pen_sim_node", "pen_sim"),
    SENSORS: ("pen_sim_node", "pen_sensors"),
    ESTIMATOR: ("pen_estimator_node", "pen_estimator"),
    CONTROLLER: ("pen_controller_node", "pen_controller"),
    RECORDER: ("pen_hand", "pen_recorder"),
}
#: ``pen_controller.kind`` of a real-time run when none is chosen (``pen-hand run --realtime``, the
#: launch file's ``realtime:=true``): the study's controller loses the pen within seconds under real timing
REALTIME_CONTROLLER = "predictive"
#: topic remappings of each node: none, every node uses the names of :data:`TOPICS` as they are
#: (a real hand's drivers are remapped onto them instead, docs/guide.md "Pointing `pen_controller` at a real hand")
REMAPPINGS: dict[str, tuple[tuple[str, str], ...]] = {node: () for node in (*NODES, RECORDER)}


def run_parameters(node: str, *, realtime: bool, stop_after: float, recorder: bool) -> dict[str, bool | float | str]:
    """The parameters a run sets on ``node`` beyond the parameter file: the one table of the run's options.

    ``pen-hand run`` (:func:`pen_hand.ros.processes.node_command`) and the launch file
    (``pen_hand/launch/pen_hand.launch.py``) both pass exactly these, so both start the same graph.

    Parameters
    ----------
    node : str
        One of :data:`NODES`.
    realtime : bool
        ``clock_mode`` of ``pen_sim`` and ``pen_controller``: pace by the wall clock instead of lockstep.
    stop_after : float
        ``pen_sim``: simulated seconds of the run (0: until stopped).
    recorder : bool
        ``wait_for_recorder`` of every node: wait for the recorder ``pen_hand`` before the first sample
        (the default, false, lets nodes started by hand run without one).

    Returns
    -------
    dict
        Parameter name -> value, in a fixed order.
    """
    out: dict[str, bool | float | str] = {}
    if node in (SIM, CONTROLLER):
        # the simulator paces the run; the controller takes its control tick from the same mode
        out["clock_mode"] = "realtime" if realtime else "lockstep"
    if node == SIM:
        out["stop_after"] = float(stop_after)
    if node in NODES:
        out["wait_for_recorder"] = bool(recorder)
    return out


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
#: the stamped twin of COMMAND_TOPIC (header.stamp = the tick the command answers); the simulator takes it
STAMPED_COMMAND_TOPIC = "/hand_effort_controller/commands_stamped"
#: the reference the controller used at each tick (q_r, q̇_r), stamped with the tick: live changes are on the wire
REFERENCE_TOPIC = "/pen/reference"
#: the joint name of the reference's JointState (the pen's yaw, as in /sim/joint_states)
REFERENCE_JOINT = "pen_yaw"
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
#: what a viewer needs (docs/guide.md, "Viewers"): the robot description, the frames, the scene's markers
DESCRIPTION_TOPIC = "/robot_description"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
MARKERS_TOPIC = "/sim/markers"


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
#: published once and kept for late joiners, as robot_state_publisher offers /robot_description and
#: /tf_static (RViz's RobotModel and tf2's static listener subscribe reliable, transient local)
LATCHED_QOS = Qos(durability="transient_local", depth=1)

#: every reader of the run (the nodes' inputs, the recorder) keeps this many times the topic's depth: a DDS
#: reader's history (keep_last) is shared by every writer of its topic, so a stranger's flood fills it for
#: everyone while the reader's thread is behind; the depth a reader keeps is its own (not part of QoS
#: matching), the writers keep theirs.  Three flooding processes pushed the recorder's (1 000) messages out
#: in 3 of 4 lockstep runs and, once in CI, the controller's; with 10 000 neither (tests/integration/test_graph_flood.py)
READER_DEPTH_FACTOR = 10


def reader_qos(q: Qos) -> Qos:
    """The QoS a reader of the run subscribes a topic with: the topic's, with :data:`READER_DEPTH_FACTOR`
    times its depth when it keeps the last messages (a latched topic keeps its depth: it is one message)."""
    if q.history != "keep_last" or q.durability != "volatile":
        return q
    return dataclasses.replace(q, depth=q.depth * READER_DEPTH_FACTOR)


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS 2 interface name, e.g. "sensor_msgs/msg/JointState"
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
    Topic(
        CLOCK_TOPIC,
        "rosgraph_msgs/msg/Clock",
        SIM,
        (RECORDER,),
        "100 Hz (one tick per sample)",
        "—",
        "sim time t_k = k T_s [s, ns]",
    ),
    Topic(
        "/sim/joint_states",
        "sensor_msgs/msg/JointState",
        SIM,
        _TRUTH_SUBS,
        "100 Hz",
        "—",
        "truth: wrist_joint θ [rad], upper/lower_finger_joint r, r' [m]; rates; effort = applied T [N m], "
        "F [N] (servo included); pen_x, pen_y [m], pen_yaw q [rad] and rates (effort NaN)",
    ),
    Topic(
        "/sim/contacts",
        "sensor_msgs/msg/JointState",
        SIM,
        _TRUTH_SUBS,
        "100 Hz",
        "—",
        "truth per fingertip (upper_, lower_): fingertip_contact (α [rad], α̇ [rad/s], F_n [N]), "
        "fingertip_normal (δ [m], δ̇ [m/s]), fingertip_friction (s_x [m], v_x [m/s], F_t [N]), "
        "fingertip_point (s [m]), fingertip_active, fingertip_sticking (1 or 0); see below",
    ),
    Topic(
        "/sim/fingertip/upper/wrench",
        "geometry_msgs/msg/WrenchStamped",
        SIM,
        _TRUTH_SUBS,
        "100 Hz",
        UPPER_FINGERTIP,
        "truth: force of the pen on the finger, hand-frame-2 axes [N]",
    ),
    Topic(
        "/sim/fingertip/lower/wrench",
        "geometry_msgs/msg/WrenchStamped",
        SIM,
        _TRUTH_SUBS,
        "100 Hz",
        LOWER_FINGERTIP,
        "truth: force of the pen on the finger, hand-frame-2 axes [N]",
    ),
    Topic(
        "/sim/pen/pose",
        "geometry_msgs/msg/PoseStamped",
        SIM,
        (RECORDER,),
        "100 Hz",
        WORLD,
        "truth: pen centre [m], yaw q as a quaternion",
    ),
    Topic(
        "/sim/pen/twist",
        "geometry_msgs/msg/TwistStamped",
        SIM,
        (RECORDER,),
        "100 Hz",
        WORLD,
        "truth: pen centre velocity [m/s], q̇ [rad/s]",
    ),
    Topic(
        "/sim/pen/accel",
        "geometry_msgs/msg/AccelStamped",
        SIM,
        (RECORDER,),
        "100 Hz",
        WORLD,
        "truth: angular.z = q̈ [rad/s^2] (linear: NaN, not computed)",
    ),
    Topic(
        DESCRIPTION_TOPIC,
        "std_msgs/msg/String",
        SIM,
        (RECORDER,),
        "once (latched)",
        "—",
        "URDF of the hand and the pen from the run's configuration (pen_common.core.urdf); "
        "share/pen_sim_node/urdf/pen_hand.urdf holds the default one",
        qos=LATCHED_QOS,
        per_sample=False,
    ),
    Topic(
        TF_STATIC_TOPIC,
        "tf2_msgs/msg/TFMessage",
        SIM,
        (RECORDER,),
        "once (latched)",
        "world → base_link, fingers → fingertips",
        "the description's fixed joints (identity)",
        qos=LATCHED_QOS,
        per_sample=False,
    ),
    Topic(
        TF_TOPIC,
        "tf2_msgs/msg/TFMessage",
        SIM,
        (RECORDER,),
        "100 Hz",
        "base_link → hand, hand → upper/lower_finger, world → pen",
        "truth: wrist θ (yaw), fingers +r and −r' along y2 [m], pen x, y [m] and q (yaw)",
    ),
    Topic(
        MARKERS_TOPIC,
        "visualization_msgs/msg/MarkerArray",
        SIM,
        (RECORDER,),
        "100 Hz",
        WORLD,
        "truth: pen (L × w), fingertips (radius d), finger bodies, wrist; contact forces as arrows "
        "(0.1 m/N, pointing at the contact; green stick, orange slip); a lost pen greyed out, 'pen lost'",
    ),
    Topic(
        DIAGNOSTICS_TOPIC,
        "diagnostic_msgs/msg/DiagnosticArray",
        SIM,
        (RECORDER,),
        "10 Hz + events",
        "—",
        "grasp state held / slipping / lost, stick / slip / apart per contact, the clock mode (a bag cut before the "
        "run's end is rebuilt as it was paced); end of the run; "
        "each node's 'NODE: graph' status at start-up",
        per_sample=False,
    ),
    Topic(
        "/joint_states",
        "sensor_msgs/msg/JointState",
        SENSORS,
        _PERCEIVED_SUBS,
        "100 Hz",
        "—",
        "perceived θ̂ [rad], r̂, r̂' [m] and rates; effort = applied T [N m], F, F' [N]",
    ),
    Topic(
        "/fingertip/upper/wrench",
        "geometry_msgs/msg/WrenchStamped",
        SENSORS,
        _PERCEIVED_SUBS,
        "100 Hz",
        UPPER_FINGERTIP,
        "perceived force of the pen on the finger, hand-frame-2 axes [N]; NaN when not felt",
    ),
    Topic(
        "/fingertip/lower/wrench",
        "geometry_msgs/msg/WrenchStamped",
        SENSORS,
        _PERCEIVED_SUBS,
        "100 Hz",
        LOWER_FINGERTIP,
        "perceived force of the pen on the finger, hand-frame-2 axes [N]; NaN when not felt",
    ),
    Topic(
        "/tactile/contacts",
        "sensor_msgs/msg/JointState",
        SENSORS,
        _PERCEIVED_SUBS,
        "100 Hz",
        "—",
        "upper/lower_fingertip_contact: position α̂ [rad], velocity α̂̇ [rad/s], effort F̂_n [N]; NaN when not felt",
    ),
    Topic(
        "/pen/pose_estimate",
        "geometry_msgs/msg/PoseStamped",
        ESTIMATOR,
        _ESTIMATE_SUBS,
        "100 Hz",
        WORLD,
        "p̂ [m], q̂ as a quaternion (eqs 4.1, 4.13-4.18)",
    ),
    Topic(
        "/pen/twist_estimate",
        "geometry_msgs/msg/TwistStamped",
        ESTIMATOR,
        _ESTIMATE_SUBS,
        "100 Hz",
        WORLD,
        "p̂̇ [m/s], q̂̇ [rad/s] (eq 4.2)",
    ),
    Topic(
        "/pen/estimate_status",
        "diagnostic_msgs/msg/DiagnosticArray",
        ESTIMATOR,
        _ESTIMATE_SUBS,
        "100 Hz",
        "—",
        "detected, position_reliable, q̂̈ [rad/s^2] (eq 4.3), ŝ, ŝ' [m] (eqs 4.7-4.12)",
    ),
    Topic(
        COMMAND_TOPIC,
        "std_msgs/msg/Float64MultiArray",
        CONTROLLER,
        (RECORDER,),
        "100 Hz",
        "—",
        "[T [N m], F_upper [N], F_lower [N]] in joint order wrist, upper, lower finger (eqs 5.3, 5.10); "
        "what ros2_control's JointGroupEffortController takes",
    ),
    Topic(
        STAMPED_COMMAND_TOPIC,
        "sensor_msgs/msg/JointState",
        CONTROLLER,
        (SIM, RECORDER),
        "100 Hz",
        "—",
        "the same efforts as effort [N m, N, N], joints wrist_joint, upper/lower_finger_joint; "
        "header.stamp = the control tick the command answers (its age is measured against it)",
    ),
    Topic(
        REFERENCE_TOPIC,
        "sensor_msgs/msg/JointState",
        CONTROLLER,
        (RECORDER,),
        "100 Hz (with each command)",
        "—",
        "joint pen_yaw: position q_r [rad], velocity q̇_r [rad/s] (§5.4) of the controller in use at the tick "
        "header.stamp (a live reference.* change included)",
    ),
)

TOPIC = {t.name: t for t in TOPICS}

#: the simulator's truth one perceived sample is made of (pen_sensors' inputs), in decoding order
TRUTH_INPUTS = ("/sim/joint_states", "/sim/contacts", "/sim/fingertip/upper/wrench", "/sim/fingertip/lower/wrench")
#: the perceived variables of one sample (section 3.3), in decoding order
PERCEPTION_INPUTS = ("/joint_states", "/fingertip/upper/wrench", "/fingertip/lower/wrench", "/tactile/contacts")
#: the estimator's outputs of one sample, in decoding order
ESTIMATE_INPUTS = ("/pen/pose_estimate", "/pen/twist_estimate", "/pen/estimate_status")
#: the keys of ``/pen/estimate_status``'s entry: two flags ("true" / "false"), then three numbers (repr)
ESTIMATE_STATUS_KEYS = ("detected", "position_reliable", "angular_acceleration", "s_upper", "s_lower")

#: ROS's own topics every node publishes; the recorder records them too (as ``ros2 bag record -a``)
INFRASTRUCTURE_TOPICS = (
    ("/rosout", "rcl_interfaces/msg/Log"),
    ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
)


def expected_publishers(topic: str) -> frozenset[str]:
    """Full names (``/pen_sim``) of the nodes whose messages on ``topic`` a consumer accepts: the
    topic's publisher; on ``/diagnostics`` any node of the run (each announces itself and reports its
    refusals there; the end of the run is taken from ``pen_sim``'s alone, :data:`RUN_STATUS`)."""
    if topic == DIAGNOSTICS_TOPIC:
        return frozenset("/" + n for n in (*NODES, RECORDER))
    return frozenset({"/" + TOPIC[topic].publisher})


def published_by(node: str) -> list[Topic]:
    """Topics ``node`` publishes."""
    return [t for t in TOPICS if t.publisher == node]


def subscribed_by(node: str) -> list[Topic]:
    """Topics ``node`` subscribes to."""
    return [t for t in TOPICS if node in t.subscribers]


def markdown_table() -> str:
    """The topic table of docs/reference/topics.md."""
    rows = [
        "| topic | type | rate | QoS | publisher | subscribers | frame | units / content |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in TOPICS:
        subs = ", ".join(t.subscribers)
        if t.name == CLOCK_TOPIC:
            subs += " + every node's use_sim_time clock"
        rows.append(
            f"| `{t.name}` | `{t.type.replace('/msg/', '/')}` | {t.rate} | {t.qos.describe()} | "
            f"{t.publisher} | {subs} | {t.frame} | {t.units} |"
        )
    return "\n".join(rows)
