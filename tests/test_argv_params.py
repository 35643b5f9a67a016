"""``pen_common.core.argv_params``: a choice read off a node's command line before rcl starts, and
what ``pen_controller`` loads with it.

Each case states what rcl itself gives the node (:func:`launch_stand_in.parameters_seen`, asked every
time) and what the reader answers: the same name, or None ("don't know"); the cases where a naive
reading would differ from rcl's are here too.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from launch_stand_in import launch_file_nodes, launch_ros_argv, parameters_seen

from pen_common.core.argv_params import choice_from_argv
from pen_common.ros import graph
from pen_controller_node.ros.controller_node import kernels_for
from pen_hand.ros.processes import node_command

CONTROLLER = graph.CONTROLLER
#: the repository's parameter file (not $PEN_HAND_CONFIG's), whose pen_controller section says kind: study
CONFIG = Path(__file__).resolve().parents[1] / "config" / "pen_hand.yaml"


def _file(folder: Path, name: str, content: dict | str) -> str:
    path = folder / name
    path.write_text(content if isinstance(content, str) else yaml.safe_dump(content, sort_keys=False))
    return str(path)


def _section(kind: str, key: str = CONTROLLER) -> dict:
    return {key: {"ros__parameters": {"kind": kind}}}


def _cases(tmp_path: Path, monkeypatch) -> list[tuple[str, list[str], str, str, object, object]]:
    """(case, argv, node name in the code, parameter, what rcl gives, the reader's answer)."""
    own = _file(tmp_path, "own.yaml", _section("predictive"))
    wild = _file(tmp_path, "wild.yaml", _section("study", "/**"))
    label = {"reference": {"label": "nested"}}
    nested = _file(tmp_path, "nested.yaml", {"/**": {"ros__parameters": label}})
    flat = _file(tmp_path, "flat.yaml", {"/" + CONTROLLER: {"ros__parameters": {"reference.label": "flat"}}})
    both = _file(tmp_path, "both.yaml", {"/" + CONTROLLER: {"ros__parameters": {"reference.label": "flat", **label}}})
    pattern = _file(tmp_path, "pattern.yaml", _section("study", "/*"))
    deep = _file(tmp_path, "deep.yaml", {"/**": _section("predictive")})
    twice = _file(
        tmp_path,
        "twice.yaml",
        f"{CONTROLLER}:\n  ros__parameters:\n    kind: predictive\n{CONTROLLER}:\n  ros__parameters:\n    other: 1\n",
    )
    names = _file(tmp_path, "names.yaml", {**_section("predictive", "a"), **_section("study", "b")})
    names_own = _file(tmp_path, "names_own.yaml", {**_section("study", "b"), **_section("predictive")})
    run = [str(a) for a in node_command(CONTROLLER, CONFIG, False, 5.0)]
    launch = launch_file_nodes(monkeypatch)
    plain, chosen = tmp_path / "plain", tmp_path / "chosen"  # each launch its own launch_params_* files
    plain.mkdir()
    chosen.mkdir()
    c, ros = CONTROLLER, "--ros-args"
    return [
        ("the orchestrator's command line", run, c, "kind", "study", "study"),
        # a -p is a /** entry; the config lists /** before pen_controller, whose section wins
        ("-p against the file's own section", [*run, "-p", "kind:=predictive"], c, "kind", "study", None),
        ("-p agreeing", [*run, "-p", "kind:=study"], c, "kind", "study", "study"),
        ("-p alone", [ros, "-p", "kind:=predictive"], c, "kind", "predictive", "predictive"),
        ("-p read as a bool", [ros, "-p", "kind:=y"], c, "kind", True, None),
        ("the node's own section", [ros, "--params-file", own], c, "kind", "predictive", "predictive"),
        ("/** alone", [ros, "--params-file", wild], c, "kind", "study", "study"),
        ("renamed: /** only", [ros, "-r", "__node:=other", "--params-file", own, "--params-file", wild], c, "kind",
         "study", "study"),
        ("own section, then /**", [ros, "--params-file", own, "--params-file", wild], c, "kind", "study", None),
        ("nested name", [ros, "--params-file", nested], c, "reference.label", "nested", "nested"),
        ("flat dotted name", [ros, "--params-file", flat], c, "reference.label", "flat", "flat"),
        ("flat and nested spellings", [ros, "--params-file", both], c, "reference.label", "nested", None),
        ("a pattern not resolved here", [ros, "--params-file", pattern], c, "kind", "study", None),
        ("a namespace the section lacks", [ros, "-r", "__ns:=/arm", "--params-file", own], c, "kind", None, None),
        ("a node key nested under /**", [ros, "-p", "kind:=study", "--params-file", deep], c, "kind", "predictive",
         None),
        ("a node key twice", [ros, "--params-file", wild, "--params-file", twice], c, "kind", "predictive", None),
        ("rcl takes the first __node", [ros, "-r", "__node:=a", "-r", "__node:=b", "--params-file", names], c, "kind",
         "predictive", "predictive"),
        # rcl still reads it as a remap (deprecated): the node is b
        ("a __node:= outside --ros-args", ["__node:=b", ros, "--params-file", names_own], c, "kind", "study", None),
        ("a node-prefixed override", [*run, "-p", f"{c}:kind:=predictive"], c, "kind", "predictive", None),
        ("nothing sets it", [ros, "--params-file", nested], c, "kind", None, None),
        ("-p after --: not ROS's", [ros, "--params-file", wild, "--", "-p", "kind:=predictive"], c, "kind", "study",
         None),  # its "kind:=predictive", a deprecated remap to rcl: no answer
        ("after --", [ros, "--params-file", wild, "--", "--verbose"], c, "kind", "study", "study"),
        ("the default launch", launch_ros_argv(launch()[c], plain), "launched", "kind", "study", "study"),
        ("the launch's controller:=", launch_ros_argv(launch(controller="predictive")[c], chosen), "launched", "kind",
         "predictive", None),
    ]  # fmt: skip


def test_every_answer_is_rcl_s_and_the_common_command_lines_are_answered(tmp_path, monkeypatch):
    for case, argv, name, parameter, rcl, expected in _cases(tmp_path, monkeypatch):
        assert parameters_seen(argv, monkeypatch, name=name).get(parameter) == rcl, case
        answer = choice_from_argv(["pen_controller", *argv], CONTROLLER, parameter)
        assert answer == expected, case
        assert answer is None or answer == rcl, case


def test_a_missing_or_broken_file_or_flag_is_no_answer(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("pen_controller: [unclosed\n")
    for path in (bad, tmp_path / "missing.yaml"):
        assert choice_from_argv(["--ros-args", "--params-file", str(path)], CONTROLLER, "kind") is None
    assert choice_from_argv(["--ros-args", "-p"], CONTROLLER, "kind") is None
    assert choice_from_argv(["--ros-args", "-p", "kind:=study", "--params-file"], CONTROLLER, "kind") is None


@pytest.mark.parametrize(
    ("extra", "loads"),
    [([], False), (["-p", "kind:=predictive"], True), (["-p", f"{CONTROLLER}:kind:=study"], True)],
)
def test_the_controller_loads_the_forward_model_unless_surely_not_predictive(extra, loads):
    """The study's controller (the default) starts without numba; a doubt loads the kernel."""
    argv = [str(a) for a in node_command(CONTROLLER, CONFIG, False, 5.0)] + extra
    kernels = kernels_for(argv)
    assert bool(kernels) is loads
    if loads:
        from pen_controller_node.core import forward_model

        assert kernels == (forward_model.warm_up,)
