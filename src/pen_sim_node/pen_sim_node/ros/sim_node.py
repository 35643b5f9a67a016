"""``pen_sim``: the plant (study section 2) and the hand's joint servo (eq 5.1), as a ROS 2 node.

Why this file is over 300 lines: :class:`SimNode` is one node (about 385 lines): stepping, publishing and the lockstep handshake share its state.

A thin shell over :class:`pen_sim_node.core.plant.Plant`: it publishes sim time on
``/clock`` and the ground truth under ``/sim/...`` once per sensor period,
takes the effort commands from ``/hand_effort_controller/commands_stamped``
(``sensor_msgs/JointState``: the efforts [T, F, F'] and the stamp of the tick
each answers; the unstamped ros2_control twin carries the same efforts) and
reports the grasp on ``/diagnostics``.  For a viewer it publishes the robot
description and the fixed frames once (``/robot_description``, ``/tf_static``,
latched) and the moving frames and the scene's markers with every sample
(``/tf``, ``/sim/markers``; :mod:`pen_sim_node.ros.scene_msgs`).

Time (docs/model.md, "Node graph and time"):

``clock_mode: lockstep`` (default, deterministic)
    Sample k is published, then the plant advances one sensor period only
    once the command stamped t_k (the answer to sample k) has arrived; a
    command with any other stamp is counted (``commands_rejected``) and
    ignored.  A malformed, non-finite or over-limit command
    (:mod:`pen_common.core.validate`) is refused, counted
    (``commands_invalid``, part of ``commands_rejected``) and reported on
    ``/diagnostics`` (``pen_sim: refused``); if its stamp answers the
    published sample the plant still advances, on the last accepted command.  This is the per-sample sequence of docs/architecture.md step
    for step, so the graph reproduces :func:`pen_hand.core.inprocess.run` bit
    for bit.
``clock_mode: realtime``
    A wall-clock timer advances one sensor period every T_s whatever has
    arrived: the controller is asynchronous, and a command that is late holds
    the last one (counted as ``commands_held``), as a real hand would impose.
    Which arrived command is applied follows ``pen_sim.hand.command_playout``
    (:class:`pen_common.core.latency.Playout`): the newest, or (``adaptive``)
    each at its stamp plus the largest age seen lately, so that a jittered
    pipeline acts as a steady delay the controller can identify.  The age
    of the command applied at each period (plant time minus its stamp) is
    kept and reported (``command_age_ms_p50/p99/max``).

The run ends as :class:`pen_sim_node.core.schedule.RunSchedule` says for
``stop_after`` seconds of sim time (0: never), exactly where the in-process
run ends; the node then publishes a ``pen_sim: run`` status on
``/diagnostics``, waits until every subscriber has acknowledged what it
published (at most :data:`EXIT_ACK_TIMEOUT_S`, or until it is asked to stop) and exits with code 0.
It starts stepping only when its own endpoints are matched and every node in
``wait_for`` (and, with ``wait_for_recorder``, the recorder ``pen_hand``) has
announced ``<node>: graph`` on ``/diagnostics``.

Who it obeys (issue 11): each command arrives with its publisher's GID
(:class:`pen_common.ros.identified.IdentifiedSubscription`); at start-up the
simulator pins the one DDS participant whose node the graph names
``/pen_controller`` and from then on obeys only its publishers
(:class:`pen_common.core.sources.CommandSources`): anyone else's command, valid
and stamped for the current sample or not, is ignored and counted
(``commands_foreign``); a second ``/pen_controller`` is reported
(``second_controllers``).  A node or participant that is not the run's, on the
domain when the graph connects, makes it refuse to step (a fault naming them)
when ``allow_foreign`` is false (``pen-hand run``'s default); two
``/pen_controller`` nodes always do.  One simulator per run: a ``pen_sim`` that finds another node
named ``/pen_sim`` on the domain before it has stepped refuses to run (an error naming it, exit 1,
nothing published on ``/diagnostics``, which the run's own simulator owns); one already stepping
warns and reports it (``second_simulators``).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration

from pen_common.core.latency import Playout
from pen_common.core.records import Command
from pen_common.core.sources import CommandSources, Publisher, participant_of, strangers
from pen_common.core.timebase import command_age_summary
from pen_common.core.validate import InvalidMessage
from pen_common.ros import graph
from pen_common.ros.command_msgs import command_from_stamped
from pen_common.ros.identified import IdentifiedSubscription, gid_hex
from pen_common.ros.node_shell import ShellNode, message_class, qos_profile, steady_clock
from pen_common.ros.senders import publishers_on
from pen_common.ros.spin import spin, stop_requested
from pen_sim_node.core import kernel
from pen_sim_node.core.plant import Plant, PlantFault
from pen_sim_node.core.schedule import RunSchedule
from pen_sim_node.ros.scene_msgs import SceneMessages, description_message, static_tf_message
from pen_sim_node.ros.truth_msgs import TruthMessages, grasp_diagnostics, run_diagnostics

MODES = ("lockstep", "realtime")
#: a command publisher the graph has not named is looked up again at most this often [s]
GRAPH_ASK_EVERY_S = 0.5
#: the name rclpy gives an endpoint's node until DDS has told it
UNKNOWN = "_NODE_NAME_UNKNOWN_"
#: at the end of the run, wait at most this long for the subscribers to acknowledge every message
EXIT_ACK_TIMEOUT_S = 30.0
#: each wait for the acknowledgements is this short (ns), so that the GIL is released between waits
ACK_POLL_NS = 5_000_000
#: the timing log's name ends so (``logs/pen_sim.timing.json``); the end-of-run report beside it ends so,
#: and the report of a node stopped before its run's end so
TIMING_SUFFIX, OUTCOME_SUFFIX, STOPPED_SUFFIX = ".timing.json", ".outcome.json", ".stopped.json"
#: how often the graph is asked for a second /pen_sim [s]
SIMULATORS_CHECK_S = 0.25


class SimNode(ShellNode):
    """The ``pen_sim`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        extra = {
            "clock_mode": (
                "lockstep",
                ParameterDescriptor(
                    description="lockstep: advance a sensor period when the command for the current one arrived "
                    "(deterministic); realtime: advance every sensor period of wall time, holding a late "
                    "command; allowed: lockstep or realtime",
                    read_only=True,
                ),
            ),
            "stop_after": (
                0.0,
                ParameterDescriptor(
                    description="end the run after this much sim time [s] (0: run until stopped); allowed: >= 0",
                    read_only=True,
                ),
            ),
            "allow_foreign": (
                True,
                ParameterDescriptor(
                    description="step even if a node or participant that is not of the run is on the domain when "
                    "the graph connects (warned); false: refuse to step (a fault naming them). Default true: a graph "
                    "started by hand or by the launch file shares the user's domain with the ros2 CLI; pen-hand run, "
                    "whose domain is reserved, sets it false unless $PEN_HAND_ALLOW_FOREIGN=1. Either way only the "
                    "pinned /pen_controller's commands are obeyed",
                    read_only=True,
                ),
            ),
            "wait_for": (
                list(graph.NODES[1:]),
                ParameterDescriptor(
                    description="nodes whose '<node>: graph' status on /diagnostics must be seen before the first step "
                    f"(with wait_for_recorder also {graph.RECORDER})",
                    read_only=True,
                ),
            ),
        }
        super().__init__(graph.SIM, extra=extra, **kwargs)
        self.mode = self.get_parameter("clock_mode").value
        if self.mode not in MODES:
            self._die(f"parameter 'clock_mode' = {self.mode!r}: allowed: lockstep or realtime")
        stop_after = float(self.get_parameter("stop_after").value)
        if not stop_after >= 0.0:
            self._die(f"parameter 'stop_after' = {stop_after!r}: allowed: >= 0 [s]")
        self.allow_foreign = bool(self.get_parameter("allow_foreign").value)
        self.wait_for = set(self.get_parameter("wait_for").value) | (
            {graph.RECORDER} if self.wait_for_recorder else set()
        )
        self.exit_code: int | None = None  # set once the run is over: pen_common.ros.spin exits with it
        self.plant = Plant(self.cfg)
        self.steps = self.plant.steps_per_sample
        period = self.cfg.world.timing.sensor_period
        self.period = period
        # as pen_hand.core.inprocess.run: samples k = 0 .. n_samples - 1 (duration x rate of them)
        self.schedule = RunSchedule.for_duration(stop_after, period)
        self.diag_every = max(1, int(round(1.0 / (graph.DIAGNOSTICS_RATE_HZ * period))))
        self.msgs = TruthMessages()
        self.make_publishers()
        self.diag = self.diagnostics_publisher()
        self.publish_list = [(self.pubs[name], msg) for name, msg in self.msgs.by_topic.items()]
        # what a viewer needs (docs/guide.md, "Viewers"): the description and the fixed frames once (latched, when the
        # graph starts: a simulator that refuses to run publishes nothing), the moving frames and the markers
        # with every sample (pen_sim_node.ros.scene_msgs)
        self.scene = SceneMessages(self.cfg)
        # each command with its publisher's GID: only the pinned /pen_controller's are obeyed (issue 11)
        self.sources = CommandSources("/" + graph.CONTROLLER)
        self.subs[graph.STAMPED_COMMAND_TOPIC] = IdentifiedSubscription(
            self,
            message_class(graph.TOPIC[graph.STAMPED_COMMAND_TOPIC].type),
            graph.STAMPED_COMMAND_TOPIC,
            qos_profile(graph.reader_qos(graph.TOPIC[graph.STAMPED_COMMAND_TOPIC].qos)),
            self.on_identified_command,
            on_error=lambda reason: self.refuse(graph.STAMPED_COMMAND_TOPIC, reason),
        )
        self.foreign_at_start: list[str] = []
        self._graph_asked = -math.inf
        self._not_pinned_said = ""
        self.ready_nodes: set[str] = set()
        # each announcement with its sender: only node X's own participant may say "X: graph"
        self._ready_sub = IdentifiedSubscription(
            self,
            DiagnosticArray,
            graph.DIAGNOSTICS_TOPIC,
            qos_profile(graph.TOPIC[graph.DIAGNOSTICS_TOPIC].qos),
            self.on_diagnostics,
        )
        self.k = 0
        self.published = 0
        self.sample_t_ns = 0
        self.done = False
        self.lost_reason = None
        self.t_lost = None
        self.fault = None
        self.commands_received = 0
        self.commands_held = 0
        self.commands_rejected = 0
        self.commands_invalid = 0  # of the rejected: malformed, non-finite or beyond the effort limit
        hand = self.cfg.sim.hand
        self.effort_limits = (hand.effort_limit.wrist, hand.effort_limit.finger, hand.effort_limit.finger)
        window = max(1, int(round(hand.command_playout_window / period)))
        # the wire's own jitter (real time): the same playout rule as the simulated motor channel's
        self.wire: Playout[Command] = Playout(
            hand.command_playout,
            window,
            initial=Command(0.0, 0.0, 0.0, 0),
            quantile=hand.command_playout_quantile,
            minimum=int(round(hand.realtime_playout_min / period)),
        )
        self.period_ns = int(round(period * 1e9))
        self._start_timer = self.create_timer(0.02, self.try_start, clock=steady_clock())
        self.get_logger().info(f"endpoints created: waiting for {sorted(self.wait_for)} to announce")
        self._rt_timer = None
        self.second_simulators = 0  # other nodes named /pen_sim seen on the domain (one simulator per run)
        self._sims_timer = self.create_timer(SIMULATORS_CHECK_S, self.check_one_simulator, clock=steady_clock())

    # ---------------------------------------------------------------- start
    def on_diagnostics(self, msg: DiagnosticArray, gid: str) -> None:
        """A node's "<node>: graph" announcement counts only when the DDS graph names its sender's
        participant as that node (a stranger cannot start the run early by announcing for one)."""
        suffix = ": " + graph.READY_STATUS
        names = [s.name[: -len(suffix)] for s in msg.status if s.name.endswith(suffix)]
        if not names:
            return
        senders = self.gate.senders
        part = participant_of(gid)
        if part not in senders.names:  # not named yet: ask the graph (the announcements repeat)
            senders.update(publishers_on(self, graph.DIAGNOSTICS_TOPIC))
        for name in names:
            if senders.names.get(part) == "/" + name:
                self.ready_nodes.add(name)

    def command_publishers(self) -> list[Publisher]:
        """The publishers of the stamped commands as the DDS graph names them now (none if the query fails)."""
        try:
            infos = self.get_publishers_info_by_topic(graph.STAMPED_COMMAND_TOPIC)
        except Exception:
            return []
        return [Publisher(_full_name(i), gid_hex(i.endpoint_gid)) for i in infos]

    def domain_strangers(self) -> list[str] | None:
        """Who is on the domain that is not the run's (None while one of the run's own is not yet named)."""
        ours = {"/" + n for n in (*graph.NODES, graph.RECORDER)}
        try:
            names = [
                f"{ns.rstrip('/')}/{n}" for n, ns in self.get_node_names_and_namespaces() if not n.startswith(UNKNOWN)
            ]
        except Exception:
            return None
        if not {"/" + n for n in self.wait_for} <= set(names):
            return None
        endpoints = []
        for topic in graph.TOPIC:
            for query in (self.get_publishers_info_by_topic, self.get_subscriptions_info_by_topic):
                try:
                    infos = query(topic)
                except Exception:
                    continue
                endpoints += [Publisher(_full_name(i), gid_hex(i.endpoint_gid)) for i in infos]
        return strangers(names, endpoints, ours, named_first={"/" + n for n in (*self.wait_for, graph.SIM)})

    def check_one_simulator(self) -> None:
        """One simulator per run: refuse to run (before the first step) or report (after) another ``/pen_sim``."""
        try:
            n = sum(1 for name, ns in self.get_node_names_and_namespaces() if name == graph.SIM and ns in ("/", ""))
        except Exception:
            return
        if n < 2 or n - 1 <= self.second_simulators:
            return
        self.second_simulators = n - 1
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        if not self.started and not self.done:
            self.fault = (
                f"refused to run: {n} nodes named /{graph.SIM} on ROS_DOMAIN_ID {domain}; one simulator per run "
                "(stop the other, or start this graph on another ROS_DOMAIN_ID)"
            )
            self.get_logger().error(self.fault)
            self.done = True
            self.exit_code = 1  # nothing published on /diagnostics: a run's end there is its own simulator's
            return
        self.get_logger().warning(
            f"a second node named /{graph.SIM} joined ROS_DOMAIN_ID {domain}: it refuses to step "
            "(one simulator per run); reported as second_simulators"
        )

    def say_not_started(self, why: str) -> None:
        if why != self._not_pinned_said:
            self._not_pinned_said = why
            self.get_logger().info(f"not stepping yet: {why}")

    def try_start(self) -> None:
        if self.unmatched() or not self.wait_for <= self.ready_nodes:
            return
        found = self.domain_strangers()
        if found is None:
            self.say_not_started("a node of the run is not yet named by the DDS graph")
            return
        why = self.sources.pin(self.command_publishers())
        if why is not None and why.startswith("no publisher"):
            self.say_not_started(why)
            return
        self.destroy_timer(self._start_timer)
        self._ready_sub.destroy()
        self.foreign_at_start = found
        refuse = None
        if why is not None:
            refuse = f"refused to step: {why}; which is the run's cannot be told"
        elif found and not self.allow_foreign:
            refuse = (
                f"refused to step: not of this run but on its ROS_DOMAIN_ID at start-up: {', '.join(found)} "
                f"(a stranger, or the ros2 CLI: stop it, e.g. 'ros2 daemon stop', or allow it with "
                f"PEN_HAND_ALLOW_FOREIGN=1 / -p allow_foreign:=true)"
            )
        if refuse is not None:
            self.get_logger().error(refuse)
            self.fault = refuse
            self.finish()
            return
        if found:
            self.get_logger().warning(f"not of this run but on its domain (allowed): {', '.join(found)}")
        self.started = True
        self.pubs[graph.DESCRIPTION_TOPIC].publish(description_message(self.cfg))
        self.pubs[graph.TF_STATIC_TOPIC].publish(static_tf_message())
        self.get_logger().info(f"graph connected; stepping ({self.mode})")
        self.publish_sample()
        if self.mode == "realtime":
            self._rt_timer = self.create_timer(self.period, self.on_wall_tick, clock=steady_clock())

    # -------------------------------------------------------------- stepping
    def on_identified_command(self, msg, gid: str) -> None:
        """A command and its publisher's GID: checked from anyone, obeyed only from the pinned ``/pen_controller``.

        A malformed one is refused and counted (``commands_invalid``) whoever sent it, but only the
        pinned controller's answer to the published sample still advances it (on the held command);
        a valid one from anyone else is ignored and counted (``commands_foreign``)."""
        self.commands_received += 1
        obeys = self.sources.obeys(gid)
        if obeys is None:  # a publisher of the pinned participant not yet named: ask the graph once
            self.sources.update(self.command_publishers())
            obeys = self.sources.obeys(gid) is True
        if not obeys and self.sources.pinned is not None and not self.sources.names.get(gid):
            if time.monotonic() - self._graph_asked > GRAPH_ASK_EVERY_S:
                # a publisher the graph has not named (yet): ask again, at most this often
                self._graph_asked = time.monotonic()
                self.sources.update(self.command_publishers())
        who = self.sources.describe(gid)
        try:
            command = command_from_stamped(msg, self.effort_limits)
        except InvalidMessage as exc:
            # malformed, non-finite or beyond the hand's limit (pen_common.core.validate): refused, counted,
            # reported; in lockstep the controller's answer to the published sample still advances it, on the
            # held command
            self.commands_rejected += 1
            self.commands_invalid += 1
            self.refuse(graph.STAMPED_COMMAND_TOPIC, str(exc), who)
            stamp = msg.header.stamp
            answers = (int(stamp.sec), int(stamp.nanosec)) == divmod(self.sample_t_ns, 1_000_000_000)
            if obeys and self.mode == "lockstep" and self.started and not self.done and answers:
                self.step(self.plant.last_sent.answering(self.sample_t_ns))
            return
        if not obeys:
            if self.sources.pinned is None:
                return  # not started: nothing is obeyed yet
            self.commands_rejected += 1  # commands_foreign is part of commands_rejected, as commands_invalid is
            self.sources.count_foreign(gid)
            self.refuse(graph.STAMPED_COMMAND_TOPIC, f"not from the run's {self.sources.expected}: ignored", who)
            return
        self.on_command(command)

    def on_command(self, command: Command) -> None:
        """A valid command of the run's controller."""
        self.timing.mark(command.t_ns, "command_in")
        if self.mode == "lockstep":
            if not self.started or self.done:
                return
            if command.t_ns != self.sample_t_ns:
                # not the answer to the sample this simulator published
                self.commands_rejected += 1
                self.get_logger().warning(
                    f"command stamped {command.t_ns} ns does not answer the sample at {self.sample_t_ns} ns: ignored",
                    throttle_duration_sec=1.0,
                )
                return
            self.step(command)
        else:
            sent = int(round(command.t_ns / self.period_ns))
            self.wire.offer(command, min(sent, self.k), self.k)

    def on_wall_tick(self) -> None:
        if self.done:
            self.destroy_timer(self._rt_timer)
            return
        command, new = self.wire.take(self.k)
        if not new:
            self.commands_held += 1  # no command due for this period: hold the last one
        self.step(command)

    def step(self, command: Command) -> None:
        """Steps 5 and 1 of the per-sample sequence: apply, advance, publish (RunSchedule decides the end)."""
        if not self.schedule.advance_after_sample(self.lost_reason):
            self.finish()
            return
        self.plant.set_command(command)
        self.timing.mark(self.plant.applied_command.t_ns, "command_applied")
        try:
            self.plant.advance(self.steps)
        except PlantFault as exc:
            self.fault = str(exc)
            self.finish()
            return
        self.k += 1
        self.lost_reason = self.plant.lost_reason()
        if self.lost_reason is not None:
            self.t_lost = self.plant.t
        if not self.schedule.sample_after_advance(self.k):
            self.finish()
            return
        self.publish_sample()

    def publish_sample(self) -> None:
        truth = self.plant.truth()
        self.sample_t_ns = truth.t_ns
        self.msgs.fill(truth)
        for pub, msg in self.publish_list:
            pub.publish(msg)
        for name, msg in self.scene.fill(truth, self.lost_reason is not None).items():
            self.pubs[name].publish(msg)
        self.published += 1
        self.timing.mark(truth.t_ns, "out")
        if self.k % self.diag_every == 0 or self.lost_reason is not None:
            # the clock mode too: a bag cut before the run's end (no final word) still says how it was paced
            extra = {"commands_held": self.held(), "clock_mode": self.mode}
            self.diag.publish(grasp_diagnostics(truth, self.lost_reason, extra))

    def held(self) -> int:
        """Periods with no new command: late on the wire (real time) or not yet through the motor delay."""
        return self.commands_held + self.plant.command_line.held

    def finish(self) -> None:
        self.done = True
        if self.sources.pinned is not None:
            self.sources.update(self.command_publishers())  # a last look for a second pen_controller
        outcome = self.report()
        self.write_outcome(outcome)
        self.diag.publish(run_diagnostics(self.plant.t_ns, outcome))
        self.get_logger().info(f"run over: {outcome}")
        self.exit_when_delivered()

    def report(self) -> dict:
        """The end-of-run report's values: what ran, how it ended, and every command counted."""
        return {
            "samples": self.published,
            "t_end": self.plant.t,
            "pen_lost": self.lost_reason is not None,
            "t_lost": self.t_lost,
            "lost_reason": self.lost_reason,
            "fault": self.fault,
            "commands_received": self.commands_received,
            "commands_rejected": self.commands_rejected,
            "commands_invalid": self.commands_invalid,
            "commands_foreign": self.sources.commands_foreign,
            "foreign_command_publishers": dict(self.sources.foreign),
            "second_controllers": self.sources.second_nodes(),
            "second_simulators": self.second_simulators,
            "foreign_at_start": self.foreign_at_start,
            "clock_mode": self.mode,
            **command_age_summary(self.plant.command_ages_ns, self.held()),
        }

    def write_stopped_report(self, stopped_by: str) -> None:
        """When asked to stop before its run's end (``stopped_by``: the signal, SIGINT for Ctrl-C, a
        ``--keep-alive`` run's end or the orchestrator stopping the graph after another node failed; or the
        ROS context shut down): the end-of-run report so far, ``stopped`` saying why, as
        ``<node>.stopped.json`` beside the timing log, so that the run's summary still has its counts.
        Called by :func:`pen_common.ros.spin.spin` as the node stops (not after a crash).  Not the
        end-of-run report: it does not say the run is over."""
        if self.done:
            return
        if self.sources.pinned is not None:
            try:
                self.sources.update(self.command_publishers())  # the last look that finish() takes too
            except Exception as exc:  # the context already shut down: the counts so far
                self.get_logger().warning(f"no last look for a second pen_controller: {exc!r}")
        report = {**self.report(), "stopped": f"{stopped_by} before the run's end"}
        self.write_outcome(report, STOPPED_SUFFIX)

    def write_outcome(self, outcome: dict, suffix: str = OUTCOME_SUFFIX) -> None:
        """The end-of-run report as a file of its own, beside the timing log (``<node>.outcome.json``; none
        without a timing log): the run's outcome even for a recorder that missed the final word (real time,
        a recorder that fell behind). Written whole or not at all; a failed write (a full disk) is logged."""
        if not self.timing_log or not self.timing_log.endswith(TIMING_SUFFIX):
            return
        path = Path(self.timing_log[: -len(TIMING_SUFFIX)] + suffix)
        tmp = path.with_name(path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(outcome, default=str) + "\n")
            tmp.replace(path)
        except OSError as exc:
            self.get_logger().warning(f"could not write {path}: {exc}")
            tmp.unlink(missing_ok=True)

    def exit_when_delivered(self) -> None:
        """Wait until every subscriber has every message (reliable QoS), or the process is asked to stop, and let
        ``spin`` exit 0.  The orchestrator asks once its recorder has every message, or has waited for them as
        long as it will (the drain's limits: ``pen_hand.ros.watchdog.end_wait_over``); what was not acknowledged
        by then is said."""
        deadline = time.monotonic() + EXIT_ACK_TIMEOUT_S
        for pub in [*self.pubs.values(), self.diag]:
            acked = _acked_by(pub, deadline)
            if acked is None:
                self.get_logger().info(f"{pub.topic_name}: asked to stop before every subscriber acknowledged: exiting")
                break
            if not acked:
                self.get_logger().warning(f"{pub.topic_name}: not acknowledged by every subscriber; exiting anyway")
                break
        self.exit_code = 0

    def destroy_node(self) -> None:
        self._ready_sub.destroy()  # the taking threads first (idempotent)
        sub = self.subs.get(graph.STAMPED_COMMAND_TOPIC)
        if sub is not None:
            sub.destroy()
        super().destroy_node()


def _acked_by(pub, deadline: float) -> bool | None:
    """Whether every subscriber acknowledged ``pub``'s messages before ``deadline`` (monotonic s); None
    when the process was asked to stop first.

    Polled in short waits: rclpy's ``wait_for_all_acked`` holds the GIL while it blocks (0.8-2.1 s at
    a run's end were measured), which would stop this process's other threads (the taking threads,
    the stall probe) for the whole wait."""
    while True:
        if pub.wait_for_all_acked(Duration(nanoseconds=ACK_POLL_NS)):
            return True
        if stop_requested():
            return None
        if time.monotonic() >= deadline:
            return False
        time.sleep(ACK_POLL_NS * 1e-9)


def _full_name(info) -> str:
    """``/ns/name`` of an endpoint's node ("" while DDS has not told it)."""
    if info.node_name.startswith(UNKNOWN):
        return ""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


def main(args=None) -> int:
    """``ros2 run pen_sim_node pen_sim``: the plant's kernel loaded (or compiled, announced) first."""
    return spin(SimNode, args, warm_up=(kernel.warm_up,), name=graph.SIM)


if __name__ == "__main__":
    sys.exit(main())
