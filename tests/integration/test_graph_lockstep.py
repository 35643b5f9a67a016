"""The lockstep node graph: one real run (four processes + recorder), many assertions.

Parity: the graph's trajectory, rebuilt from the bag, equals the in-process
run's bit for bit, so every figure computed in-process speaks for the graph.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from .conftest import LOCKSTEP_DURATION as DURATION
from .conftest import alive

# every test here reads a real graph run: the session's lockstep run (conftest.lockstep) or its own
pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def inprocess(lockstep):
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    cfg = bag.load_run_config(lockstep["out"])
    # the bag holds the 100 Hz samples: compare with the in-process run without its 1 kHz rows
    return inprocess.run(cfg, record_rate_hz=None)


def test_run_succeeds_and_leaves_a_run_folder(lockstep):
    assert lockstep["code"] == 0, lockstep["run"].output
    out = lockstep["out"]
    for name in ("bag", "config.yaml", "summary.json", "logs"):
        assert (out / name).exists(), name
    s = lockstep["summary"]
    assert s["failure"] is None and s["run_complete"]
    assert set(s["exit_codes"].values()) == {0}, (s["exit_codes"], s.get("killed"))
    assert s["killed"] == {}, s["killed"]
    assert not any(alive(pid) for pid in lockstep["run"].pids().values())


def test_every_sample_topic_holds_one_message_per_sample(lockstep):
    from pen_common.ros import graph

    s = lockstep["summary"]
    # samples t = 0, T_s, ..., duration (as the in-process run): duration x 100 periods, 1 + that many samples
    n = int(round(DURATION / 0.01))
    assert s["samples"] == n
    for t in graph.TOPICS:
        if t.per_sample:
            assert s["message_counts"][t.name] == n, t.name
    assert s["message_counts"]["/diagnostics"] >= n // 10
    # lockstep: every stage completes every sample, none superseded (a count per node with a timing log)
    assert s["superseded"] == dict.fromkeys(graph.NODES, 0), s["superseded"]


def test_graph_reproduces_the_in_process_trajectory_bit_for_bit(lockstep, inprocess):
    from pen_hand.ros import bag

    graph_traj = bag.trajectory_from_bag(lockstep["out"])
    assert np.array_equal(graph_traj.t, inprocess.t)
    for group in ("truth", "perception", "estimate", "command", "reference"):
        a, b = getattr(inprocess, group), getattr(graph_traj, group)
        assert set(a) == set(b), group
        for name in a:
            assert a[name].dtype == b[name].dtype, (group, name)
            assert np.array_equal(a[name], b[name], equal_nan=True), (group, name)
    assert len(inprocess.t) > 100


def test_summary_has_the_in_process_figures(lockstep, inprocess):
    s = lockstep["summary"]
    ref = inprocess.summary()
    for key, value in ref.items():
        if key in ("wall_s", "realtime_factor"):
            assert s[key] > 0
            continue
        assert s[key] == value or (isinstance(value, float) and math.isnan(value) and math.isnan(s[key])), key
    assert not s["pen_lost"] and s["q_max"] > 0.1


def test_run_folder_holds_the_trajectory_as_an_in_process_run_does(lockstep, inprocess):
    """`pen-hand run` writes trajectory.npz for a graph run too: every analysis reads either runner's."""
    from pen_hand.core.trajectory import Trajectory

    saved = Trajectory.load(lockstep["out"] / "trajectory.npz")
    assert np.array_equal(saved.t, inprocess.t)
    for group in ("truth", "perception", "estimate", "command", "reference"):
        a, b = getattr(inprocess, group), getattr(saved, group)
        assert set(a) == set(b), group
        for name in a:
            assert np.array_equal(a[name], b[name], equal_nan=True), (group, name)


def test_bag_alone_recomputes_the_summary(lockstep):
    from pen_hand.ros import bag

    from_bag = bag.summary_from_bag(lockstep["out"])
    s = lockstep["summary"]
    for key, value in from_bag.items():
        assert s[key] == value, key


def test_the_recorder_logs_each_message_at_its_arrival_not_at_its_batch(lockstep):
    """The recorder takes a batch per wake-up (a pause of 10 ms after each); its receive times are DDS's, so
    each hop of the loop as it saw them takes the stage's work (its p50 at least 50 µs).  Logged when the
    batch's callbacks ran, the hops' p50 were 0.01-0.07 ms (a review's measurement; 0.5-1.3 ms here now)."""
    hops, samples = lockstep["summary"]["recorder_hop_latency_ms"], lockstep["summary"]["samples"]
    assert len(hops) == 5, hops
    for name, figures in hops.items():
        assert figures["n"] >= samples - 1 and figures["p50"] >= 0.05, (name, figures)


def test_bag_is_rosbag2_mcap_readable_by_mcap_and_rosbags(lockstep):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    bag_dir = lockstep["out"] / "bag"
    files = list(bag_dir.glob("*.mcap"))
    assert len(files) == 1 and (bag_dir / "metadata.yaml").exists()
    counts = {}
    with open(files[0], "rb") as fh:
        for _schema, channel, _message in make_reader(fh).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert channel.message_encoding == "cdr"
    assert counts == {k: v for k, v in lockstep["summary"]["message_counts"].items() if v}
    with Reader(bag_dir) as reader:
        assert reader.message_count == sum(counts.values())
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types["/hand_effort_controller/commands"] == "std_msgs/msg/Float64MultiArray"
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"


def test_diagnostics_report_the_grasp(lockstep):
    from pen_common.ros import graph
    from pen_hand.ros import bag

    states, contacts, modes = [], set(), set()
    for topic, _, msg in bag.read_messages(lockstep["out"] / "bag"):
        if topic != graph.DIAGNOSTICS_TOPIC:
            continue
        for status in msg.status:
            if status.name == graph.GRASP_STATUS:
                values = {kv.key: kv.value for kv in status.values}
                states.append(values["grasp"])
                contacts.update((values["upper_contact"], values["lower_contact"]))
                modes.add(values["clock_mode"])
    assert modes == {"'lockstep'"}  # each grasp status says how the run is paced (a cut bag's only word)
    assert len(states) >= int(DURATION * 10)
    # the default oscillation keeps the pen: never lost, and the fingertips touch it
    assert "lost" not in states and "held" in states
    assert contacts <= {"stick", "slip", "apart"} and contacts & {"stick", "slip"}


def test_estimator_and_controller_never_read_ground_truth(lockstep):
    g = lockstep["summary"]["graph"]
    for node in ("pen_estimator", "pen_controller"):
        subs = g[node]["subscriptions"]
        assert subs and not [t for t in subs if t.startswith("/sim")], (node, subs)
    assert any(t.startswith("/sim/") for t in g["pen_sensors"]["subscriptions"])


def test_a_lost_pen_ends_the_graph_run_where_the_in_process_run_ends(graph_run_factory, budget, tmp_path):
    """The study's K_T = 10, D_T = 0 loses the pen (docs/model.md, [A-KT]): the
    graph must stop at the very sample the in-process run stops at."""
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    out = tmp_path / "lost"
    run = graph_run_factory(
        "--set", "manipulation.stiffness=10", "--set", "manipulation.damping=0", "--duration", "2", "--out", str(out)
    )
    assert run.wait(timeout=budget.run(2.0)) == 0, run.output
    s = json.loads((out / "summary.json").read_text())
    ref = inprocess.run(bag.load_run_config(out), record_rate_hz=None).summary()
    assert ref["pen_lost"] and s["pen_lost"]
    for key in ("t_lost", "lost_reason", "samples", "duration_sim_s", "q_max", "theta_max", "estimator_rms_q_err"):
        assert s[key] == ref[key], key
    assert s["samples"] < 200 and s["message_counts"]["/joint_states"] == s["samples"]


def test_two_graphs_at_once_do_not_cross_talk(graph_run_factory, budget, tmp_path, monkeypatch):
    """Two runs side by side (distinct ROS_DOMAIN_IDs, localhost discovery):
    each gets exactly its own messages, and both equal the same in-process run."""
    # two graphs (four with make test's other workers) on 2 cores stall a healthy stage past the default
    # 2.5 s now and then; this test is about cross-talk, so the hang watchdog gets the machine's measured pace
    monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", f"{max(10.0, 4 * budget.connect()):.1f}")
    runs = [
        graph_run_factory(
            "--duration", "1", "--out", str(tmp_path / f"r{i}"), *(["--set", "reference.amplitude=0.5"] if i else [])
        )
        for i in range(2)
    ]
    codes = [r.wait(timeout=2 * budget.run(1.0)) for r in runs]  # two at once: each may take twice as long
    assert codes == [0, 0], [r.output for r in runs]
    summaries = [json.loads((tmp_path / f"r{i}" / "summary.json").read_text()) for i in range(2)]
    assert summaries[0]["ros_domain_id"] != summaries[1]["ros_domain_id"]
    for s in summaries:
        assert set(s["message_counts"][t] for t in ("/clock", "/joint_states", "/hand_effort_controller/commands")) == {
            100
        }
    # different references, so a cross-talk would show in the figures
    assert summaries[0]["q_max"] != summaries[1]["q_max"]
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    for i, s in enumerate(summaries):
        ref = inprocess.run(bag.load_run_config(tmp_path / f"r{i}"), record_rate_hz=None).summary()
        assert s["q_max"] == ref["q_max"] and s["estimator_rms_q_err"] == ref["estimator_rms_q_err"]


def test_parity_holds_with_noise_delays_and_a_slower_control_rate(graph_run_factory, budget, tmp_path):
    """The stateful parts of the cores (seeded noise, sensory and motor delay
    lines, zero-order hold of a slower controller) behave the same behind the
    nodes: the graph's trajectory is still the in-process one, bit for bit."""
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    out = tmp_path / "imperfect"
    run = graph_run_factory(
        "--duration",
        "1",
        "--out",
        str(out),
        "--set",
        "noise.seed=7",
        "--set",
        "noise.angle=0.002",
        "--set",
        "noise.force=0.01",
        "--set",
        "noise.wrist_rate=0.01",
        "--set",
        "quantization.force=0.001",
        "--set",
        "delay_samples=2",
        "--set",
        "hand.command_delay_samples=1",
        "--set",
        "timing.control_period=0.02",
    )
    assert run.wait(timeout=budget.run(1.0)) == 0, run.output
    graph_traj = bag.trajectory_from_bag(out)
    ref = inprocess.run(bag.load_run_config(out), record_rate_hz=None)
    # (these imperfections may cost the pen: then both runs end at the same sample)
    assert len(ref.t) == len(graph_traj.t) > 20
    for group in ("truth", "perception", "estimate", "command"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(graph_traj, group)[name], equal_nan=True), (group, name)
    # the imperfections are really on: perceived angles differ from the true ones
    felt = ref.perception["contact_upper"]
    assert np.any(ref.perception["alpha_upper"][felt] != ref.truth["contact_upper_angle"][felt])
