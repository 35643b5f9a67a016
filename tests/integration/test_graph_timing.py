"""Time in the node graph (issue 9): jittered delays stay bit-identical to the in-process run for a
given seed, with either controller; commands are stamped with the sample they answer, the hand
reports their age, and a command that answers no published sample does not move the plant."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from pen_common.core.schema import CONTROLLER_KINDS

from .conftest import LONG_RUN, assert_cut_run_is_the_in_process_run

pytestmark = [pytest.mark.integration, pytest.mark.slow]

#: the stranger's commands sent after its match before the run is cut (each 5 ms apart)
STRANGER_SENT = 100

JITTER = (
    "--set",
    "delay_samples=1",
    "--set",
    "delay_jitter=uniform",
    "--set",
    "delay_jitter_max_samples=2",
    "--set",
    "delay_seed=11",
    "--set",
    "hand.command_delay_samples=1",
    "--set",
    "hand.command_delay_jitter=uniform",
    "--set",
    "hand.command_delay_jitter_max_samples=2",
    "--set",
    "hand.command_delay_seed=12",
)


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
def test_jittered_lockstep_graph_is_the_in_process_run_bit_for_bit(kind, graph_run_factory, budget, tmp_path):
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    out = tmp_path / kind
    run = graph_run_factory("--duration", "1", "--out", str(out), "--set", f"pen_controller.kind={kind}", *JITTER)
    assert run.wait(timeout=budget.run(1.0)) == 0, run.output
    graph_traj = bag.trajectory_from_bag(out)
    ref = inprocess.run(bag.load_run_config(out), record_rate_hz=None)
    assert ref.meta["controller"] == kind
    assert len(ref.t) == len(graph_traj.t) > 20
    for group in ("truth", "perception", "estimate", "command", "reference"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(graph_traj, group)[name], equal_nan=True), (group, name)
    # the jitter is really on: perceptions arrive 1-3 samples old, some samples re-delivered
    age = ref.truth["t_ns"] - ref.perception["t_ns"]
    assert set(np.unique(age[10:]) // 10_000_000) <= {1, 2, 3} and len(np.unique(age[10:])) > 1
    assert np.array_equal(ref.command["t_ns"], ref.truth["t_ns"])  # each command answers its sample
    s = json.loads((out / "summary.json").read_text())
    mine = ref.summary()
    for key in ("command_age_ms_p50", "command_age_ms_p99", "command_age_ms_max", "commands_held", "q_max"):
        assert s[key] == mine[key], key
    assert 10.0 <= s["command_age_ms_p50"] <= 30.0 and s["commands_rejected"] == 0


def test_a_stranger_cannot_step_the_lockstep_plant(graph_run_factory, budget, tmp_path):
    """Commands from another participant, stamped with no published sample, are counted and ignored:
    the run is still the in-process run bit for bit."""
    import threading

    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState

    from pen_common.ros import graph

    out = tmp_path / "stranger"
    # a long run, ended (Ctrl-C) once pen_sim has had the stranger's commands for a while: a participant that
    # joins a running graph is matched at once or at a periodic announcement (Fast DDS: every 3 s)
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out))
    domain = run.domain_id(timeout=budget.connect())
    run.wait_for("graph connected", timeout=budget.connect())
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    stop = threading.Event()
    sent_matched = [0]  # sent once every subscriber of the run (pen_sim, the recorder) was matched
    subscribers = len(graph.TOPIC[graph.STAMPED_COMMAND_TOPIC].subscribers)
    try:
        node = rclpy.create_node("stranger", context=ctx)
        pub = node.create_publisher(JointState, graph.STAMPED_COMMAND_TOPIC, 10)
        msg = JointState(name=["wrist_joint", "upper_finger_joint", "lower_finger_joint"], effort=[0.0, 0.0, 0.0])
        msg.header.stamp.sec = 999  # answers no sample of the run (it is cut long before)

        def spam():
            while not stop.is_set() and run.proc.poll() is None:
                pub.publish(msg)
                if pub.get_subscription_count() >= subscribers:
                    sent_matched[0] += 1
                time.sleep(0.005)

        sender = threading.Thread(target=spam, daemon=True)
        sender.start()
        deadline = time.monotonic() + budget.probe(20.0)
        while sent_matched[0] < STRANGER_SENT and run.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert sent_matched[0] >= STRANGER_SENT, f"the stranger was not matched in {budget.probe(20.0):.0f} s"
        assert run.interrupt(timeout=budget.run()) == 130, run.output
    finally:
        stop.set()
        rclpy.try_shutdown(context=ctx)
    s = json.loads((out / "summary.json").read_text())
    assert s["commands_rejected"] > 0, "the stranger was never heard: the test proves nothing"
    assert s["commands_rejected"] == s["commands_foreign"] and s["commands_invalid"] == 0, s
    assert assert_cut_run_is_the_in_process_run(out) > 0
