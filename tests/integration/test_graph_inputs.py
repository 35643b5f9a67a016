"""Malformed messages from a stranger (issue 11, item 1): every node accepts a topic's messages from
its expected publisher only (pen_common.ros.senders) and checks those (pen_common.core.validate);
a stranger's are refused with a count per sender and a /diagnostics entry naming the topic and the
sender, the run keeps going, and the summary reads the bag that holds the stranger's messages on
channels of their own.

All traffic is on loopback (the run's own ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
and bounded: at most :data:`MAX_SENT` messages, sent while the run lasts."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from .conftest import LONG_RUN, assert_cut_run_is_the_in_process_run

pytestmark = [pytest.mark.integration, pytest.mark.slow]

#: the stranger sends at most this many messages in all
MAX_SENT = 3000
#: the run is cut (Ctrl-C) once the stranger has sent every malformed message this many times while it steps
ROUNDS = 20


def _attack_messages():
    """(topic, message) of every malformed kind, once each."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from pen_common.core.records import JOINT_NAMES
    from pen_common.ros import graph

    out = []
    for data in ([], [0.0, 0.0], [0.0] * 5, [float("nan"), 0.0, 0.0], [float("inf"), 0.0, 0.0], [1e12, 0.0, 0.0]):
        out.append((graph.COMMAND_TOPIC, Float64MultiArray(data=data)))
        msg = JointState(name=list(JOINT_NAMES) if len(data) == 3 else [], effort=data)
        msg.header.stamp.sec = 999  # answers no sample: even a valid one would be ignored in lockstep
        out.append((graph.STAMPED_COMMAND_TOPIC, msg))
    for topic in ("/fingertip/upper/wrench", "/fingertip/lower/wrench"):
        for sec, nsec, fx in ((999, 0, 0.0), (0, 5, float("nan")), (0, 7, 1.0), (-3, 0, 0.0), (1, 2_000_000_000, 0.0)):
            w = WrenchStamped()
            w.header.stamp.sec, w.header.stamp.nanosec = sec, nsec  # far ahead, out of order, invalid
            w.wrench.force.x = fx
            out.append((topic, w))
        w = WrenchStamped()
        w.header.stamp.sec = 999
        w.wrench.force.y = float("inf")
        out.append((topic, w))
    return out


def test_malformed_messages_are_refused_counted_and_the_run_goes_on(graph_run_factory, budget, tmp_path):
    import rclpy
    from rclpy.context import Context

    from pen_common.ros import graph
    from pen_hand.ros import bag

    out = tmp_path / "attacked"
    # the stranger joins while the graph starts up: allowed (else pen_sim refuses to step, issue 11 item 3)
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    stop = threading.Event()
    sent = [0]
    try:
        node = rclpy.create_node("stranger", context=ctx)
        attack = _attack_messages()
        pubs = {topic: node.create_publisher(type(msg), topic, 10) for topic, msg in attack}

        def spam():
            while (
                not stop.is_set()
                and run.proc.poll() is None
                and not all(p.get_subscription_count() >= len(graph.TOPIC[t].subscribers) for t, p in pubs.items())
            ):
                time.sleep(0.01)  # until pen_sim, pen_estimator and pen_controller hear the stranger
            while not stop.is_set() and run.proc.poll() is None and sent[0] < MAX_SENT:
                for topic, msg in attack:
                    pubs[topic].publish(msg)
                    sent[0] += 1
                time.sleep(0.05)

        sender = threading.Thread(target=spam, daemon=True)
        sender.start()
        # ROUNDS of the attack while the graph steps: from its first step on, every node matched
        run.wait_for("graph connected", timeout=budget.connect())
        deadline = time.monotonic() + budget.probe(20.0)
        while sent[0] < ROUNDS * len(attack) and run.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        stepping = sent[0]
        while sent[0] < stepping + ROUNDS * len(attack) and run.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert sent[0] >= stepping + ROUNDS * len(attack), (
            f"the stranger was not matched in {budget.probe(20.0):.0f} s: {sent}"
        )
        # the run's own watch has seen it (the recorder may hear of it only at a periodic announcement)
        run.wait_for(r"WARNING: node (/stranger|\[unnamed participant \w+\])", timeout=budget.probe(20.0))
        code = run.interrupt(timeout=budget.run())
    finally:
        stop.set()
        rclpy.try_shutdown(context=ctx)
    assert code == 130, run.output
    s = json.loads((out / "summary.json").read_text())
    # the plant was never hurt, its figures are all there, and the refusals are counted
    assert s["samples"] > 0 and not s["pen_lost"] and s["fault"] is None, s
    assert s["commands_invalid"] > 0 and s["commands_rejected"] >= s["commands_invalid"], s
    # the stranger's wrenches, malformed or not, are not the expected publisher's: counted per sender, never used
    foreign = s["messages_foreign"]
    assert sum(foreign.get("/fingertip/upper/wrench", {}).values()) > 0, foreign
    assert all("participant " in who for who in foreign["/fingertip/upper/wrench"]), foreign
    assert s["message_counts"]["/hand_effort_controller/commands"] > s["samples"]  # the bad ones recorded
    # seen on the run's reserved domain: by name, or (its name not yet told by DDS on a busy machine)
    # as the one participant that is not the run's
    foreign = s["foreign_nodes"]
    assert foreign == ["/stranger"] or (len(foreign) == 1 and foreign[0].startswith("[unnamed participant ")), foreign
    # the graph still is the in-process run, bit for bit (up to the cut), and the bag alone gives the same figures
    assert assert_cut_run_is_the_in_process_run(out) > 0
    again = bag.summary_from_bag(out)
    for key in ("q_max", "theta_max", "samples", "messages_refused", "messages_foreign"):
        assert again[key] == s[key], key
    # the refusals are on /diagnostics, naming the topic and the stranger
    refused = {}
    for topic, _, msg in bag.read_messages(out / "bag"):
        if topic == "/diagnostics":
            for st in msg.status:
                if st.name.endswith(": refused"):
                    refused[st.name] = {kv.key: kv.value for kv in st.values}
    assert {"pen_sim: refused", "pen_estimator: refused", "pen_controller: refused"} <= set(refused), refused
    # the stranger is named, or, while DDS has not yet told its node name (a discovery race on a
    # busy machine), marked as a sender the graph has not named, by its participant
    pubs = refused["pen_estimator: refused"]["publishers"]
    assert "/stranger" in pubs or "[not named by the graph]" in pubs, refused
    assert "not from the run's /pen_sensors" in refused["pen_estimator: refused"]["reason"], refused
    assert refused["pen_sim: refused"]["topic"] == "/hand_effort_controller/commands_stamped"
    assert 0 < sent[0] <= MAX_SENT + len(_attack_messages())
    assert "refused" in (out / "logs" / "pen_estimator.log").read_text()  # the rate-limited warning


def test_a_clean_run_sees_no_foreign_node(lockstep):
    assert lockstep["summary"]["foreign_nodes"] == []


def test_a_bag_with_bad_messages_gives_the_same_trajectory(lockstep):
    """The bag reader applies the nodes' checks: malformed messages spliced into a good run's
    messages change neither its trajectory nor its figures (and are counted)."""
    from pen_hand.ros import bag

    out = lockstep["out"]
    good = list(bag.read_messages(out / "bag"))
    cfg = bag.load_run_config(out)
    ref, _, _ = bag.trajectory_from_messages(good, cfg)
    attack = _attack_messages()
    spliced = []
    for i, item in enumerate(good):
        spliced.append(item)
        if i % 50 == 7:
            topic, msg = attack[(i // 50) % len(attack)]
            spliced.append((topic, item[1], msg))
    traj, _, extras = bag.trajectory_from_messages(spliced, cfg)
    assert sum(extras["refused"].values()) > 0
    for group in ("truth", "perception", "estimate", "command"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(traj, group)[name], equal_nan=True), (group, name)
    assert traj.summary()["q_max"] == ref.summary()["q_max"]
