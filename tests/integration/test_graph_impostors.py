"""A stranger's *valid-looking* messages, pre-stamped for the samples to come, on the graph's own topics
(issue 22, item 8), with real rclpy participants on the run's own domain.

Every consumer accepts a topic's messages from the publisher the topic table names only (its DDS
participant, pinned by name before the graph starts: :mod:`pen_common.ros.senders`), and the recorder
writes a stranger's messages to channels of their own, which the bag reader leaves out
(:func:`pen_hand.ros.bag.read_sourced_messages`).  So a stranger answering every ``/clock`` tick with a
burst of near-future estimates and joint states, and a fake "run over" of ``pen_sim`` on
``/diagnostics``, change nothing: the lockstep trajectory is the in-process run's bit for bit, the run
ends at its duration, and the stranger's messages are counted per topic and sender in summary.json.

All traffic is on loopback and bounded (:data:`MAX_SENT` messages)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from .conftest import LONG_RUN, BackgroundSpin, call_service

pytestmark = [pytest.mark.integration, pytest.mark.slow]

DURATION = 4.0
#: the stranger sends at most this many messages in all
MAX_SENT = 20000
#: each /clock tick is answered with messages stamped this many samples ahead (1 .. BURST)
BURST = 20
#: the topics the stranger publishes on, besides /diagnostics
TARGETS = ("/pen/pose_estimate", "/pen/estimate_status", "/joint_states", "/sim/contacts")


class PreStamper(BackgroundSpin):
    """A node in a participant of its own that answers each ``/clock`` tick t with valid-looking messages
    stamped t + k T_s (k = 1 .. BURST) on :data:`TARGETS`, and a fake end of the run on /diagnostics."""

    def __init__(self, domain: int):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        from geometry_msgs.msg import PoseStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        from pen_common.core.records import JOINT_NAMES
        from pen_common.ros import graph
        from pen_common.ros.node_shell import qos_profile
        from pen_sim_node.ros.truth_msgs import run_diagnostics

        self.rclpy = rclpy
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.sent = 0
        self.node = node = rclpy.create_node("stranger", context=self.ctx)
        types = {
            "/pen/pose_estimate": PoseStamped,
            "/pen/estimate_status": DiagnosticArray,
            "/joint_states": JointState,
            "/sim/contacts": JointState,
            graph.DIAGNOSTICS_TOPIC: DiagnosticArray,
        }
        self.pubs = {t: node.create_publisher(c, t, qos_profile(graph.TOPIC[t].qos)) for t, c in types.items()}
        n_contact = 2 * len(graph.SIM_CONTACT_ENTRIES)
        period_ns = 10_000_000

        def message(topic: str, t_ns: int):
            if topic == "/pen/pose_estimate":
                m = PoseStamped()
                m.pose.position.x, m.pose.orientation.w = 0.05, 1.0
            elif topic == "/pen/estimate_status":  # keys missing: what once killed pen_controller
                m = DiagnosticArray(status=[DiagnosticStatus(name="pen_estimator", values=[KeyValue(key="x")])])
            elif topic == "/joint_states":
                m = JointState(name=list(JOINT_NAMES), position=[0.3] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
            else:
                m = JointState(position=[0.0] * n_contact, velocity=[0.0] * n_contact, effort=[0.0] * n_contact)
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            return m

        def answer(clock) -> None:
            if self.sent >= MAX_SENT:
                return
            t = clock.clock.sec * 1_000_000_000 + clock.clock.nanosec
            for k in range(1, BURST + 1):
                for topic in TARGETS:
                    self.pubs[topic].publish(message(topic, t + k * period_ns))
                    self.sent += 1
            # pen_sim's final word, from the stranger: the run must not end on it
            fake = run_diagnostics(
                t,
                {
                    "samples": t // period_ns,
                    "pen_lost": True,
                    "t_lost": t * 1e-9,
                    "lost_reason": "a stranger says so",
                    "clock_mode": "lockstep",
                },
            )
            self.pubs[graph.DIAGNOSTICS_TOPIC].publish(fake)
            self.sent += 1

        node.create_subscription(Clock, graph.CLOCK_TOPIC, answer, 100)
        self.executor.add_node(node)
        self.start_spinning()


def test_pre_stamped_messages_and_a_fake_end_from_a_stranger_change_nothing(graph_run_factory, budget, tmp_path):
    from pen_common.ros import graph
    from pen_hand.core import inprocess
    from pen_hand.ros import bag
    from pen_hand.ros.recorder import STRANGER_MESSAGES_WRITTEN

    out = tmp_path / "impostor"
    run = graph_run_factory("--duration", str(DURATION), "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    stranger = PreStamper(domain)
    try:
        code = run.wait(timeout=budget.run(DURATION))
    finally:
        stranger.close()
    assert code == 0, run.output
    s = json.loads((out / "summary.json").read_text())
    n = int(round(DURATION * 100))
    # not ended by the stranger's "run over", nothing lost, nothing faked
    assert s["samples"] == n and not s["pen_lost"] and s["fault"] is None, s
    assert stranger.sent > 100, f"the stranger was hardly heard ({stranger.sent} sent): the test proves little"
    # the stranger's messages are in the bag, counted per topic and sender, and never used
    foreign = s["messages_foreign"]
    heard = [t for t in (*TARGETS, "/diagnostics") if t in foreign]
    assert len(heard) >= 3, foreign
    for topic in heard:
        assert all("participant " in who for who in foreign[topic]), foreign[topic]
        # the bag holds the first STRANGER_MESSAGES_WRITTEN of each sender's (its counts: all of them), besides
        # the run's own: one a sample on a per-sample topic, none lost and none taken for a stranger's
        written = sum(min(v, STRANGER_MESSAGES_WRITTEN) for v in foreign[topic].values())
        own = s["message_counts"][topic] - written
        assert own == n if graph.TOPIC[topic].per_sample else own > 0, (topic, own, written)
    # the graph is the in-process run, bit for bit, read from the bag and from the recorder's memory
    cfg = bag.load_run_config(out)
    ref = inprocess.run(cfg, record_rate_hz=None)
    traj = bag.trajectory_from_bag(out)
    assert len(traj.t) == len(ref.t) == n
    for group in ("truth", "perception", "estimate", "command"):
        for name, a in getattr(ref, group).items():
            assert np.array_equal(a, getattr(traj, group)[name], equal_nan=True), (group, name)
    assert s["q_max"] == ref.summary()["q_max"]
    again = bag.summary_from_bag(out)
    for key in ("q_max", "samples", "messages_foreign", "messages_refused"):
        assert again[key] == s[key], key


#: the live reference change: the amplitude the test sets while the run goes on [rad]
LIVE_AMPLITUDE = 0.35
#: the run is cut once this many references were heard after the change (at most as many samples)
AFTER_CHANGE = 30


def test_a_live_reference_change_is_recorded_from_the_wire(graph_run_factory, budget, tmp_path):
    """``ros2 param set /pen_controller reference.amplitude`` mid-run: the trajectory's q_r is the one the
    controller sent on /pen/reference, the start-up amplitude before the change and the new one after."""

    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from pen_common.ros import graph
    from pen_controller_node.core.select import make_controller
    from pen_hand.core.trajectory import Trajectory
    from pen_hand.ros import bag

    out = tmp_path / "live"
    # a long run, cut (Ctrl-C) once the controller has sent references after the change for a while
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out), env={"PEN_HAND_ALLOW_FOREIGN": "1"})
    domain = run.domain_id(timeout=budget.connect())
    run.wait_for("graph connected", timeout=budget.connect())
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("user", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        heard = []  # /pen/reference from the controller, whose service answers: matched with it
        node.create_subscription(JointState, graph.REFERENCE_TOPIC, heard.append, 1000)
        client = node.create_client(SetParameters, "/pen_controller/set_parameters")
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=LIVE_AMPLITUDE)
        request = SetParameters.Request(parameters=[Parameter(name="reference.amplitude", value=value)])
        spin = lambda t: executor.spin_once(timeout_sec=t)  # noqa: E731
        result = call_service(spin, client, request, budget.probe(10.0)).results[0]
        assert result is not None and result.successful, result
        heard.clear()
        deadline = time.monotonic() + budget.probe(20.0)
        while len(heard) < AFTER_CHANGE and run.proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert len(heard) >= AFTER_CHANGE, f"{len(heard)} references heard after the change"
        code = run.interrupt(timeout=budget.run())
    finally:
        rclpy.try_shutdown(context=ctx)
    assert code == 130, run.output
    cfg = bag.load_run_config(out)
    before = make_controller(cfg).reference
    after = make_controller(cfg.with_overrides({"reference.amplitude": LIVE_AMPLITUDE})).reference
    for traj in (bag.trajectory_from_bag(out), Trajectory.load(out / "trajectory.npz")):
        q_r, t_s = traj.reference["q_r"][:-1], traj.t[:-1]  # the last sample the cut may have left unanswered
        old = [abs(q - before(t)[0]) < 1e-12 for t, q in zip(t_s, q_r)]
        new = [abs(q - after(t)[0]) < 1e-12 for t, q in zip(t_s, q_r)]
        assert all(o or n for o, n in zip(old, new)), "a q_r that is neither amplitude's"
        # the start-up amplitude first, the live one from the change on (sin(ωt) = 0 fits both)
        changed = next(k for k, (o, n) in enumerate(zip(old, new)) if n and not o)
        assert 0 < changed < len(q_r) - 1 and all(new[changed:]) and all(old[:changed]), changed
