"""``ros2 launch pen_hand pen_hand.launch.py``: the node graph of ``pen-hand run``, for a full ROS 2 install.

Starts ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` and,
with ``record:=true``, the recorder ``pen_hand``: each its ``ros2 run``
executable (:data:`pen_common.ros.graph.EXECUTABLE`), the parameter file and
the run's parameters of :func:`pen_common.ros.graph.run_parameters`, the table
``pen-hand run`` passes too (:func:`pen_hand.ros.processes.node_command`), and
no remappings (:data:`pen_common.ros.graph.REMAPPINGS`).  So it starts the
graph ``pen-hand run`` starts; ``tests/test_launch_file.py`` checks that.

Arguments (``ros2 launch pen_hand pen_hand.launch.py --show-args``)::

    config:=FILE     the parameter file (default: pen-hand's, the installed config/pen_hand.yaml)
    realtime:=true   pace by the wall clock (default false: lockstep, deterministic)
    duration:=S      simulated seconds (default: pen_hand.duration of the file; 0: until stopped)
    controller:=K    pen_controller.kind, study or predictive (default: the file's; with realtime:=true
                     predictive, as pen-hand run --realtime)
    record:=true     start the recorder too, and make every node wait for it
    out:=DIR         the recorder's bag folder (must not exist; default pen_hand_bag_<time>)

The launch arguments win over the file: each node is given the root namespace, so launch_ros
writes the arguments' parameters under the node's own name (``/pen_controller:``) in the
temporary file it passes after the configuration; a node-specific value of the later file wins.
Without a namespace launch_ros writes them under ``/**``, which loses to the file's node-specific
section (``pen_controller: kind: study``): ``controller:=predictive`` was silently ignored.

The launch ends with the run: when the recorder has closed a complete bag
(``record:=true``), else when ``pen_sim`` exits after ``duration``.  What
``pen-hand run`` adds around the same graph: a run folder with
``summary.json``, the watchdog, a free ``ROS_DOMAIN_ID`` (here: yours) and
per-node timing logs.
"""

from __future__ import annotations

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from pen_common.core.params import DEFAULT_CONFIG, load_config
from pen_common.ros import graph

#: (name, default, description) of every launch argument
ARGUMENTS = (
    ("config", str(DEFAULT_CONFIG), "the parameter file every node reads"),
    ("realtime", "false", "true: pace by the wall clock; false: lockstep (deterministic)"),
    ("duration", "", "simulated seconds of the run (empty: pen_hand.duration of the file; 0: until stopped)"),
    (
        "controller",
        "",
        "pen_controller.kind: study or predictive (empty: the file's; with realtime:=true predictive)",
    ),
    ("record", "false", "true: start the recorder pen_hand too, and every node waits for it"),
    ("out", "", "the recorder's bag folder (must not exist; empty: pen_hand_bag_<time>)"),
)


def _flag(name: str, text: str) -> bool:
    if text.lower() not in ("true", "false"):
        raise ValueError(f"launch argument {name}:={text!r}: allowed: true or false")
    return text.lower() == "true"


def _nodes(context) -> list:
    """The graph's Node actions, from the launch arguments' values."""
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    config = value["config"]
    cfg = load_config(config)  # a bad file is refused before any node starts, as pen-hand run does
    realtime = _flag("realtime", value["realtime"])
    record = _flag("record", value["record"])
    duration = float(value["duration"]) if value["duration"] else float(cfg.get("pen_hand.duration"))
    if not duration >= 0.0:
        raise ValueError(f"launch argument duration:={value['duration']!r}: allowed: >= 0 [s]")
    kind = value["controller"] or (graph.REALTIME_CONTROLLER if realtime else "")
    # the run ends the launch: the recorder once its bag is complete, else the simulator
    last = graph.RECORDER if record else graph.SIM
    actions = []
    for node in (*graph.NODES, graph.RECORDER) if record else graph.NODES:
        package, executable = graph.EXECUTABLE[node]
        if node == graph.RECORDER:
            params = {"out": value["out"], "stop_at_end": True}
        else:
            params = graph.run_parameters(node, realtime=realtime, stop_after=duration, recorder=record)
        if node == graph.CONTROLLER and kind:
            params["kind"] = kind
        actions.append(
            Node(
                package=package,
                executable=executable,
                name=node,
                # a namespace makes the node's name fully specified: its parameters are keyed by it (module doc)
                namespace="/",
                parameters=[config, params],
                remappings=list(graph.REMAPPINGS[node]),
                output="screen",
                on_exit=[Shutdown(reason=f"{node} ended")] if node == last else None,
            )
        )
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc) for name, default, doc in ARGUMENTS]
        + [OpaqueFunction(function=_nodes)]
    )
