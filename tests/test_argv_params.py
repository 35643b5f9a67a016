"""``pen_common.ros.argv_params``: a parameter read off a node's command line before rcl starts, and
what ``pen_controller`` loads with it.

Every answer is checked against rcl's own resolution of the same command line
(:func:`launch_stand_in.parameters_seen`): the reader may say "don't know" (None), never a value rcl
would not give the node.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from launch_stand_in import launch_file_nodes, launch_ros_argv, parameters_seen

from pen_common.core.params import DEFAULT_CONFIG
from pen_common.ros import graph
from pen_common.ros.argv_params import parameter_from_argv
from pen_controller_node.ros.controller_node import kernels_for
from pen_hand.ros.processes import node_command

CONTROLLER = graph.CONTROLLER


def _file(folder: Path, name: str, content: dict) -> str:
    path = folder / name
    path.write_text(yaml.safe_dump(content))
    return str(path)


def _cases(tmp_path: Path, monkeypatch) -> list[tuple[str, list[str], str, str, object]]:
    """(case, argv, node name in the code, parameter, the reader's answer expected)."""
    own = _file(tmp_path, "own.yaml", {CONTROLLER: {"ros__parameters": {"kind": "predictive"}}})
    wild = _file(tmp_path, "wild.yaml", {"/**": {"ros__parameters": {"kind": "study"}}})
    nested = _file(tmp_path, "nested.yaml", {"/**": {"ros__parameters": {"reference": {"frequency": 12.5}}}})
    flat = _file(tmp_path, "flat.yaml", {"/" + CONTROLLER: {"ros__parameters": {"reference.frequency": 3.0}}})
    pattern = _file(tmp_path, "pattern.yaml", {"/*/" + CONTROLLER: {"ros__parameters": {"kind": "study"}}})
    run = [str(a) for a in node_command(CONTROLLER, DEFAULT_CONFIG, False, 5.0)]
    launch = launch_file_nodes(monkeypatch)
    plain, chosen = tmp_path / "plain", tmp_path / "chosen"  # each launch its own launch_params_* files
    plain.mkdir()
    chosen.mkdir()
    return [
        ("the orchestrator's command line", run, CONTROLLER, "kind", "study"),
        # rcl: a -p is a /** entry, and the node's own section of the file wins over it
        ("-p against the file's own section", [*run, "-p", "kind:=predictive"], CONTROLLER, "kind", None),
        ("-p agreeing", [*run, "-p", "kind:=study"], CONTROLLER, "kind", "study"),
        ("-p alone", ["--ros-args", "-p", "kind:=predictive"], CONTROLLER, "kind", "predictive"),
        ("the node's own section", ["--ros-args", "--params-file", own], CONTROLLER, "kind", "predictive"),
        ("/** alone", ["--ros-args", "--params-file", wild], CONTROLLER, "kind", "study"),
        (
            "a renamed node sees /** only",
            ["--ros-args", "-r", "__node:=other", "--params-file", own, "--params-file", wild],
            CONTROLLER,
            "kind",
            "study",
        ),
        (
            "its own section and /** disagree",
            ["--ros-args", "--params-file", own, "--params-file", wild],
            CONTROLLER,
            "kind",
            None,
        ),
        ("nested", ["--ros-args", "--params-file", nested], CONTROLLER, "reference.frequency", 12.5),
        ("flat dotted", ["--ros-args", "--params-file", flat], CONTROLLER, "reference.frequency", 3.0),
        ("a pattern it does not resolve", ["--ros-args", "--params-file", pattern], CONTROLLER, "kind", None),
        (
            "a namespace the section's name lacks",
            ["--ros-args", "-r", "__ns:=/arm", "--params-file", own],
            CONTROLLER,
            "kind",
            None,
        ),
        ("a node-prefixed override", [*run, "-p", f"{CONTROLLER}:kind:=predictive"], CONTROLLER, "kind", None),
        ("nothing sets it", ["--ros-args", "--params-file", nested], CONTROLLER, "kind", None),
        (
            "after --, not ROS's",
            ["--ros-args", "--params-file", wild, "--", "-p", "kind:=predictive"],
            CONTROLLER,
            "kind",
            "study",
        ),
        ("the default launch", launch_ros_argv(launch()[CONTROLLER], plain), "launched", "kind", "study"),
        (
            "the launch's controller:=",
            launch_ros_argv(launch(controller="predictive")[CONTROLLER], chosen),
            "launched",
            "kind",
            None,
        ),
    ]


def test_every_answer_is_rcl_s_and_the_common_command_lines_are_answered(tmp_path, monkeypatch):
    for case, argv, name, parameter, expected in _cases(tmp_path, monkeypatch):
        answer = parameter_from_argv(["pen_controller", *argv], CONTROLLER, parameter)
        assert answer == expected, case
        if answer is not None:
            assert parameters_seen(argv, monkeypatch, name=name)[parameter] == answer, case


def test_a_missing_or_broken_file_is_no_answer(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("pen_controller: [unclosed\n")
    for path in (bad, tmp_path / "missing.yaml"):
        assert parameter_from_argv(["--ros-args", "--params-file", str(path)], CONTROLLER, "kind") is None
    assert parameter_from_argv(["--ros-args", "-p"], CONTROLLER, "kind") is None


@pytest.mark.parametrize(
    ("extra", "loads"),
    [([], False), (["-p", "kind:=predictive"], True), (["-p", f"{CONTROLLER}:kind:=study"], True)],
)
def test_the_controller_loads_the_forward_model_unless_surely_not_predictive(extra, loads):
    """The study's controller (the default) starts without numba; a doubt loads the kernel."""
    argv = [str(a) for a in node_command(CONTROLLER, DEFAULT_CONFIG, False, 5.0)] + extra
    kernels = kernels_for(argv)
    assert bool(kernels) is loads
    if loads:
        from pen_controller_node.core import forward_model

        assert kernels == (forward_model.warm_up,)
