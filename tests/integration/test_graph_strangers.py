"""A stranger that drives lockstep with valid commands, a second ``pen_controller``, and a stranger on
the domain at start-up (issue 11, items 2 and 3), with real rclpy participants on the run's own domain.

* pen_sim obeys only the publisher GIDs of the ``/pen_controller`` it pinned at start-up
  (:mod:`pen_common.core.sources`, :mod:`pen_common.ros.identified`): a stranger's *valid*
  command stamped for the current sample does not step it; it is counted (``commands_foreign``)
  and reported (``pen_sim: refused`` on /diagnostics, with the publisher);
* a second node named ``pen_controller`` is reported (``second_controllers``, ``foreign_nodes``);
* a node that is not the run's, on the domain when the graph connects, makes pen_sim refuse to
  step (exit 1, the fault names it) unless ``$PEN_HAND_ALLOW_FOREIGN=1``.

All traffic is on loopback and bounded (:data:`MAX_SENT` commands per stranger node)."""

from __future__ import annotations

import json
import time

import pytest

from .conftest import LONG_RUN, BackgroundSpin, assert_cut_run_is_the_in_process_run, forcible_domain

pytestmark = [pytest.mark.integration, pytest.mark.slow]

#: the start-up refusals' runs [s of sim time]
DURATION = 4.0
#: the two-controllers run lasts at least this long in wall time [s], so that an impostor DDS tells
#: about late is still discovered: three of Fast DDS's 3 s announcement periods
DISCOVERY_WALL_S = 9.0
#: the driven run ends (Ctrl-C) once each stranger has answered this many samples (each a valid command) ...
ANSWERED = 50
#: ... which they must within this long in wall time [s, before the session's pace scaling]: a
#: participant that joins after start-up is matched within a few of Fast DDS's 3 s announcement periods
MATCH_WAIT_S = 20.0
#: each stranger node sends at most this many commands
MAX_SENT = 2000


class Stranger(BackgroundSpin):
    """Nodes in one participant of their own that answer every ``/clock`` tick with a valid
    command stamped for that very sample (what moved lockstep before issue 11)."""

    def __init__(self, domain: int, names: tuple[str, ...]):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        from pen_common.core.records import JOINT_NAMES
        from pen_common.ros import graph

        self.rclpy = rclpy
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.sent = {name: 0 for name in names}
        self.pubs = {}
        for name in names:
            node = rclpy.create_node(name, context=self.ctx)
            pub = node.create_publisher(JointState, graph.STAMPED_COMMAND_TOPIC, 10)
            self.pubs[name] = pub

            def answer(clock, name=name, pub=pub):
                if self.sent[name] >= MAX_SENT:
                    return
                msg = JointState(name=list(JOINT_NAMES), effort=[0.0, 0.0, 0.0])  # valid, within every limit
                msg.header.stamp = clock.clock  # the answer to the sample just published
                pub.publish(msg)
                self.sent[name] += 1

            node.create_subscription(Clock, graph.CLOCK_TOPIC, answer, 100)
            self.executor.add_node(node)
        self.start_spinning()


def test_a_stranger_s_valid_commands_do_not_step_lockstep_and_a_second_controller_is_reported(
    graph_run_factory, budget, tmp_path
):
    from pen_hand.ros import bag

    out = tmp_path / "driven"
    # the run goes on until both strangers have answered enough samples, then Ctrl-C ends it: a participant
    # that joins after start-up is matched at once or at a periodic announcement (Fast DDS: every 3 s; a
    # stranger without the run's profile announces itself to the first 4 participant ports only), so no
    # run length fixed in advance is long enough on every machine (a 9 s one once ended before the match)
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    # the first stranger is on the domain from the start: allowed here (else pen_sim refuses to step)
    strangers = [Stranger(domain, ("stranger",))]
    try:
        run.wait_for("graph connected", timeout=budget.connect())
        strangers.append(Stranger(domain, ("pen_controller",)))  # a second node of that name, after start-up
        deadline = time.monotonic() + budget.probe(MATCH_WAIT_S)

        def heard() -> bool:
            return strangers[0].sent["stranger"] >= ANSWERED and strangers[1].sent["pen_controller"] >= ANSWERED

        while not heard() and run.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert heard(), (
            f"the strangers were not matched in {budget.probe(MATCH_WAIT_S):.0f} s: {[x.sent for x in strangers]}"
        )
        # ... and the run's own watch has named both (the recorder, a participant of its own, may hear of a
        # stranger only at a periodic announcement, later than pen_sim)
        for who in (r"(/stranger|\[unnamed participant \w+\])", r"/pen_controller \[second node"):
            run.wait_for(rf"WARNING: node {who}", timeout=budget.probe(MATCH_WAIT_S))
        code = run.interrupt(timeout=budget.run())
    finally:
        for x in strangers:
            x.close()
    assert code == 130, run.output
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] == "SIGINT" and not s["pen_lost"] and s["fault"] is None, s
    # pen_sim's counts: from the report it wrote as it stopped (a pen_sim killed at the grace writes none)
    assert s["outcome_source"] == "pen_sim report when stopped", (s["outcome_source"], run.output)
    # every valid command of the strangers was ignored and counted; none stepped the plant
    # both strangers' commands count, those that reached pen_sim: DDS matches each publisher on its own
    # (one sent before its match is lost), and an answer to the last sample may come after pen_sim ended
    total = strangers[0].sent["stranger"] + strangers[1].sent["pen_controller"]
    assert ANSWERED <= s["commands_foreign"] <= total, (s["commands_foreign"], total)
    # part of commands_rejected; no command of the run's controller was out of step or invalid
    assert s["commands_rejected"] == s["commands_foreign"] and s["commands_invalid"] == 0, s
    # the plant, the perception, the estimate and the commands are the in-process run's, bit for bit, up
    # to the sample the Ctrl-C cut: the bag keeps the strangers' commands on channels of their own, which
    # the reader leaves out
    n = assert_cut_run_is_the_in_process_run(out)
    assert n >= ANSWERED and s["samples"] >= n, (n, s["samples"])
    assert sum(s["messages_foreign"]["/hand_effort_controller/commands_stamped"].values()) > 0, s
    # the second pen_controller is reported: by pen_sim once it commanded, by the orchestrator's
    # watch (or, while DDS has not told its name, as an unnamed participant)
    foreign = s["foreign_nodes"]
    assert "/stranger" in foreign or any(f.startswith("[unnamed participant ") for f in foreign), foreign
    assert len(s["second_controllers"]) == 1 and "/pen_controller [participant " in s["second_controllers"][0]
    assert any(f.startswith("/pen_controller [second node") for f in foreign) or s["second_controllers"], foreign
    # /diagnostics names the refused publisher by its GID
    refused = [
        {kv.key: kv.value for kv in st.values}
        for topic, _, msg in bag.read_messages(out / "bag")
        if topic == "/diagnostics"
        for st in msg.status
        if st.name == "pen_sim: refused"
    ]
    assert refused and all(r["topic"] == "/hand_effort_controller/commands_stamped" for r in refused)
    assert any("(gid " in r["publishers"] and "not from the run's /pen_controller" in r["reason"] for r in refused)


#: attempts of the start-up refusal: DDS discovery of a participant that announced itself before
#: the run's participants existed can lag the graph's own matching on a busy machine (docs/reference/
#: faults.md: a stranger discovered only after the first step is reported, not refused)
START_ATTEMPTS = 5


def test_a_stranger_on_the_domain_at_start_up_makes_pen_sim_refuse_to_step(graph_run_factory, budget, tmp_path):
    for attempt in range(START_ATTEMPTS):
        # the stranger is on the domain before the run starts (the domain forced, as $PEN_HAND_DOMAIN_ID lets a user)
        domain = forcible_domain()  # free; the run, forced onto it, takes its lock
        stranger = Stranger(domain, ("stranger",))
        out = tmp_path / f"refused{attempt}"
        t0 = time.monotonic()
        try:
            env = {"PEN_HAND_DOMAIN_ID": str(domain)}
            run = graph_run_factory("--duration", str(DURATION), "--out", str(out), env=env)
            code = run.wait(timeout=budget.run(DURATION))
        finally:
            stranger.close()
        wall = time.monotonic() - t0
        s = json.loads((out / "summary.json").read_text())
        if code == 0:  # discovered only after the first step (or not in so short a run): its commands ignored
            assert s["commands_rejected"] == s["commands_foreign"] and not s["pen_lost"], s
            continue
        break
    else:
        pytest.skip(
            f"DDS did not tell pen_sim of the stranger before its first step in {START_ATTEMPTS} attempts "
            "(the discovery race docs/reference/faults.md names): the refusal was not exercised"
        )
    assert code == 1, run.output
    assert s["samples"] == 0 and stranger.sent["stranger"] == 0, s  # not one step
    assert s["fault"].startswith("refused to step: not of this run but on its ROS_DOMAIN_ID at start-up"), s
    assert "PEN_HAND_ALLOW_FOREIGN=1" in s["fault"]
    assert s["foreign_at_start"] and all(
        f == "/stranger" or f.startswith("[unnamed participant ") for f in s["foreign_at_start"]
    ), s["foreign_at_start"]
    assert "refused to step" in run.output
    assert set(s["exit_codes"].values()) == {0}, (
        s["exit_codes"],
        s.get("killed"),
    )  # every node ended by itself, none killed
    assert wall < budget.run(0.0)


def test_two_pen_controllers_at_start_up_make_pen_sim_refuse_to_step(graph_run_factory, budget, tmp_path):
    """A node named pen_controller publishing commands is there before the run's own: which one is the
    run's cannot be told, so pen_sim refuses to step even with PEN_HAND_ALLOW_FOREIGN=1."""
    out = tmp_path / "two"
    # long enough in wall time that an impostor DDS tells about late is still discovered and reported
    duration = max(DURATION, round(DISCOVERY_WALL_S / max(budget.wall_per_sim_s, 1e-3)))
    run = graph_run_factory("--duration", str(duration), "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    impostor = Stranger(domain, ("pen_controller",))
    try:
        code = run.wait(timeout=budget.run(duration))
    finally:
        impostor.close()
    s = json.loads((out / "summary.json").read_text())
    if s["samples"] == 0:
        assert code == 1, run.output
        assert s["fault"].startswith("refused to step: 2 nodes named /pen_controller publish the commands"), s
        assert set(s["exit_codes"].values()) == {0}, (s["exit_codes"], s.get("killed"))
    else:
        # DDS told the impostor's name only after pen_sim pinned the run's controller (a busy machine):
        # then it is never obeyed, and reported
        assert code == 0 and s["fault"] is None, run.output
        assert s["second_controllers"] and s["commands_foreign"] > 0, s


@pytest.mark.parametrize("executor", ["events", "single"])
def test_each_message_comes_with_its_publisher_s_gid(executor, budget, monkeypatch):
    """pen_common.ros.identified on real rclpy: two participants publish on one topic; every message is
    delivered intact, in order per publisher, with the GID the DDS graph names for its publisher."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from pen_common.ros.identified import IdentifiedSubscription, gid_hex
    from pen_hand.ros.domain import reserve_domain_id

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    topic, n = "/identified_probe", 50
    with reserve_domain_id() as reservation:
        contexts = [Context(), Context()]
        for ctx in contexts:
            rclpy.init(context=ctx, domain_id=reservation.domain)
        try:
            listener = rclpy.create_node("listener", context=contexts[0])
            got: list[tuple[str, int]] = []
            sub = IdentifiedSubscription(
                listener, JointState, topic, QoSProfile(depth=1000), lambda m, g: got.append((g, m.header.stamp.sec))
            )
            if executor == "events":
                from rclpy.experimental import EventsExecutor

                ex = EventsExecutor(context=contexts[0])
            else:
                from rclpy.executors import SingleThreadedExecutor

                ex = SingleThreadedExecutor(context=contexts[0])
            ex.add_node(listener)
            talkers = [rclpy.create_node(f"talker_{i}", context=ctx) for i, ctx in enumerate(contexts)]
            pubs = [t.create_publisher(JointState, topic, QoSProfile(depth=1000)) for t in talkers]
            deadline = time.monotonic() + budget.probe(10.0)
            while sub.get_publisher_count() < 2 or any(p.get_subscription_count() < 1 for p in pubs):
                assert time.monotonic() < deadline, "not matched"
                ex.spin_once(timeout_sec=0.05)
            for k in range(n):
                for i, p in enumerate(pubs):
                    msg = JointState(effort=[float(k)])
                    msg.header.stamp.sec = 1000 * i + k
                    p.publish(msg)
            while len(got) < 2 * n:
                assert time.monotonic() < deadline, f"{len(got)} of {2 * n} delivered"
                ex.spin_once(timeout_sec=0.05)
            # each talker's own participant names its own publisher at once (another's name may lag)
            named = {
                gid_hex(i.endpoint_gid): i.node_name
                for t in talkers
                for i in t.get_publishers_info_by_topic(topic)
                if i.node_name == t.get_name()
            }
            assert len(named) == 2, named
            by_node: dict[str, list[int]] = {}
            for g, sec in got:
                by_node.setdefault(named[g], []).append(sec)
            assert by_node == {"talker_0": list(range(n)), "talker_1": [1000 + k for k in range(n)]}
            sub.destroy()
        finally:
            for ctx in contexts:
                rclpy.try_shutdown(context=ctx)
