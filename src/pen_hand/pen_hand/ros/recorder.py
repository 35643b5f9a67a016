"""``pen_hand``: the recorder node, streaming every topic of the graph to a rosbag2 bag.

Why this file is over 300 lines: :class:`Recorder` is one node: raw subscriptions, the bag writer, sim-time
stamps, its status to the orchestrator and the end of the run share its state; split, each part would reach
into the others.

Subscribes to every topic of :data:`pen_common.ros.graph.TOPICS` (and ROS's own
``/rosout`` and ``/parameter_events``) with rclpy *raw*
subscriptions (the CDR bytes as they arrived, never deserialised and
re-serialised) and writes them with ``rosbags`` into a rosbag2 bag (MCAP
storage, metadata version 9, what ``ros2 bag`` of Jazzy writes and reads).  A
message's bag timestamp (log time) is sim time, as ``ros2 bag record
--use-sim-time`` stores it: the latest ``/clock`` received (0 before the first;
never going back, so the bag's order is the order received), so that in a
lockstep run a plot over log time is a plot over simulated time; a message stamped
ahead of it (a recorder that fell behind took one topic's backlog before ``/clock``'s)
is logged at its own stamp instead, so it still follows its sample's ``/clock`` when read back.  Its wall-clock
receive time is the MCAP message's ``publish_time`` (the summary's receive-time
figures read it back), and the two that ``wall_s`` is measured between go into
the bag's custom data (:meth:`Recorder.wall_clock`).

Nothing is kept in memory but the pending chunk of the bag (at most
:data:`~pen_hand.ros.bag_writer.FLUSH_PERIOD_S` of messages, or 1 MiB) and counts: the pending
chunk goes to the file at least every :data:`~pen_hand.ros.bag_writer.FLUSH_PERIOD_S`
(:mod:`pen_hand.ros.bag_writer`), so a crash of its process loses at most the last
:data:`~pen_hand.ros.bag_writer.LOSS_WINDOW_S` and ``pen-hand bag repair`` restores the rest.
A write that fails (a full disk) ends the recording: :attr:`Recorder.write_error` says it in
one line (path, error, free space), the bag is cut back to its last complete chunk and closed
if its index fits.

Who sent each message (issue 11): every subscription takes its messages with the publisher's GID
(:mod:`pen_common.ros.senders`).  The expected publisher's (the topic table's node, pinned by name
from the DDS graph before the recorder announces itself) go to the topic's channel of the bag; a
stranger's go to a channel of their own per topic and sender (at most
:data:`~pen_common.core.sources.MAX_SENDERS`, then one for the rest), marked in the MCAP channel's
metadata (:data:`pen_hand.ros.bag.SENDER_KEY`), so the bag reader keeps them out of the
trajectory; the first :data:`STRANGER_MESSAGES_WRITTEN` of each channel are written, the rest counted
undecoded by the taking thread (a flood costs the recorder no write).  A stranger's message never
moves the log time, counts as a sample (:attr:`Recorder.counts`), ends the run or reaches the live view; it is counted per topic and sender (:attr:`Recorder.foreign`,
also in the bag's custom data).  The nodes on the domain that are not the run's are watched here too
(:mod:`pen_hand.ros.strangers`).

``pen-hand run`` starts it as a process of its own, like the four nodes and with their priority
(:mod:`pen_hand.ros.live_graph`): ``python -m pen_hand.ros.recorder --ros-args --params-file
<run>/config.yaml -p out:=<run>/bag -p stop_at_end:=false -p report:=<run>/recording.json``, with
``$PEN_HAND_RECORDER_STATUS_FD`` (:data:`STATUS_FD_ENV`) the write end of a pipe on which it sends
its state (:meth:`Recorder.status`: counts, the simulator's final word, a failed write, strangers)
every :data:`STATUS_PERIOD_S`, one JSON line each, never blocking (a line the orchestrator does not
read in time is dropped; the next one says everything again). ``foxglove_port`` (>= 0) makes it
serve the live view too (:mod:`pen_hand.ros.foxglove_bridge`: it forwards what it receives).

The bag is complete in lockstep (every stage answers every sample and the recorder is a reliable
subscriber with 10 s of history; a missing message fails the run) and best effort in real time, as
rosbag2's is: a recorder that falls behind loses messages, which are counted
(:meth:`Recorder.dropped`, per topic: by the run's publishers' sequence numbers, and for the simulator's
per-sample topics against its own sample count too), and the
run's outcome is the simulator's own report.  On :meth:`close` it writes the end-of-recording report
(``report``: :meth:`Recorder.status` with ``closed`` true) beside the bag.

The same node is an executable of its own for a graph started by hand or by
the launch file::

    ros2 run pen_hand pen_recorder --ros-args --params-file config/pen_hand.yaml -p out:=DIR

(``.venv/bin/pen_recorder`` in the venv).  Parameters: ``out``, the bag folder
to create (must not exist; empty: ``pen_hand_bag_<time>`` in the working
directory), ``report`` (empty: none), ``foxglove_port`` (-1: none) and ``stop_at_end`` (default true):
once the simulator has reported the end of the run and the bag holds every sample
(:func:`pen_hand.ros.watchdog.end_wait_over`), close the bag and exit, 0 when
the bag is complete (or, in real time, misses only what a lagging recorder dropped), 1 when a lockstep
bag misses messages.  Start the other nodes with ``-p wait_for_recorder:=true`` so that none publishes
before the recorder listens.  ``pen-hand run`` passes ``stop_at_end:=false`` (it ends the run itself).
"""

from __future__ import annotations

import json
import os
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.logging import LoggingSeverity
from rclpy.serialization import deserialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_typestore

from pen_common.core.sources import OTHER_SENDERS, participant_of, sender_slot
from pen_common.ros import graph
from pen_common.ros.identified import Skipped, sequence_gaps
from pen_common.ros.node_shell import ShellNode, message_class, qos_profile, steady_clock
from pen_common.ros.perception_msgs import parse_value
from pen_common.ros.spin import spin
from pen_hand.core.diskspace import write_error_line
from pen_hand.ros.bag import EXPECTED, FOREIGN_KEY, PUBLISHERS_KEY, STRANGER, WALL_KEYS, sender_metadata
from pen_hand.ros.bag_writer import BAG_VERSION, FLUSH_PERIOD_S, BagWriter
from pen_hand.ros.recorder_link import STATUS_FD_ENV, fewer_than_samples, merge_dropped
from pen_hand.ros.strangers import StrangerWatch
from pen_hand.ros.watchdog import end_wait_over

#: how often the stand-alone recorder looks whether the run is over [s]
END_CHECK_PERIOD_S: Final = 0.1
#: how often the recorder sends its state on that pipe [s] (the orchestrator looks every 50 ms)
STATUS_PERIOD_S: Final = 0.05
#: how often the domain is searched for nodes that are not the run's [s]
STRANGER_PERIOD_S: Final = 1.0
#: a stranger's messages written to the bag per channel (topic and sender); the rest are counted only: a
#: flood written in full kept the recorder's thread seconds behind the run (the watchdog, which sees through
#: the recorder, then blamed an idle node: CI, 2026-12-25) and would fill the disk at the flood's rate
STRANGER_MESSAGES_WRITTEN: Final = 1000


class _StrangerChannel:
    """A stranger's bag channel: its connection, the sender it names, the messages written to it."""

    __slots__ = ("connection", "who", "written")

    def __init__(self, connection: Any, who: str):
        self.connection, self.who, self.written = connection, who, 0


def status_fd() -> int | None:
    """The status pipe's write end (:data:`STATUS_FD_ENV`, taken out of the environment), non-blocking; None
    when not started by ``pen-hand run``."""
    value = os.environ.pop(STATUS_FD_ENV, None)
    try:
        fd = int(value) if value else None
    except ValueError:
        return None
    if fd is not None:
        try:
            os.set_blocking(fd, False)
        except OSError:
            return None
    return fd


def bag_qos(q: graph.Qos) -> Qos:
    """The offered QoS of a topic as rosbag2 metadata records it."""
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST if q.history == "keep_last" else QosHistory.KEEP_ALL,
        depth=q.depth,
        reliability=QosReliability.RELIABLE if q.reliability == "reliable" else QosReliability.BEST_EFFORT,
        durability=QosDurability.VOLATILE if q.durability == "volatile" else QosDurability.TRANSIENT_LOCAL,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


def clock_ns(raw: bytes) -> int | None:
    """The time [ns] of a serialised ``rosgraph_msgs/Clock`` (CDR: a 4-byte header, then int32 sec, uint32
    nanosec); None when the bytes are not one (too short, an unknown encapsulation, sec < 0 or
    nanosec >= 1e9): such a tick is recorded as received but does not move the bag's log time."""
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    sec, nanosec = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    if sec < 0 or nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


def received_at(raw, now_ns: int) -> int:
    """The wall-clock time [ns] DDS received ``raw`` (a :class:`~pen_common.ros.identified.RawSample`), not
    the time its batch's callback runs: the receive-time figures measure the graph, not the recorder's pause;
    ``now_ns`` where the rmw gave none, or one after now."""
    received = getattr(raw, "received_ns", 0)
    return received if 0 < received <= now_ns else now_ns


class Recorder(ShellNode):
    """The ``pen_hand`` node: records every topic (see the module docstring).

    The bag folder is the ``out`` parameter; ``stop_at_end`` makes the node end
    itself after the run (``exit_code`` for :func:`pen_common.ros.spin.spin`).

    Parameters
    ----------
    quiet : bool
        Log warnings only (the orchestrator speaks for it); default: when started by ``pen-hand run``
        (a status pipe given).
    """

    #: a batch of samples per wake-up, not one: the recorder's thread woke some 10 times per sample, on
    #: the two cores the loop's four nodes need (docs/results.md, "the recorder's batches").  Each message
    #: is logged at its DDS receive time (RawSample), not when its batch is written; the pause delays the
    #: live view and the watchdog's counts (every 50 ms) by about 10 ms (up to some 50 ms on a busy
    #: machine), none while a backlog waits; the run's topics keep 10 s of history in DDS
    TAKE_PAUSE_S = 0.01

    def __init__(self, quiet: bool | None = None, **kwargs):
        self.status_fd = status_fd()
        quiet = self.status_fd is not None if quiet is None else quiet
        extra = {
            "out": (
                "",
                ParameterDescriptor(
                    description="folder of the bag to create (must not exist); empty: pen_hand_bag_<time> "
                    "in the working directory",
                    read_only=True,
                ),
            ),
            "report": (
                "",
                ParameterDescriptor(
                    description="file to write the end-of-recording report to (JSON: counts per topic, "
                    "messages dropped, strangers, the simulator's final word); empty: none",
                    read_only=True,
                ),
            ),
            "foxglove_port": (
                -1,
                ParameterDescriptor(
                    description="serve the recorded topics live over the Foxglove WebSocket protocol on "
                    "127.0.0.1 at this port (0: any free one); -1: no server",
                    read_only=True,
                ),
            ),
            "stop_at_end": (
                True,
                ParameterDescriptor(
                    description="close the bag and exit once the simulator reported the end of the run and the "
                    "bag holds every sample (exit code 1 if it misses messages); pen-hand run sets false",
                    read_only=True,
                ),
            ),
        }
        super().__init__(graph.RECORDER, extra=extra, **kwargs)
        self.quiet = quiet
        if quiet:
            self.get_logger().set_level(LoggingSeverity.WARN)
        self.closed = True  # until the writer is open
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        bag_path = Path(str(self.get_parameter("out").value) or time.strftime("pen_hand_bag_%Y_%m_%d-%H_%M_%S"))
        self.bag_path = bag_path
        try:
            self.writer = BagWriter(bag_path, version=BAG_VERSION)
            self.writer.open()
        except Exception as exc:  # rosbags' WriterError: the folder exists, or cannot be created
            self._die(f"parameter 'out' = {str(bag_path)!r}: {exc}")
        self.closed = False
        self._reported = False
        #: one line (path, error, free space) once a write of the bag failed; the recording then stops
        self.write_error: str | None = None
        #: after a failed write: True when the bag was closed readable, False when it needs ``bag repair``
        self.bag_closed: bool | None = None
        self._flushed_ns = time.time_ns()
        self.exit_code: int | None = None
        self._end_seen: float | None = None
        #: log time of the next message written [ns]: the latest /clock received (0 before the first)
        self.log_ns = 0
        #: called with (topic, receive time [ns], CDR bytes) for every message recorded (--foxglove)
        self.tap: Callable[[str, int, bytes], None] | None = None
        self.bridge: Any = None
        port = int(self.get_parameter("foxglove_port").value)
        if port >= 0:
            from pen_hand.ros.foxglove_bridge import FoxgloveBridge  # lazy: only when a live view is asked for

            try:
                self.bridge = FoxgloveBridge(self.cfg, port)
            except ValueError as exc:
                self._die(str(exc))
            self.tap = self.bridge.forward
        self.report_path = str(self.get_parameter("report").value)
        #: the nodes on the domain that are not the run's (the orchestrator says them)
        self.strangers = StrangerWatch(self, lambda text: None)
        #: per node, its subscriptions and publications as seen once the run started stepping
        self.endpoints: dict[str, dict] = {}
        self.counts = {t.name: 0 for t in graph.TOPICS}
        self.counts.update({name: 0 for name, _ in graph.INFRASTRUCTURE_TOPICS})
        self.first_ns: dict[str, int] = {}
        self.last_ns: dict[str, int] = {}
        self.run_status = None  # the simulator's final word (a DiagnosticStatus)
        self.gate.wait_on_ambiguous = False  # two nodes of one name: pen_sim refuses to step, with the fault
        self.connections = {}
        #: the topics whose messages begin with a std_msgs/Header (its stamp: sim time)
        self.stamped_topics = frozenset(
            t.name for t in graph.TOPICS if self.typestore.fielddefs[t.type][1][0][0] == "header"
        )
        #: strangers' messages (issue 11): {topic: {sender: count}}, and their own bag channels
        self.foreign: dict[str, dict[str, int]] = {}
        #: per topic, the strangers' channels by participant (beyond MAX_SENDERS, OTHER_SENDERS: one shared)
        self._foreign_connections: dict[str, dict[str, _StrangerChannel]] = {}
        #: (topic, participant) -> its channel (the shared one for a sender beyond MAX_SENDERS)
        self._stranger_channels: dict[tuple[str, str], _StrangerChannel] = {}
        for t in graph.TOPICS:
            self.connections[t.name] = self.writer.add_connection(
                t.name,
                t.type,
                typestore=self.typestore,
                offered_qos_profiles=[bag_qos(t.qos)],
                channel_metadata=sender_metadata(EXPECTED, ", ".join(sorted(graph.expected_publishers(t.name)))),
            )
            # the expected publisher's messages, and apart from them everyone else's (pen_common.ros.senders)
            self.subs[t.name] = self.gate.subscribe(
                message_class(t.type),
                t.name,
                qos_profile(graph.reader_qos(t.qos)),
                self._callback(t.name),
                raw=True,
                foreign=self._foreign_callback(t.name),
            )
        #: ROS's own topics (every node publishes them): taken with their senders too, unfiltered, so that
        #: what the recorder lost of them is counted by the run's publishers' sequence numbers
        self.infra_subs: dict[str, Any] = {}
        for name, type_name in graph.INFRASTRUCTURE_TOPICS:
            q = graph.Qos(depth=1000)
            self.connections[name] = self.writer.add_connection(
                name, type_name, typestore=self.typestore, offered_qos_profiles=[bag_qos(q)]
            )
            self.infra_subs[name] = self.gate.taker.subscribe(
                message_class(type_name), name, qos_profile(q), self._callback(name), raw=True
            )
        self.start_ready_announcements()
        # the pending chunk goes to the file at least every FLUSH_PERIOD_S, also when no message comes
        self._flush_timer = self.create_timer(FLUSH_PERIOD_S, self._flush_if_due, clock=steady_clock())
        self._strangers_timer = self.create_timer(STRANGER_PERIOD_S, self.strangers.check, clock=steady_clock())
        if self.status_fd is not None:
            self._status_timer = self.create_timer(STATUS_PERIOD_S, self._send_status, clock=steady_clock())
        if self.get_parameter("stop_at_end").value:
            self.get_logger().info(f"recording to {bag_path}")
            self._end_timer = self.create_timer(END_CHECK_PERIOD_S, self._check_end, clock=steady_clock())

    def _check_end(self) -> None:
        """Stand-alone: after the simulator's final word, end once the bag is complete (or nothing comes)."""
        if self.run_status is None:
            return
        now = time.monotonic()
        if self._end_seen is None:
            self._end_seen = now
        samples = (self.outcome() or {}).get("samples", 0)
        if not end_wait_over(self.counts, samples, self.silent_for(), now - self._end_seen):
            return
        self.destroy_timer(self._end_timer)
        self.close()
        missing, dropped = self.missing(), self.dropped()
        if missing:
            self.get_logger().error(
                f"bag {self.bag_path} misses messages: " + ", ".join(f"{t} {n}" for t, n in missing.items())
            )
        elif dropped:  # real time: the bag is best effort, the run's outcome is the simulator's
            self.get_logger().warning(
                f"run over; bag {self.bag_path}: {samples} samples, dropped (the recorder was late): "
                + ", ".join(f"{t} {n}" for t, n in dropped.items())
            )
        else:
            self.get_logger().info(f"run over; bag {self.bag_path} complete: {samples} samples")
        self.exit_code = 1 if missing else 0

    def _callback(self, topic: str):
        conn = self.connections[topic]
        write = self.writer.write_received
        counts = self.counts
        diagnostics = topic == graph.DIAGNOSTICS_TOPIC
        clock = topic == graph.CLOCK_TOPIC
        stamped = topic in self.stamped_topics
        flush_ns = int(FLUSH_PERIOD_S * 1e9)

        def on_message(raw: bytes, gid: str = "") -> None:
            now = time.time_ns()
            if self.closed:
                return
            at = received_at(raw, now)
            log_ns = self.log_ns
            if clock:  # the bag's log time is sim time (as `ros2 bag record --use-sim-time`), never going back
                t = clock_ns(raw)
                if t is not None:
                    log_ns = self.log_ns = max(self.log_ns, t)
                else:  # untrusted bytes: counted, never a crash of the recorder
                    self.refuse(topic, "not a valid rosgraph_msgs/Clock: the log time is left as it was")
            elif stamped:
                # a message stamped ahead of the latest /clock received: this recorder fell behind and took the
                # backlog of this topic before that of /clock; logged at its stamp, so that read back in log-time
                # order it still follows the /clock of its sample (a recorder in step never sees one: no change)
                t = clock_ns(raw)  # a Header's stamp has the layout of a Clock
                if t is not None and t > log_ns:
                    log_ns = t
            write(conn, log_ns, at, raw)  # to the pending chunk: the file is written by _flush
            if now - self._flushed_ns >= flush_ns:
                self._flush(now)
            if self.tap is not None:  # pen-hand run --foxglove: the live view (pen_hand.ros.foxglove_bridge)
                self.tap(topic, at, raw)
            n = counts[topic]
            counts[topic] = n + 1
            if n == 0:
                self.first_ns[topic] = at
            self.last_ns[topic] = at
            if clock:
                self.started = True
            elif diagnostics:
                self._diagnostics(raw, gid)

        return on_message

    def _foreign_callback(self, topic: str):
        """A stranger's message of ``topic``: written to its sender's own channel of the bag (the first
        :data:`STRANGER_MESSAGES_WRITTEN` of the channel), counted; it never moves the log time, counts as a
        sample, ends the run or reaches the live view.  Once the channel holds that many, the sender is
        skipped by the taking thread (:attr:`pen_common.ros.identified._Entry.skip`), which counts the rest
        undecoded and tells them in bulk (an :class:`~pen_common.ros.identified.Skipped`): a flood then costs
        the recorder's own thread nothing per message, as it costs the nodes'."""

        def on_foreign(raw, gid: str) -> None:
            if self.closed:
                return
            part = participant_of(gid)
            channel = self._stranger_channels.get((topic, part))
            if channel is None:
                channel = self._stranger_channels[(topic, part)] = self._stranger_channel(topic, part, gid)
            counts = self.foreign.setdefault(topic, {})
            if isinstance(raw, Skipped):
                counts[channel.who] = counts.get(channel.who, 0) + int(raw)
                return
            counts[channel.who] = counts.get(channel.who, 0) + 1
            if channel.written >= STRANGER_MESSAGES_WRITTEN:
                self.subs[topic].skip.add(part)  # the rest: counted by the taking thread
                return
            channel.written += 1
            self.writer.write_received(channel.connection, self.log_ns, received_at(raw, time.time_ns()), raw)

        return on_foreign

    def _stranger_channel(self, topic: str, part: str, gid: str) -> _StrangerChannel:
        """The bag channel of a stranger (participant ``part``) on ``topic``: its own, or beyond
        :data:`~pen_common.core.sources.MAX_SENDERS` on the topic the one shared by the rest; the sender as
        named when its first message came names the channel for good."""
        on_topic = self._foreign_connections.setdefault(topic, {})
        slot = sender_slot(part, on_topic)
        known = on_topic.get(slot)
        if known is None:
            who = OTHER_SENDERS if slot == OTHER_SENDERS else self.gate.senders.describe(gid)
            t = graph.TOPIC[topic]
            conn = self.writer.add_connection(
                topic,
                t.type,
                typestore=self.typestore,
                offered_qos_profiles=[bag_qos(t.qos)],
                channel_metadata=sender_metadata(STRANGER, who),
            )
            known = on_topic[slot] = _StrangerChannel(conn, who)
        return known

    def _flush_if_due(self) -> None:
        """Timer: flush when no message has done it for a period."""
        now = time.time_ns()
        if not self.closed and now - self._flushed_ns >= int(FLUSH_PERIOD_S * 1e9):
            self._flush(now)

    def _flush(self, now: int) -> None:
        self._flushed_ns = now
        try:
            self.writer.flush()
        except OSError as exc:
            self._write_failed(exc)

    def _write_failed(self, exc: OSError) -> None:
        """A write of the bag failed: stop recording, keep what is complete on file, say it once."""
        self.closed = True
        free_then = self.writer.free_at_failure
        for key, value in {**self.wall_clock(), **self.sender_record()}.items():
            self.writer.set_custom_data(key, value)
        self.bag_closed = self.writer.close_after_failure()
        self.write_error = write_error_line(
            self.writer.mcap_path, exc, free_then=free_then, then="now, the unfinished chunk dropped"
        )
        tail = "closed with its index" if self.bag_closed else "left without its index: pen-hand bag repair"
        if not self.quiet:  # in pen-hand run the orchestrator says it, in one line
            self.get_logger().error(f"recording stopped: {self.write_error}; bag {tail}")

    def _diagnostics(self, raw: bytes, gid: str) -> None:
        if self.gate.senders.node_at.get(participant_of(gid)) != "/" + graph.SIM:
            return  # the end of the run is pen_sim's word alone (another node's status is recorded only)
        try:
            statuses = deserialize_message(raw, DiagnosticArray).status
        except Exception:  # untrusted bytes: recorded, never a crash of the recorder
            return
        for s in statuses:
            if s.name == graph.RUN_STATUS:
                self.run_status = s

    def outcome(self) -> dict | None:
        """The simulator's end-of-run values (samples, pen_lost, t_lost, ...), or None."""
        if self.run_status is None:
            return None
        return {kv.key: parse_value(kv.value) for kv in self.run_status.values}

    def silent_for(self) -> float:
        """Seconds since the last message arrived."""
        last = max(self.last_ns.values(), default=0)
        return (time.time_ns() - last) * 1e-9 if last else float("inf")

    def missing(self) -> dict[str, int]:
        """In lockstep, the per-sample topics with fewer messages than the samples the simulator
        reported (``{topic: how many fewer}``); empty when the bag is complete, and in real time,
        where the bag is best effort (:meth:`dropped` counts what a late recorder lost).

        In lockstep every stage answers every sample, so every per-sample topic is checked."""
        outcome = self.outcome() or {}
        if outcome.get("clock_mode", "lockstep") != "lockstep":
            return {}
        return self._fewer_than_samples(lockstep=True)

    def dropped(self) -> dict[str, int]:
        """In real time, per recorded topic, the messages of the run's publishers the bag lacks
        (``{topic: how many}``): what a recorder that fell behind lost.  For every topic, by the publishers'
        sequence numbers (:meth:`dropped_in_sequence`: published between two messages recorded and never
        recorded); for the simulator's per-sample topics at least its sample count minus the bag's (which also
        counts the last samples lost).  Empty in lockstep (:meth:`missing`)."""
        outcome = self.outcome() or {}
        if outcome.get("clock_mode", "lockstep") == "lockstep":
            return {}
        return merge_dropped(self._fewer_than_samples(lockstep=False), self.dropped_in_sequence())

    def dropped_in_sequence(self) -> dict[str, int]:
        """Per recorded topic, the run's publishers' messages that their sequence numbers say were published
        and never recorded (:func:`pen_common.ros.identified.sequence_gaps`); a stranger's are not counted."""
        out = {}
        for topic in self.subs:
            n = self.gate.sequence_gaps(topic)
            if n:
                out[topic] = n
        ours = frozenset("/" + n for n in (*graph.NODES, graph.RECORDER))
        node_at = self.gate.senders.node_at
        for topic, entry in self.infra_subs.items():
            gids = {g for g in list(entry.sequence) if node_at.get(participant_of(g)) in ours}
            n = sequence_gaps(entry.sequence, gids)
            if n:
                out[topic] = n
        return out

    def _fewer_than_samples(self, lockstep: bool) -> dict[str, int]:
        return fewer_than_samples(self.counts, (self.outcome() or {}).get("samples"), lockstep, self.unpinned())

    def unpinned(self) -> list[str]:
        """The run's nodes whose name two processes claim: never pinned here (which is the run's cannot be told),
        so their messages are counted as a stranger's and their topics are not judged incomplete."""
        return sorted(name.lstrip("/") for name in self.gate.senders.ambiguous)

    def close(self) -> None:
        """Finalise the bag, then write the end-of-recording report and send the last status (idempotent)."""
        if getattr(self, "_reported", True):  # True: the writer never opened (nothing to report)
            return
        if not self.closed:
            self.closed = True
            for key, value in {**self.wall_clock(), **self.sender_record()}.items():
                self.writer.set_custom_data(key, value)
            try:
                self.writer.close()
                self.bag_closed = True
            except OSError as exc:
                self._write_failed(exc)
        self._reported = True
        status = self.status(final=True)
        if self.report_path:
            write_report(Path(self.report_path), status)
        self._send_status(status)

    def status(self, final: bool = False) -> dict[str, Any]:
        """The recorder's state as the orchestrator reads it (a JSON object; ``closed`` once final).

        Keys: ``mono`` and ``wall_ns`` (this process's ``time.monotonic()`` and ``time.time_ns()`` as it was
        said: the clocks are the machine's), ``started`` (the
        first ``/clock`` recorded), ``counts`` per topic, ``last_ns`` (wall-clock receive time of the
        latest message), ``outcome`` (the simulator's final word, or None), ``write_error`` and
        ``bag_closed`` (a failed write), ``unmatched`` (own endpoints not matched yet), ``foreign``
        (strangers' messages per topic and sender), ``strangers`` (nodes on the domain not of the run),
        ``endpoints`` (per node), ``missing`` (lockstep) and ``dropped`` (real time, every topic),
        ``dropped_in_sequence`` (by the publishers' sequence numbers, both modes), ``wall`` (the bag's
        wall-clock custom data), ``bag`` (its folder), ``foxglove_url`` (the live view's server, once up),
        ``closed``."""
        return {
            "mono": time.monotonic(),
            "wall_ns": time.time_ns(),
            "started": bool(self.started),
            "counts": dict(self.counts),
            "last_ns": max(self.last_ns.values(), default=0),
            "outcome": self.outcome(),
            "write_error": self.write_error,
            "bag_closed": self.bag_closed,
            "unmatched": [] if self.started else self.unmatched(),
            "foreign": self.foreign,
            "strangers": self.strangers.strangers(),
            "endpoints": self.endpoints,
            "unpinned": self.unpinned(),
            "missing": self.missing(),
            "dropped": self.dropped(),
            "dropped_in_sequence": self.dropped_in_sequence(),
            "wall": self.wall_clock(),
            "bag": str(self.bag_path),
            "foxglove_url": self.bridge.url if self.bridge is not None else None,
            "closed": bool(final),
        }

    def _send_status(self, status: dict[str, Any] | None = None) -> None:
        """One JSON line of :meth:`status` on the status pipe; never blocks (a full pipe drops the line)."""
        fd = self.status_fd
        if fd is None:
            return
        if self.started and not self.endpoints:
            self.capture_endpoints()
        line = (json.dumps(status if status is not None else self.status(), default=str) + "\n").encode()
        try:
            if os.write(fd, line) < len(line):  # a part only: the reader skips the broken line
                os.write(fd, b"\n")
        except BlockingIOError:
            pass
        except OSError:  # the orchestrator is gone: nobody to tell
            self.status_fd = None

    def capture_endpoints(self) -> None:
        """Note every node's subscriptions and publications as this node sees them (``graph`` of summary.json)."""
        self.strangers.check()
        for name in graph.NODES:
            try:
                subs = self.get_subscriber_names_and_types_by_node(name, "/")
                pubs = self.get_publisher_names_and_types_by_node(name, "/")
            except Exception as exc:  # node not (yet) in the graph cache
                self.endpoints[name] = {"error": str(exc)}
                continue
            self.endpoints[name] = {
                "subscriptions": sorted(t for t, _ in subs),
                "publications": sorted(t for t, _ in pubs),
            }

    def sender_record(self) -> dict[str, str]:
        """Who published what, as the bag's custom data: the run's nodes by participant
        (:data:`pen_hand.ros.bag.PUBLISHERS_KEY`) and the strangers' messages per topic and sender."""
        return {
            PUBLISHERS_KEY: json.dumps(dict(sorted(self.gate.senders.pinned.items()))),
            FOREIGN_KEY: json.dumps(self.foreign),
        }

    def wall_clock(self) -> dict[str, str]:
        """The wall-clock receive times the summary's ``wall_s`` is measured between [ns], as the bag's
        custom data (:data:`pen_hand.ros.bag.WALL_KEYS`): its log time is sim time."""
        first, last = self.first_ns.get(graph.CLOCK_TOPIC), self.last_ns.get(graph.STAMPED_COMMAND_TOPIC)
        if first is None or last is None:
            return {}
        return {WALL_KEYS[0]: str(first), WALL_KEYS[1]: str(last)}

    def destroy_node(self) -> None:
        """Close the bag (and the live view), then destroy the node (a stopped recorder leaves a readable bag)."""
        self.close()
        if self.bridge is not None:
            self.bridge.close()
        super().destroy_node()


def write_report(path: Path, status: dict[str, Any]) -> None:
    """The end-of-recording report (JSON), whole or not at all: a full disk leaves no partial file."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(json.dumps(status, indent=2, default=str) + "\n")
        tmp.replace(path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass


def main(args: list[str] | None = None) -> int:
    """``ros2 run pen_hand pen_recorder --ros-args -p out:=DIR`` (see the module docstring)."""
    return spin(Recorder, args, name=graph.RECORDER)


if __name__ == "__main__":
    sys.exit(main())
