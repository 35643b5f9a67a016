"""A stand-in for ROS's ``launch`` and ``launch_ros`` (not installable here), and the argv launch_ros
gives a node: shared by ``tests/test_launch_file.py`` and ``tests/integration/test_nodes_by_hand.py``.

Each stand-in action just keeps its arguments; :func:`launch_file_nodes` runs the launch file's own
logic with them; :func:`launch_ros_argv` restates launch_ros's rules for a ``Node``'s command line;
:func:`parameters_seen` asks rcl which parameters a command line gives a node.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILE = REPO / "src" / "pen_hand" / "launch" / "pen_hand.launch.py"


class _Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name: str):
        self.name = name

    def perform(self, context) -> str:
        return context.launch_configurations[self.name]


def _stand_ins() -> dict[str, types.ModuleType]:
    launch = types.ModuleType("launch")
    launch.LaunchDescription = lambda entities: list(entities)  # type: ignore[attr-defined]
    actions = types.ModuleType("launch.actions")
    substitutions = types.ModuleType("launch.substitutions")
    launch_ros = types.ModuleType("launch_ros")
    ros_actions = types.ModuleType("launch_ros.actions")
    for name in ("DeclareLaunchArgument", "OpaqueFunction", "Shutdown"):
        setattr(actions, name, type(name, (_Action,), {}))
    substitutions.LaunchConfiguration = _LaunchConfiguration  # type: ignore[attr-defined]
    ros_actions.Node = type("Node", (_Action,), {})  # type: ignore[attr-defined]
    return {
        "launch": launch,
        "launch.actions": actions,
        "launch.substitutions": substitutions,
        "launch_ros": launch_ros,
        "launch_ros.actions": ros_actions,
    }


def launch_file_nodes(monkeypatch):
    """``run(**arguments)`` -> the Node actions the launch file creates (their keyword arguments), by node name."""
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("pen_hand_launch_under_test", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entities = module.generate_launch_description()

    def run(**arguments: str) -> dict:
        declared = {
            a.args[0]: a.kwargs["default_value"] for a in entities if type(a).__name__ == "DeclareLaunchArgument"
        }
        unknown = set(arguments) - set(declared)
        assert not unknown, f"not launch arguments: {unknown}"
        context = types.SimpleNamespace(launch_configurations={**declared, **arguments})
        (opaque,) = [a for a in entities if type(a).__name__ == "OpaqueFunction"]
        nodes = opaque.kwargs["function"](context)
        return {n.kwargs["name"]: n.kwargs for n in nodes}

    return run


def launch_ros_argv(node: dict, folder: Path) -> list[str]:
    """The ``--ros-args`` launch_ros (Jazzy, ``launch_ros/actions/node.py``) gives a ``Node(...)``.

    Its rules, restated (not its code): ``-r __node:=NAME``, then ``-r __ns:=NS`` when a namespace is
    given; then per entry of ``parameters`` in order, a file as ``--params-file FILE``, a dict written
    to a temporary ``launch_params_XXXX`` as ``{KEY: {ros__parameters: dict}}`` and passed the same way,
    where KEY is the node's full name when its name and namespace are both given, else ``/**``.
    """
    name, namespace = node["name"], node.get("namespace")
    argv = ["--ros-args", "-r", f"__node:={name}"]
    if namespace is not None:
        argv += ["-r", f"__ns:={namespace}"]
    key = ("/" + name if namespace == "/" else f"{namespace}/{name}") if namespace is not None else "/**"
    for i, entry in enumerate(node["parameters"]):
        if isinstance(entry, dict):
            path = folder / f"launch_params_{name}_{i}"
            path.write_text(yaml.dump({key: {"ros__parameters": entry}}, default_flow_style=False))
            entry = str(path)
        argv += ["--params-file", str(entry)]
    return argv


def parameters_seen(argv: list[str], monkeypatch, name: str = "launched") -> dict:
    """The parameters rcl gives a node named ``name`` in its code, started with ``argv`` (every override
    declared), in a private context with discovery off on a reserved domain: nothing of it is visible
    to other graphs."""
    import rclpy

    from pen_hand.ros.domain import reserve_domain_id

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    with reserve_domain_id() as domain:
        context = rclpy.Context()
        rclpy.init(args=["launched", *argv], context=context, domain_id=domain.domain)
        try:
            node = rclpy.create_node(
                name,
                context=context,
                automatically_declare_parameters_from_overrides=True,
                start_parameter_services=False,
                enable_rosout=False,
            )
            try:
                seen = {key: p.value for key, p in node._parameters.items()}
            finally:
                node.destroy_node()
        finally:
            rclpy.shutdown(context=context)
    return seen
