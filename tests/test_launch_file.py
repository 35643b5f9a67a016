"""``src/pen_hand/launch/pen_hand.launch.py`` starts the graph ``pen-hand run`` starts (issue 12).

ROS's ``launch`` and ``launch_ros`` are not installable here (no PyPI wheels), so
this test *imports and runs* the launch file with a tiny stand-in for exactly
those two modules, installed in ``sys.modules`` for this test only: each
stand-in action just keeps its arguments.  Running it (rather than reading it
with ``ast``) exercises the file's own logic, its argument handling and the
table it derives the nodes from; what the stand-in cannot check is launch's
own behaviour, which the file uses only in its documented, plain form
(``DeclareLaunchArgument``, ``LaunchConfiguration.perform``, ``OpaqueFunction``,
``Node(package, executable, name, parameters, remappings, on_exit)``,
``Shutdown``).  Its nodes, executables, parameters and remappings are then
compared with what the orchestrator starts (:func:`pen_hand.ros.processes.node_command`).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
from pathlib import Path

import pytest
import yaml
from launch_stand_in import launch_file_nodes, launch_ros_argv, parameters_seen

from pen_common.core.params import DEFAULT_CONFIG, load_config
from pen_common.ros import graph
from pen_hand.ros.processes import node_command

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILE = REPO / "src" / "pen_hand" / "launch" / "pen_hand.launch.py"


@pytest.fixture
def launch_nodes(monkeypatch):
    """``launch_nodes(**arguments)`` -> the Node actions the launch file creates, by node name."""
    return launch_file_nodes(monkeypatch)


def _orchestrator_parameters(node: str, config: str, realtime: bool, stop_after: float) -> dict:
    """The ``-p name:=value`` of the orchestrator's command line, as ROS reads them (YAML values)."""
    cmd = node_command(node, Path(config), realtime, stop_after)
    assert cmd[3:6] == ["--ros-args", "--params-file", config]
    rest = cmd[6:]
    assert rest[::2] == ["-p"] * (len(rest) // 2)
    pairs = dict(arg.split(":=", 1) for arg in rest[1::2])
    pairs.pop("timing_log")  # the orchestrator's per-run log files, not part of the graph
    # pen-hand run's domain is reserved, so pen_sim refuses a stranger there at start-up; by hand and in
    # the launch file the domain is the user's own, shared with the ros2 CLI: allowed (issue 11, item 3)
    assert pairs.pop("allow_foreign", "false") == "false" if node == graph.SIM else "allow_foreign" not in pairs
    return {k: yaml.safe_load(v) for k, v in pairs.items()}


def _console_scripts() -> dict[str, str]:
    return {ep.name: ep.value for ep in importlib.metadata.entry_points(group="console_scripts")}


def test_default_launch_starts_the_four_nodes_of_the_graph_from_their_executables(launch_nodes):
    nodes = launch_nodes()
    assert tuple(nodes) == graph.NODES  # no recorder unless asked
    scripts = _console_scripts()
    for name, node in nodes.items():
        assert (node["package"], node["executable"]) == graph.EXECUTABLE[name]
        # the executable is the console script of the module the orchestrator runs (installed by setup.py)
        assert scripts[node["executable"]] == f"{graph.MODULE[name]}:main", name
        assert node["remappings"] == list(graph.REMAPPINGS[name]) == []
        config, params = node["parameters"]
        assert config == str(DEFAULT_CONFIG)
        # as the orchestrator's, except that by hand nothing waits for a recorder
        want = _orchestrator_parameters(name, config, realtime=False, stop_after=load_config().get("pen_hand.duration"))
        want["wait_for_recorder"] = False
        assert params == want, name
    assert nodes[graph.SIM]["on_exit"][0].kwargs["reason"] == "pen_sim ended"  # the run's end ends the launch
    assert all(n["on_exit"] is None for name, n in nodes.items() if name != graph.SIM)


def test_recording_launch_equals_the_orchestrators_graph(launch_nodes, tmp_path):
    from pen_hand.cli.run import REALTIME_KIND

    config = str(tmp_path / "mine.yaml")
    (tmp_path / "mine.yaml").write_text((REPO / "config" / "pen_hand.yaml").read_text())
    nodes = launch_nodes(config=config, realtime="true", duration="3", record="true", out=str(tmp_path / "bag"))
    assert tuple(nodes) == (*graph.NODES, graph.RECORDER)
    for name in graph.NODES:
        config_file, params = nodes[name]["parameters"]
        assert config_file == config
        want = _orchestrator_parameters(name, config, realtime=True, stop_after=3.0)
        if name == graph.CONTROLLER:  # pen-hand run --realtime writes it into the run's config
            want["kind"] = REALTIME_KIND
        assert params == want, name
    recorder = nodes[graph.RECORDER]
    assert (
        (recorder["package"], recorder["executable"])
        == graph.EXECUTABLE[graph.RECORDER]
        == ("pen_hand", "pen_recorder")
    )
    assert _console_scripts()["pen_recorder"] == "pen_hand.ros.recorder:main"
    assert recorder["parameters"] == [config, {"out": str(tmp_path / "bag"), "stop_at_end": True}]
    # with a recorder, the launch ends when it has closed a complete bag
    assert recorder["on_exit"] is not None and nodes[graph.SIM]["on_exit"] is None


def test_controller_argument_and_bad_arguments(launch_nodes):
    assert launch_nodes(controller="study", realtime="true")[graph.CONTROLLER]["parameters"][1]["kind"] == "study"
    assert "kind" not in launch_nodes()[graph.CONTROLLER]["parameters"][1]
    assert launch_nodes(duration="0")[graph.SIM]["parameters"][1]["stop_after"] == 0.0
    with pytest.raises(ValueError, match="realtime"):
        launch_nodes(realtime="yes please")
    with pytest.raises(ValueError, match="duration"):
        launch_nodes(duration="-1")


def test_setup_installs_the_launch_file_and_the_recorder():
    setup = (REPO / "src" / "pen_hand" / "setup.py").read_text()
    assert '("share/" + package_name + "/launch", ["launch/pen_hand.launch.py"])' in setup
    assert '"pen_recorder = pen_hand.ros.recorder:main"' in setup


# --- what the nodes receive: the argv launch_ros gives them, read by rcl itself ---------------------------------


def test_launch_arguments_win_over_the_configs_node_sections(launch_nodes, tmp_path, monkeypatch):
    nodes = launch_nodes(controller="predictive", realtime="true", duration="7")
    controller = parameters_seen(launch_ros_argv(nodes[graph.CONTROLLER], tmp_path), monkeypatch)
    # the config's `pen_controller: kind: study` loses to the launch argument
    assert load_config().get("pen_controller.kind") == "study"
    assert controller["kind"] == "predictive"
    assert controller["clock_mode"] == "realtime"
    sim = parameters_seen(launch_ros_argv(nodes[graph.SIM], tmp_path), monkeypatch)
    assert sim["clock_mode"] == "realtime" and sim["stop_after"] == 7.0
    # realtime without controller:= launches the controller pen-hand run --realtime uses
    from pen_hand.cli.run import REALTIME_KIND

    plain = launch_nodes(realtime="true")[graph.CONTROLLER]
    assert parameters_seen(launch_ros_argv(plain, tmp_path), monkeypatch)["kind"] == REALTIME_KIND


def test_without_a_namespace_launch_ros_would_lose_the_arguments(launch_nodes, tmp_path, monkeypatch):
    """Why the launch file names the root namespace: under ``/**`` the config's node section wins."""
    node = dict(launch_nodes(controller="predictive")[graph.CONTROLLER])
    node.pop("namespace")
    argv = launch_ros_argv(node, tmp_path)
    assert yaml.safe_load(Path(argv[-1]).read_text()) == {"/**": {"ros__parameters": node["parameters"][1]}}
    assert parameters_seen(argv, monkeypatch)["kind"] == "study"
