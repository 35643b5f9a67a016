"""The robot description: the URDF of the hand and the pen, from the one parameter file (issue 14).

It parses (xml.etree), its hand joints are /joint_states' names with r'
along -y2, its numbers are the configuration's, the copy in the share
directory is the one of the default configuration, and its links are the
frames /tf and /tf_static define.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from pen_common.core import urdf, viewer
from pen_common.core.params import load_config
from pen_common.core.records import JOINT_NAMES
from pen_common.ros import graph

SHARED = Path(__file__).resolve().parents[1] / "src" / "pen_sim_node" / "urdf" / "pen_hand.urdf"


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def robot(cfg) -> ET.Element:
    return ET.fromstring(urdf.robot_description(cfg))


def _link(robot: ET.Element, name: str) -> ET.Element:
    found = [e for e in robot.iter("link") if e.get("name") == name]
    assert len(found) == 1, name
    return found[0]


def test_the_share_directory_copy_is_the_default_configurations():
    assert SHARED.read_text() == urdf.robot_description(load_config()), (
        "regenerate: .venv/bin/python -m pen_common.core.urdf > src/pen_sim_node/urdf/pen_hand.urdf"
    )
    assert ET.parse(SHARED).getroot().get("name") == urdf.ROBOT_NAME


def test_hand_joints_are_the_joint_states_names_in_order(robot):
    moving = [j.get("name") for j in robot.iter("joint") if j.get("type") != "fixed"]
    hand = [n for n in moving if n != urdf.PEN_JOINT]
    assert tuple(hand) == JOINT_NAMES
    kinds = {j.get("name"): j.get("type") for j in robot.iter("joint")}
    assert kinds == {j.name: j.kind for j in urdf.joints()}
    assert kinds["wrist_joint"] == "continuous" and kinds[urdf.PEN_JOINT] == "planar"
    assert kinds["upper_finger_joint"] == kinds["lower_finger_joint"] == "prismatic"


def test_r_prime_is_measured_along_minus_y2(robot):
    axes = {j.get("name"): j.find("axis").get("xyz") for j in robot.iter("joint") if j.find("axis") is not None}
    assert [float(v) for v in axes["upper_finger_joint"].split()] == [0.0, 1.0, 0.0]
    assert [float(v) for v in axes["lower_finger_joint"].split()] == [0.0, -1.0, 0.0]
    assert [float(v) for v in axes["wrist_joint"].split()] == [0.0, 0.0, 1.0]
    assert [float(v) for v in axes[urdf.PEN_JOINT].split()] == [0.0, 0.0, 1.0]  # the plane's normal


def test_the_links_form_one_tree_rooted_at_world_that_is_the_frames_of_tf(robot):
    links = {e.get("name") for e in robot.iter("link")}
    parent = {}
    for j in robot.iter("joint"):
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        assert p in links and c in links and c not in parent, j.get("name")
        parent[c] = p
    assert links - set(parent) == {urdf.WORLD}
    for link in links:  # every link reaches world
        seen = set()
        while link != urdf.WORLD:
            assert link not in seen
            seen.add(link)
            link = parent[link]
    assert links == viewer.frames() == set(urdf.links())
    assert {graph.WORLD, graph.UPPER_FINGERTIP, graph.LOWER_FINGERTIP} <= links


def test_dimensions_and_inertias_are_the_configurations(robot, cfg):
    pen = _link(robot, urdf.PEN)
    rod = pen.find("visual/geometry/cylinder")
    assert float(rod.get("length")) == cfg.get("pen.length")
    assert 2 * float(rod.get("radius")) == cfg.get("pen.width")
    assert float(pen.find("inertial/mass").get("value")) == cfg.get("pen.mass")
    assert float(pen.find("inertial/inertia").get("izz")) == cfg.get("pen.inertia")
    for finger, tip in zip(urdf.FINGER_LINKS, urdf.FINGERTIP_LINKS):
        link = _link(robot, finger)
        assert float(link.find("inertial/mass").get("value")) == cfg.get("finger.mass")
        assert float(link.find("inertial/inertia").get("izz")) == cfg.get("finger.inertia")
        sphere = _link(robot, tip).find("visual/geometry/sphere")
        assert float(sphere.get("radius")) == cfg.get("finger.tip_radius")
    hand = _link(robot, urdf.HAND)
    assert float(hand.find("inertial/inertia").get("izz")) == cfg.get("base.inertia")
    efforts = {
        j.get("name"): float(j.find("limit").get("effort")) for j in robot.iter("joint") if j.find("limit") is not None
    }
    assert efforts == {
        "wrist_joint": cfg.get("hand.effort_limit.wrist"),
        "upper_finger_joint": cfg.get("hand.effort_limit.finger"),
        "lower_finger_joint": cfg.get("hand.effort_limit.finger"),
    }


def test_another_configuration_gives_its_own_numbers():
    other = load_config(overrides=["pen.length=0.15", "finger.tip_radius=0.01"])
    robot = ET.fromstring(urdf.robot_description(other))
    assert float(_link(robot, urdf.PEN).find("visual/geometry/cylinder").get("length")) == 0.15
    assert float(_link(robot, "upper_fingertip").find("visual/geometry/sphere").get("radius")) == 0.01
