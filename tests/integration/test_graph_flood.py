"""Strangers flooding a lockstep run's inputs as fast as they can do not displace the expected publishers'
messages (issue 11, item 8: a flood on ``/joint_states`` or ``/clock`` once ended lockstep runs at 465 or 101 of
1 500 samples).

Every subscription's DDS history (keep_last, 1 000 messages) is shared by all the writers of its topic; a
consumer that fell behind a flood would let it displace the samples it waits for.  Here three stranger
processes flood both topics for the whole run: the run must end complete, every message of the run's own
publishers in the bag, and equal to the in-process run bit for bit, the flood recorded apart.  Real rclpy
participants on the run's own domain, loopback only; the flood is bounded (:data:`MAX_SENT` per process and
topic).  Every reader of the run (the nodes' inputs and the recorder, which takes the
strangers' messages too: it records them apart) reads with ten times the topics' depth
(:data:`pen_common.ros.graph.READER_DEPTH_FACTOR`): with the topics' own 1 000 the recorder lost /joint_states
and /clock messages to this flood in 3 of 4 runs, and once in CI the controller lost its /joint_states sample
(the run then stops: a stage without its input stops answering); with 10 000 neither.  A consumer starved of
CPU for longer than its history's worth of a flood still loses samples (docs/reference/faults.md).
"""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]

DURATION = 3.0
#: each flooding process sends at most this many messages per topic
MAX_SENT = 30_000
#: the topics flooded: a stage's input and the clock every node follows
FLOODED = ("/joint_states", "/clock")


#: flooding processes (each a participant of its own, a thread per topic): together faster than one consumer
PROCESSES = 3


def flood_process(domain: int, stop, sent) -> None:
    """One stranger participant publishing valid-looking messages on :data:`FLOODED` as fast as it can, from a
    thread per topic, until ``stop`` or :data:`MAX_SENT` per topic; ``sent[i]``: the messages sent per topic."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from pen_common.core.records import JOINT_NAMES

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("flood", context=ctx)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    joint = JointState(name=list(JOINT_NAMES), position=[0.0] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
    messages = {"/joint_states": (JointState, joint), "/clock": (Clock, Clock())}

    def run(i: int, topic: str) -> None:
        pub = node.create_publisher(messages[topic][0], topic, qos)
        msg = messages[topic][1]
        while not stop.is_set() and sent[i] < MAX_SENT:
            if pub.get_subscription_count() == 0:  # not matched yet: nothing to flood
                stop.wait(0.01)
                continue
            pub.publish(msg)
            sent[i] += 1

    threads = [threading.Thread(target=run, args=(i, t), daemon=True) for i, t in enumerate(FLOODED)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


class Flood:
    """:data:`PROCESSES` flooding processes (:func:`flood_process`), started at once, stopped by :meth:`close`."""

    def __init__(self, domain: int):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # a fresh rclpy in each (no fork of this process's DDS threads)
        self.stop = ctx.Event()
        self.counts = [ctx.Array("q", len(FLOODED)) for _ in range(PROCESSES)]
        self.procs = [ctx.Process(target=flood_process, args=(domain, self.stop, c), daemon=True) for c in self.counts]
        for p in self.procs:
            p.start()

    @property
    def sent(self) -> dict[str, int]:
        return {t: sum(c[i] for c in self.counts) for i, t in enumerate(FLOODED)}

    def close(self) -> None:
        self.stop.set()
        for p in self.procs:
            p.join(timeout=10.0)
            if p.is_alive():
                p.kill()
                p.join()


def test_a_flood_from_a_stranger_does_not_displace_the_run_s_own_messages(graph_run_factory, budget, tmp_path):
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    out = tmp_path / "flooded"
    # the flood is on the domain once the graph is up: allowed (a stranger at start-up makes pen_sim refuse)
    run = graph_run_factory("--duration", str(DURATION), "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    flood = Flood(domain)
    try:
        code = run.wait(timeout=budget.run(DURATION))
    finally:
        flood.close()
    assert code == 0, run.output
    s = json.loads((out / "summary.json").read_text())
    n = int(round(DURATION * 100))
    assert s["samples"] == n and not s["pen_lost"] and s["fault"] is None, s
    # the flood was heard: more than a history's worth (1 000) on each topic, while the run was on
    assert all(v > 2000 for v in flood.sent.values()), flood.sent
    # every message of the run's own publishers is in the bag (the recorder's counts are theirs alone), the
    # flood's apart (recorded on channels of its own), and the run is the in-process one bit for bit
    recorded = json.loads((out / "recording.json").read_text())["counts"]
    for topic in FLOODED:
        assert recorded[topic] == n, (topic, recorded[topic])
        flooded = sum(s["messages_foreign"].get(topic, {}).values())
        assert flooded > 1000, (topic, flooded)
    cfg = bag.load_run_config(out)
    ref = inprocess.run(cfg, record_rate_hz=None)
    traj = bag.trajectory_from_bag(out)
    assert len(traj.t) == len(ref.t) == n
    for group in ("truth", "perception", "estimate", "command"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(traj, group)[name], equal_nan=True), (group, name)
    print(f"flood sent {flood.sent}; recorded apart {s['messages_foreign']}")
