"""A run's bag can be opened in a viewer and watched (issue 14): over the session's real lockstep run.

The bag holds the robot description, the frames and the markers; it decodes
with its own schemas alone (no type store from outside); every frame named in
any header is defined by /tf or /tf_static and reaches ``world``; the
description's joints are /joint_states' names; and the log time is sim time.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import pytest

from pen_common.core import urdf
from pen_common.ros import graph
from pen_hand.ros.domain import HEARTBEAT_PERIOD_S

# slow: it reads the shared lockstep graph run (about 11 s to start when this module is the first to need it)
pytestmark = [pytest.mark.integration, pytest.mark.slow]

VIEWER_TOPICS = (graph.DESCRIPTION_TOPIC, graph.TF_STATIC_TOPIC, graph.TF_TOPIC, graph.MARKERS_TOPIC)


@pytest.fixture(scope="module")
def decoded(lockstep):
    """(topic, log time, message) of every message of the bag, decoded with the bag's own schemas only."""
    from rosbags.highlevel import AnyReader

    assert lockstep["code"] == 0, lockstep["run"].output
    with AnyReader([lockstep["out"] / "bag"]) as reader:  # no default_typestore: the bag's definitions or nothing
        assert all(c.msgdef and c.msgdef.data for c in reader.connections)
        return [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def _headers(msg):
    """Every std_msgs/Header in a decoded message, at any depth (markers of an array, transforms of a TF)."""
    if dataclasses.is_dataclass(msg):
        if type(msg).__name__.startswith("std_msgs__msg__Header"):
            yield msg
            return
        for f in dataclasses.fields(msg):
            yield from _headers(getattr(msg, f.name))
    elif isinstance(msg, list):
        for item in msg:
            yield from _headers(item)


def test_the_bag_holds_the_viewer_topics(lockstep, decoded):
    counts = {name: 0 for name in VIEWER_TOPICS}
    for topic, _, _ in decoded:
        if topic in counts:
            counts[topic] += 1
    n = lockstep["summary"]["samples"]
    assert counts == {graph.DESCRIPTION_TOPIC: 1, graph.TF_STATIC_TOPIC: 1, graph.TF_TOPIC: n, graph.MARKERS_TOPIC: n}
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader

    with Reader(lockstep["out"] / "bag") as reader:  # latched as robot_state_publisher's: `ros2 bag play` keeps it so
        durability = {c.topic: c.ext.offered_qos_profiles[0].durability for c in reader.connections}
    assert durability[graph.DESCRIPTION_TOPIC] == durability[graph.TF_STATIC_TOPIC] == QosDurability.TRANSIENT_LOCAL
    markers = [m for topic, _, m in decoded if topic == graph.MARKERS_TOPIC]
    assert all(len(a.markers) == 9 and {m.header.frame_id for m in a.markers} == {graph.WORLD} for a in markers)


def test_every_frame_named_in_a_header_is_defined_and_reaches_world(decoded):
    parent: dict[str, str] = {}
    for topic, _, msg in decoded:
        if topic in (graph.TF_TOPIC, graph.TF_STATIC_TOPIC):
            for tr in msg.transforms:
                assert parent.setdefault(tr.child_frame_id, tr.header.frame_id) == tr.header.frame_id
    defined = set(parent) | set(parent.values())
    named = {h.frame_id for _, _, msg in decoded for h in _headers(msg) if h.frame_id}
    assert {graph.WORLD, graph.UPPER_FINGERTIP, graph.LOWER_FINGERTIP} <= named
    assert named <= defined, named - defined
    for frame in defined:
        seen = set()
        while frame != graph.WORLD:
            assert frame not in seen and frame in parent, frame
            seen.add(frame)
            frame = parent[frame]


def test_the_description_is_the_runs_and_its_joints_are_the_joint_states_names(lockstep, decoded):
    from pen_hand.ros.bag import load_run_config

    (text,) = [m.data for topic, _, m in decoded if topic == graph.DESCRIPTION_TOPIC]
    assert text == urdf.robot_description(load_run_config(lockstep["out"]))
    robot = ET.fromstring(text)
    hand = [j.get("name") for j in robot.iter("joint") if j.get("type") != "fixed" and j.get("name") != urdf.PEN_JOINT]
    names = {tuple(m.name) for topic, _, m in decoded if topic == "/joint_states"}
    assert names == {tuple(hand)}


def test_log_time_is_sim_time(lockstep, decoded):
    period_ns = 10_000_000
    clocks = [
        (t, m.clock.sec * 1_000_000_000 + m.clock.nanosec) for topic, t, m in decoded if topic == graph.CLOCK_TOPIC
    ]
    assert clocks and all(t == c for t, c in clocks)
    log = [t for _, t, _ in decoded]
    assert log == sorted(log)  # never going back: bag order is the order received
    for topic, t, msg in decoded:
        if topic in graph.TOPIC and graph.TOPIC[topic].per_sample and hasattr(msg, "header"):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            # the latest /clock when it arrived: its own sample's, or one a few periods later (a busy recorder),
            # or, for a sample lost in transport and sent again after the next heartbeats, up to 3 of those
            # later (a fresh clone's suite beside a CPU burner: a /sim/pen/twist sample logged 17 periods late;
            # with Fast DDS's 3 s heartbeat it would have been up to 300)
            late_ns = 10 * period_ns + round(3 * HEARTBEAT_PERIOD_S * 1e9)
            assert -3 * period_ns <= t - stamp <= late_ns, (topic, t, stamp)
    assert log[-1] <= lockstep["summary"]["samples"] * period_ns  # nothing in wall-clock time
