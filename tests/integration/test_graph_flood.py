"""Strangers flooding a lockstep run's inputs as fast as they can do not displace the expected publishers'
messages (issue 11, item 8: a flood on ``/joint_states`` or ``/clock`` once ended lockstep runs at 465 or 101 of
1 500 samples).

Every subscription's DDS history (keep_last, 1 000 messages) is shared by all the writers of its topic; a
consumer that fell behind a flood would let it displace the samples it waits for.  Here three stranger
processes flood both topics for the whole run: the run must end complete, every message of the run's own
publishers in the bag, and equal to the in-process run bit for bit, the flood recorded apart (the first
:data:`~pen_hand.ros.recorder.STRANGER_MESSAGES_WRITTEN` of each stranger's channel; the rest counted).  Real rclpy
participants on the run's own domain, loopback only; the flood is bounded (:data:`MAX_SENT` per process and
topic).  Every reader of the run (the nodes' inputs and the recorder, which takes the
strangers' messages too: it records them apart) reads with ten times the topics' depth
(:data:`pen_common.ros.graph.READER_DEPTH_FACTOR`): with the topics' own 1 000 the recorder lost /joint_states
and /clock messages to this flood in 3 of 4 runs, and once in CI the controller lost its /joint_states sample
(the run then stops: a stage without its input stops answering); with 10 000 neither.  A consumer starved of
CPU for longer than its history's worth of a flood still loses samples (docs/reference/faults.md).  Once
in CI a run here was stopped with ``pen_sensors`` blamed as "stopped answering" while it was idle: the
recorder, writing every stranger's message then and taking its flooded ``/clock`` first at every wake-up,
had fallen seconds behind on the other topics, and the watchdog sees the graph through the recorder; it now
writes a stranger's first messages only and takes its topics in turn.
"""

from __future__ import annotations

import json
import threading
import time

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


def flood_process(domain: int, ready, go, stop, sent) -> None:
    """One stranger participant: its publishers on :data:`FLOODED` made, it says ``ready`` and waits for ``go``,
    then publishes valid-looking messages as fast as it can, from a thread per topic, until ``stop`` or
    :data:`MAX_SENT` per topic; ``sent[i]``: the messages sent per topic."""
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
    pubs = [node.create_publisher(messages[t][0], t, qos) for t in FLOODED]
    ready.set()

    def run(i: int, topic: str) -> None:
        pub, msg = pubs[i], messages[topic][1]
        go.wait()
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
    """:data:`PROCESSES` flooding processes (:func:`flood_process`) on ``domain``: started at once, flooding
    from :meth:`start` (once :meth:`wait_ready`), stopped by :meth:`close`."""

    def __init__(self, domain: int):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # a fresh rclpy in each (no fork of this process's DDS threads)
        self.stop, self.go = ctx.Event(), ctx.Event()
        self.ready = [ctx.Event() for _ in range(PROCESSES)]
        self.counts = [ctx.Array("q", len(FLOODED)) for _ in range(PROCESSES)]
        self.procs = [
            ctx.Process(target=flood_process, args=(domain, r, self.go, self.stop, c), daemon=True)
            for r, c in zip(self.ready, self.counts)
        ]
        for p in self.procs:
            p.start()

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        for r in self.ready:
            assert r.wait(max(0.0, deadline - time.monotonic())), f"a flooding process was not up in {timeout:g} s"

    def start(self) -> None:
        self.go.set()

    @property
    def sent(self) -> dict[str, int]:
        return {t: sum(c[i] for c in self.counts) for i, t in enumerate(FLOODED)}

    def close(self) -> None:
        self.stop.set()
        self.go.set()
        for p in self.procs:
            p.join(timeout=10.0)
            if p.is_alive():
                p.kill()
                p.join()


def test_a_flood_from_a_stranger_does_not_displace_the_run_s_own_messages(graph_run_factory, budget, tmp_path):
    from pen_hand.core import inprocess
    from pen_hand.ros import bag
    from pen_hand.ros.domain import reserve_domain_id
    from pen_hand.ros.recorder import STRANGER_MESSAGES_WRITTEN

    out = tmp_path / "flooded"
    # the flooders are on the domain, matched, before the graph starts: allowed (a stranger at start-up makes
    # pen_sim refuse); they flood from the first step on (once they started at the run's start and were still
    # starting when a fast run ended: the recorder heard 3 of their messages).  The domain stays reserved
    # until their participants hold its ports (another run on this host would otherwise pick it meanwhile);
    # released then: the run, forced onto it, takes its lock
    flood = None
    try:
        with reserve_domain_id() as free:
            domain = free.domain
            flood = Flood(domain)
            flood.wait_ready(timeout=budget.connect())
        env = {"PEN_HAND_DOMAIN_ID": str(domain), "PEN_HAND_ALLOW_FOREIGN": "1"}
        run = graph_run_factory("--duration", str(DURATION), "--out", str(out), env=env)
        assert run.domain_id(timeout=budget.connect()) == domain
        run.wait_for("graph connected", timeout=budget.connect())
        flood.start()
        code = run.wait(timeout=budget.run(DURATION))
    finally:
        if flood is not None:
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
    # the bag holds the first STRANGER_MESSAGES_WRITTEN of each stranger's channel; the rest were counted only
    written: dict[tuple[str, str], int] = {}
    for topic, _, _, who in bag.read_sourced_messages(out / "bag", decode=()):
        if who is not None:
            written[(topic, who)] = written.get((topic, who), 0) + 1
    counted = {(t, who): n for t, by in s["messages_foreign"].items() for who, n in by.items()}
    assert set(written) == set(counted), (written, counted)
    assert all(written[k] == min(n, STRANGER_MESSAGES_WRITTEN) for k, n in counted.items()), (written, counted)
    assert any(n > STRANGER_MESSAGES_WRITTEN for n in counted.values()), counted
    cfg = bag.load_run_config(out)
    ref = inprocess.run(cfg, record_rate_hz=None)
    traj = bag.trajectory_from_bag(out)
    assert len(traj.t) == len(ref.t) == n
    for group in ("truth", "perception", "estimate", "command"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(traj, group)[name], equal_nan=True), (group, name)
    print(f"flood sent {flood.sent}; recorded apart {s['messages_foreign']}")
