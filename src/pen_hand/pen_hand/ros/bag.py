"""A run's bag read back: the trajectory and the summary figures from the recorded messages.

:func:`summary_from_bag` reads ``<run>/bag`` with ``rosbags`` (not the
orchestrator's memory), rebuilds every sample's truth, perception, estimate
and command with the very decoders the nodes use
(``pen_common/ros/*_msgs.py``, ``pen_sim_node/ros/truth_msgs.py``) into the
same :class:`pen_hand.core.trajectory.TrajectoryBuilder` the in-process loop
fills, and computes :meth:`pen_hand.core.trajectory.Trajectory.summary`
on it plus the message count of every topic: the figures ``summary.json``
holds.  :func:`trajectory_from_messages` is the shared part; the orchestrator
feeds it the bag's messages once the recorder (a process of its own) has closed it.

Who sent what: the recorder writes a stranger's messages (anyone but a topic's expected publisher)
to channels of their own, marked in the MCAP channel metadata (:data:`SENDER_KEY`);
:func:`read_sourced_messages` yields each message with its sender, and the trajectory and the end
of the run are built from the expected publishers' messages only (the strangers' are counted per
topic and sender: ``messages_foreign``).  The reference q_r of each sample is the one the controller
sent on ``/pen/reference`` (a live change included); a bag without it (an older recorder) gets the
configuration's.  A lockstep bag whose messages would leave a sample out of the trajectory, or pair
the samples after it wrongly, is refused (:class:`SampleLoss`, naming the samples) rather than read
with a sample missing.

Graph-specific figures: ``wall_s`` is the wall-clock time from the first
``/clock`` to the last stamped command received (the recorder's receive times:
in the bag's custom data, :data:`WALL_KEYS`, as the bag's log time is sim time; every
message's own is its MCAP publish time, ``read_sourced_messages(receive_times=True)``, which
``pen-hand bag repair`` keeps; a bag without them, an older one, gives its log-time span instead), ``q_max`` and
``theta_max`` come from the 100 Hz truth (the bag has no 1 kHz rows; an
in-process run with ``record_rate_hz=None`` computes them the same way).

Why this file is over 300 lines: the one reader of a run's bag; the assembly, its loss check and
the sourced reading are steps of one sequence the summary, the repair and the tests share.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import yaml
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.records import Message as McapMessage
from mcap.stream_reader import breakup_chunk
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from pen_common.core.params import Config, load_config
from pen_common.core.validate import InvalidMessage
from pen_common.ros import graph
from pen_common.ros.command_msgs import command_from_stamped, reference_from
from pen_common.ros.estimate_msgs import estimate_from_messages
from pen_common.ros.inbound import check_input
from pen_common.ros.perception_msgs import parse_value, perception_from_messages
from pen_common.ros.stamps import time_ns
from pen_common.ros.sync import StampSync
from pen_controller_node.core.select import make_controller
from pen_hand.core.trajectory import TrajectoryBuilder
from pen_sim_node.ros.truth_msgs import truth_from_messages

__all__ = [
    "PER_SAMPLE",
    "trajectory_from_messages",
    "summary_of",
    "read_messages",
    "load_run_config",
    "summary_from_bag",
    "trajectory_from_bag",
    "read_sourced_messages",
    "SampleLoss",
    "UndecodableMessage",
    "checked_outcome",
    "foreign_counts",
    "custom_data",
]

PER_SAMPLE = [t.name for t in graph.TOPICS if t.per_sample]
#: MCAP channel metadata of the recorder: whose messages the channel holds, ``expected`` (the topic
#: table's publisher) or ``stranger``; and :data:`SENDER_NODE_KEY`, the sender as named
SENDER_KEY = "pen_hand.publisher"
SENDER_NODE_KEY = "pen_hand.sender"
EXPECTED, STRANGER = "expected", "stranger"
#: the bag's custom data: the run's nodes by DDS participant, and the strangers' messages per topic and sender
PUBLISHERS_KEY = "pen_hand.publishers"
FOREIGN_KEY = "pen_hand.messages_foreign"


class SampleLoss(ValueError):
    """Assembling a trajectory would drop samples the bag holds (the text names them)."""


class UndecodableMessage(ValueError):
    """A message of a topic's expected publisher that does not decode (the text names the bag, topic and time)."""


def sender_metadata(kind: str, who: str) -> dict[str, str]:
    """The channel metadata that says whose messages a bag channel holds."""
    return {SENDER_KEY: kind, SENDER_NODE_KEY: who}


def _samples_named(stamps: Iterable[int], period_ns: int, limit: int = 12) -> str:
    """Stamps [ns] as sample ranges: ``samples 434-465 (t = 4.340-4.650 s), 700 (t = 7.000 s)``."""
    ks = sorted({int(round(t / period_ns)) for t in stamps})
    runs: list[list[int]] = []
    for k in ks:
        if runs and k == runs[-1][1] + 1:
            runs[-1][1] = k
        else:
            runs.append([k, k])
    parts = [
        f"{a} (t = {a * period_ns * 1e-9:.3f} s)"
        if a == b
        else f"{a}-{b} (t = {a * period_ns * 1e-9:.3f}-{b * period_ns * 1e-9:.3f} s)"
        for a, b in runs[:limit]
    ]
    more = f" and {len(runs) - limit} more ranges" if len(runs) > limit else ""
    return f"{len(ks)} sample(s): " + ", ".join(parts) + more


#: the bag's custom data (metadata.yaml) holding the recorder's wall-clock receive times [ns] of the
#: first /clock and of the last stamped command: ``wall_s`` of a bag whose log time is sim time
WALL_KEYS = ("pen_hand.wall_ns.first_clock", "pen_hand.wall_ns.last_command")
#: truth of one sample as truth_from_messages takes it: pen_sensors' inputs plus q̈
TRUTH_TOPICS = graph.TRUTH_INPUTS + ("/sim/pen/accel",)
PERCEPTION_TOPICS = graph.PERCEPTION_INPUTS
ESTIMATE_TOPICS = graph.ESTIMATE_INPUTS


def trajectory_from_messages(
    messages: Iterable[tuple[str, int, Any]],
    cfg: Config,
    outcome: dict | None = None,
    wall_ns: tuple[int, int] | None = None,
    lockstep: bool | None = None,
):
    """Trajectory of a graph run from its messages.

    Samples are the truth samples (``/sim/joint_states``, by stamp).  What was
    perceived, estimated and commanded at sample k is paired with it

    * in lockstep, by order: the k-th message of every per-sample topic
      belongs to sample k (exactly one per sample, reliable, in order: the
      recorder checks the counts), so a delayed perception (stamped with the
      time it was sensed) sits at the sample it was delivered at, as in-process;
    * in real time, by stamp: a perception or estimate at the sample it stands
      for, a command at the tick it answers (stages may skip a sample there).

    Parameters
    ----------
    messages : iterable of (topic, log time [ns], message[, sender[, receive time]])
        A bag's, in log-time order (the log time is sim time: the recorder's latest ``/clock``, or a
        message's own stamp when it came ahead of it); rosbags messages.
    cfg : Config
        The run's configuration (``config.yaml`` of the run folder).
    outcome : dict, optional
        The simulator's ``pen_sim: run`` values; found among ``messages`` when
        not given.
    wall_ns : (int, int), optional
        Wall-clock receive times of the first ``/clock`` and the last stamped
        command [ns] (a bag's :data:`WALL_KEYS`); otherwise taken from the
        messages' receive times.
    lockstep : bool, optional
        How the run was paced, for a run whose outcome does not say (``--keep-alive``, or cut by a
        signal before the simulator's final word); default lockstep.

    Returns
    -------
    (Trajectory, counts, extras)
        ``counts``: messages per topic; ``extras``: ``wall_s``, the
        outcome used and ``refused`` (per topic, the messages the nodes'
        checks refuse, :func:`pen_common.ros.inbound.check_input`; they are
        left out, as the nodes left them out).

    The messages of each group of per-sample topics (truth, perception,
    estimate) are matched into samples by stamp, as the nodes match them
    (:class:`pen_common.ros.sync.StampSync`), so a stranger's message on a
    per-sample topic does not shift the pairing; a command is the first
    valid one stamped with its sample's time (lockstep).
    """
    counts = {t.name: 0 for t in graph.TOPICS}
    counts.update({name: 0 for name, _ in graph.INFRASTRUCTURE_TOPICS})
    groups = (TRUTH_TOPICS, PERCEPTION_TOPICS, ESTIMATE_TOPICS)
    # each group's messages matched into samples as the nodes match them (StampSync, after the same checks);
    # the bag is finite, so every partial row is kept until it completes (the recorder may have taken one
    # topic's messages well after another's: a busy one's log order may put a topic's re-delivery of a
    # stamp before another topic's first delivery of it, so a stamp's rows are filled in order, `repeats`)
    syncs = [StampSync(len(g), keep=2**62, remember=2**62, repeats=True) for g in groups]
    slot_of = {name: (gi, si) for gi, g in enumerate(groups) for si, name in enumerate(g)}
    rows: list[list] = [[] for _ in groups]
    refused: dict[str, int] = {}
    live_changes: list[dict] = []  # each accepted live parameter change, from /parameter_events
    commands = []
    references: dict[int, tuple[float, float]] = {}  # tick [ns] -> (q_r, q̇_r) as the controller sent them
    first_clock = last_command = None
    clock_ns = 0  # sim time before the first /clock, as a node's clock reads then
    found_outcome = None
    last_held = None
    grasp_mode = None  # the grasp status's clock_mode (a bag of a version that did not send it: None)
    foreign: dict[str, dict[str, int]] = {}
    for item in messages:
        topic, t_recv, msg = item[0], item[1], item[2]
        # the wall-clock marks of wall_s: the recorder's receive time where the bag has it (the MCAP publish
        # time), else the log time (sim time: an older bag's span)
        t_wall = item[4] if len(item) > 4 and item[4] is not None else t_recv
        counts[topic] = counts.get(topic, 0) + 1
        if len(item) > 3 and item[3] is not None:  # a stranger's (the recorder's sender record): never used
            by_sender = foreign.setdefault(topic, {})
            by_sender[item[3]] = by_sender.get(item[3], 0) + 1
            continue
        if topic != graph.CLOCK_TOPIC and t_recv > clock_ns:
            # logged ahead of the latest /clock read: a late recorder took this topic's backlog before that of
            # /clock (or lost its /clock), and logged the message at its stamp; the sim time had reached it
            clock_ns = t_recv
        if topic in slot_of:
            try:
                stamp = check_input(topic, msg, clock_ns)
            except InvalidMessage:
                refused[topic] = refused.get(topic, 0) + 1
                continue
            gi, si = slot_of[topic]
            row = syncs[gi].add(si, stamp, msg)
            if row is not None:
                rows[gi].append(row)
        elif topic == graph.STAMPED_COMMAND_TOPIC:
            last_command = t_wall  # valid or not: the recorder's WALL_KEYS count every one
            try:
                commands.append(command_from_stamped(msg))
            except InvalidMessage:
                refused[topic] = refused.get(topic, 0) + 1
                continue
        elif topic == graph.REFERENCE_TOPIC:
            try:
                t_ref, q_r, q_r_rate = reference_from(msg)
            except InvalidMessage:
                refused[topic] = refused.get(topic, 0) + 1
                continue
            references.setdefault(t_ref, (q_r, q_r_rate))  # the one sent with the command the hand took
        elif topic == graph.CLOCK_TOPIC:
            if first_clock is None:
                first_clock = t_wall
            clock_ns = time_ns(msg.clock)
        elif topic == PARAMETER_EVENTS_TOPIC:
            live_changes += _changes_of(msg)
        elif topic == graph.DIAGNOSTICS_TOPIC:
            for s in msg.status:
                if s.name == graph.RUN_STATUS:
                    try:  # the bag's bytes are untrusted: a final word that does not hold is refused, as none
                        found_outcome = checked_outcome({kv.key: parse_value(kv.value) for kv in s.values}, cfg)
                    except InvalidMessage:
                        refused[topic] = refused.get(topic, 0) + 1
                elif s.name == graph.GRASP_STATUS:
                    for kv in s.values:
                        if kv.key == "commands_held":
                            held = parse_value(kv.value)
                            if isinstance(held, int) and not isinstance(held, bool) and held >= 0:
                                last_held = held
                        elif kv.key == "clock_mode" and kv.value in ("'lockstep'", "'realtime'"):
                            grasp_mode = parse_value(kv.value)
    if outcome is None:
        # an unbounded (--keep-alive) run has no end-of-run status: the last grasp status counts
        outcome = found_outcome or {"commands_held": last_held}
    # how the run was paced: the simulator's final word says; a run without one (--keep-alive, or cut by
    # a signal before it: a bag repaired after a SIGKILL) takes the grasp status's word, else the caller's
    # knowledge, else lockstep (a bag alone, cut before its first grasp status)
    if "clock_mode" in outcome:
        lockstep = outcome["clock_mode"] == "lockstep"
    elif grasp_mode is not None:
        lockstep = grasp_mode == "lockstep"
    elif lockstep is None:
        lockstep = True
    truths = [truth_from_messages(*row) for row in rows[0]]
    perceived = [perception_from_messages(*row) for row in rows[1]]
    estimated = [estimate_from_messages(*row) for row in rows[2]]
    issued = commands
    if lockstep:
        _check_lockstep_complete(syncs, truths, perceived, estimated, cfg, outcome.get("samples"))
        n = min(len(truths), len(perceived), len(estimated))  # a run cut in the middle of a sample ends before it
        # the command of sample k is the first valid one stamped t_k: the one the simulator stepped on
        answer: dict[int, Any] = {}
        for c in issued:
            answer.setdefault(c.t_ns, c)
        pairs = [(truths[i], perceived[i], estimated[i], answer.get(truths[i].t_ns)) for i in range(n)]
    else:
        per_at = {p.t_ns: p for p in perceived}
        est_at = {e.t_ns: e for e in estimated}
        cmd_at = {c.t_ns: c for c in issued}
        pairs = []
        for tr in truths:
            per, est = per_at.get(tr.t_ns), est_at.get(tr.t_ns)
            if per is not None and est is not None:
                pairs.append((tr, per, est, cmd_at.get(tr.t_ns)))
    record = TrajectoryBuilder()
    if references:  # the reference the controller used, from the wire (a live change included)
        unsent = (math.nan, math.nan)  # a sample the controller did not answer (real time) has none
        for truth, perception, estimate, command in pairs:
            record.add(truth, perception, estimate, command, references.get(truth.t_ns, unsent))
    else:  # a bag of a version that did not record it: the start-up configuration's
        reference = make_controller(cfg).reference
        for truth, perception, estimate, command in pairs:
            record.add(truth, perception, estimate, command, reference(truth.t_ns * 1e-9))
    if wall_ns is not None:
        first_clock, last_command = wall_ns
    wall = (last_command - first_clock) * 1e-9 if first_clock is not None and last_command is not None else 0.0
    timing = {"commands_held": outcome.get("commands_held")}
    traj = record.build(
        {},
        cfg,
        pen_lost=bool(outcome.get("pen_lost", False)),
        t_lost=outcome.get("t_lost"),
        lost_reason=outcome.get("lost_reason"),
        fault=outcome.get("fault"),
        wall_s=wall,
        t_end=outcome.get("t_end"),
        meta={"source": "node graph", "pairing": "order" if lockstep else "stamp"},
        timing=timing,
    )
    live_changes = _actual_changes(live_changes, cfg)
    extras = {"wall_s": wall, "outcome": outcome, "refused": refused, "foreign": foreign, "live_changes": live_changes}
    return traj, counts, extras


def checked_outcome(values: dict, cfg: Config) -> dict:
    """The simulator's end-of-run values as read from a bag, checked (InvalidMessage naming the key otherwise):
    ``samples`` a count, ``t_end`` within those samples' time, ``pen_lost`` a bool, ``t_lost`` none or within
    the run, ``lost_reason`` and ``fault`` none or text, ``clock_mode`` one of the two, the counts of commands
    counts.  Other keys pass as they are (they are only reported)."""

    def count(key: str) -> bool:
        v = values.get(key)
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    def bad(key: str, allowed: str) -> InvalidMessage:
        return InvalidMessage(
            f"{graph.DIAGNOSTICS_TOPIC} {graph.RUN_STATUS} {key} = {values.get(key)!r}; allowed: {allowed}"
        )

    if not count("samples"):
        raise bad("samples", "a count")
    last_s = (values["samples"] + 1) * cfg.get("timing.sensor_period")
    for key in ("t_end", "t_lost"):
        v = values.get(key)
        if key == "t_lost" and v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= last_s:
            raise bad(
                key, f"a time from 0 to {last_s:g} s (the samples' time)" + (", or None" if key == "t_lost" else "")
            )
    if not isinstance(values.get("pen_lost"), bool):
        raise bad("pen_lost", "True or False")
    for key in ("lost_reason", "fault"):
        if values.get(key) is not None and not isinstance(values[key], str):
            raise bad(key, "None or text")
    if values.get("clock_mode", "lockstep") not in ("lockstep", "realtime"):
        raise bad("clock_mode", "'lockstep' or 'realtime'")
    for key in ("commands_received", "commands_rejected", "commands_invalid", "commands_foreign", "commands_held"):
        if key in values and not count(key):
            raise bad(key, "a count")
    return values


def _check_lockstep_complete(syncs, truths, perceived, estimated, cfg: Config, samples=None) -> None:
    """Lockstep pairs sample k's messages by order: one lost message would shift every later pair, and a
    sample whose messages the bag holds must not vanish.  So a message that matched no complete sample
    (a partial sample in the middle of the run, or more than the one a cut run may end in), a run of
    truths with no perception or estimate beyond that one sample, or fewer samples than the simulator
    says it published (``samples``, its final word), fails loudly (:class:`SampleLoss`), naming them."""
    period_ns = int(round(cfg.get("timing.sensor_period") * 1e9))
    for sync, group in zip(syncs, ("truth", "perception", "estimate")):
        # partial rows left at the end (the bag's syncs keep every one): a cut run leaves at most its last
        # sample's, after every complete one; a topic's messages lost or missing leave many
        left = sorted(t for t in sync.pending if t % period_ns == 0)
        left += sorted(t for t, rows in sync.later.items() if t % period_ns == 0 for _ in rows)
        if len(left) > 1 or (left and left[0] < sync.last_done):
            raise SampleLoss(
                f"the bag holds {_samples_named(sorted(left), period_ns)} whose {group} messages make no "
                "complete sample (a topic's messages lost or missing in a lockstep run); the trajectory "
                "would drop them: refused"
            )
    # a partial sample dropped, its stamp on the grid of sensor periods: even a stamp that also completed,
    # since a delayed channel re-delivers a stamp as a sample of its own (its second delivery's loss would
    # otherwise pass as a cut run's last sample and shift every later pair); a stray stamp off the grid (a
    # stranger's message in a bag that does not say who sent what) is no sample.  In such an old bag a
    # stranger's message stamped exactly on a sample is refused too: before, it could take the sample's slot
    partial = sorted({t for sync in syncs for t in sync.dropped_stamps if t % period_ns == 0})
    if partial:
        raise SampleLoss(
            f"the bag holds {_samples_named(partial, period_ns)} whose messages make no complete sample "
            "(a message lost in the middle of a lockstep run); the trajectory would drop them or pair "
            "the samples after them wrongly: refused"
        )
    n = min(len(truths), len(perceived), len(estimated))
    if len(truths) - n > 1:  # in lockstep one sample at most is in flight when a run is cut
        stamps = [tr.t_ns for tr in truths[n:-1]]
        raise SampleLoss(
            f"the bag holds the truth of {_samples_named(stamps, period_ns)} with no perception or estimate "
            f"({len(truths)} truths, {len(perceived)} perceptions, {len(estimated)} estimates): the trajectory "
            "would drop them: refused"
        )
    if isinstance(samples, int) and not isinstance(samples, bool) and n != samples:
        raise SampleLoss(
            f"the simulator published {samples} samples and the bag makes {n} complete ones ({len(truths)} "
            f"truths, {len(perceived)} perceptions, {len(estimated)} estimates): refused"
        )


#: the figures of summary.json that only pen_sim's own report holds (its final word, or the report it
#: writes when stopped before its end): what it counted, not what the messages show
SIM_REPORT_KEYS = (
    "commands_held",
    "command_age_ms_p50",
    "command_age_ms_p99",
    "command_age_ms_max",
    "commands_rejected",
    "commands_invalid",
    "commands_foreign",
    "second_controllers",
    "second_simulators",
    "foreign_at_start",
)


def summary_of(
    traj, counts: dict, outcome: dict, refused: dict | None = None, foreign: dict | None = None, live=None
) -> dict:
    """The figures of summary.json that the messages determine (the hand's command ages from its report);
    ``live``: the run's live parameter changes (``extras["live_changes"]``)."""
    s = traj.summary()
    # every live parameter change the nodes accepted, at the sim time it applies from (ros2 param set)
    s["live_changes"] = list(live or [])
    s["message_counts"] = dict(counts)
    # messages of the bag refused by the checks the nodes apply (pen_common.core.validate), by topic
    s["messages_refused"] = dict(refused or {})
    # messages of the bag from anyone but each topic's expected publisher, per topic and sender (never used)
    s["messages_foreign"] = dict(foreign or {})
    for key in SIM_REPORT_KEYS:
        s[key] = outcome.get(key)
    return s


#: the topic every node announces its parameter changes on (rcl_interfaces/ParameterEvent)
PARAMETER_EVENTS_TOPIC = "/parameter_events"
#: ParameterValue's type -> the field that holds it (rcl_interfaces/msg/ParameterType)
_VALUE_FIELD = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value"}


def _changes_of(event) -> list[dict]:
    """The changed parameters of one ParameterEvent: node, name, value, and the sim time [s] (its stamp)."""
    out = []
    for p in getattr(event, "changed_parameters", ()) or ():
        field = _VALUE_FIELD.get(int(p.value.type))
        value = getattr(p.value, field) if field else f"(type {int(p.value.type)})"
        t = event.stamp.sec + event.stamp.nanosec * 1e-9
        out.append({"node": str(event.node), "name": str(p.name), "value": value, "t_s": t})
    return out


def _actual_changes(events: list[dict], cfg: Config) -> list[dict]:
    """The events that changed a value: ROS announces a set of the value a parameter holds too; each is
    compared with the value before it (the run's configuration's, for the first)."""
    last: dict = {}
    out = []
    for e in events:
        key = (e["node"], e["name"])
        if key not in last:
            section = graph.SECTION.get(e["node"].lstrip("/"))
            try:
                last[key] = cfg.get(f"{section}.{e['name']}") if section else None
            except Exception:  # a shared key (the /** section), or one the configuration does not hold
                try:
                    last[key] = cfg.get(e["name"])
                except Exception:
                    last[key] = None
        if e["value"] != last[key]:
            out.append(e)
            last[key] = e["value"]
    return out


def read_messages(bag_path: str | Path):
    """(topic, receive time, message) of every message of a bag, in bag order (rosbags)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(Path(bag_path)) as reader:
        for conn, t, raw in reader.messages():
            yield conn.topic, t, typestore.deserialize_cdr(raw, conn.msgtype)


#: an MCAP record's opcode (1 byte) and length (8): a chunk's body starts past them (mcap's reader skips the same)
_RECORD_HEAD = 1 + 8


def _in_log_time_order(path: Path) -> Iterator[tuple]:
    """(schema, channel, message) of one MCAP file in mcap's own log-time order (by log time, ties by
    chunk, then by place in the chunk), read as ``iter_messages(log_time_order=True)`` reads it: a
    chunk is loaded once the merge reaches its first log time, so memory holds only the chunks that
    overlap in time.  The merge's keys are plain tuples: mcap's heap compares its items in Python,
    half of a 5 s run's read of its bag (43-46 against 99-127 CPU-ms).  A file without a chunk index
    (a crashed recording's) is left to mcap's own reading."""
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            yield from reader.iter_messages(log_time_order=True)
            return
        # a chunk's entry: (its first log time, its offset, -1, n, which); a message's: (log time, its
        # chunk's offset, its place, n, it).  n, a count, keeps the tuples apart when an index lists a
        # chunk twice, so that the comparison never reaches the last field
        n = itertools.count()
        merge: list[tuple] = [
            (c.message_start_time, c.chunk_start_offset, -1, next(n), i) for i, c in enumerate(summary.chunk_indexes)
        ]
        heapq.heapify(merge)
        while merge:
            _, offset, place, _, item = heapq.heappop(merge)
            if place >= 0:
                yield item
                continue
            fh.seek(offset + _RECORD_HEAD)
            records = breakup_chunk(Chunk.read(ReadDataStream(fh)), validate_crc=False)
            for k, record in enumerate(records):
                if isinstance(record, McapMessage):
                    channel = summary.channels[record.channel_id]
                    schema = summary.schemas[channel.schema_id] if channel.schema_id != 0 else None
                    heapq.heappush(merge, (record.log_time, offset, k, next(n), (schema, channel, record)))


def read_sourced_messages(bag_path: str | Path, *, receive_times: bool = False, decode=None):
    """(topic, receive time, message, sender) of every message of a bag, in log-time order; ``sender`` is
    None for the topic's expected publisher and the stranger as the recorder named it otherwise (the MCAP
    channel's :data:`SENDER_KEY`; a bag without it, an older one, counts every message as expected).
    A stranger's message that does not decode is yielded as None: it is counted, never used.

    ``receive_times``: a fifth field, the message's MCAP publish time, where the recorder puts its
    wall-clock receive time [ns] (the "receive time" of the first is the log time: sim time).
    ``decode``: the topics whose messages are decoded (None: all); any other's is its CDR bytes."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    bag_path = Path(bag_path)
    files = bag_files(bag_path)
    for path in files:
        for schema, channel, message in _in_log_time_order(path):
            stranger = channel.metadata.get(SENDER_KEY) == STRANGER
            who = channel.metadata.get(SENDER_NODE_KEY, "[unnamed]") if stranger else None
            type_name = schema.name if schema is not None else ""
            msg: Any
            if decode is not None and channel.topic not in decode:
                msg = None if stranger else message.data
            else:
                try:
                    msg = typestore.deserialize_cdr(message.data, type_name)
                except Exception as exc:
                    if not stranger:
                        raise UndecodableMessage(
                            f"bag '{path}': a message on {channel.topic} ({type_name or 'no schema'}) logged at "
                            f"{message.log_time} ns does not decode ({type(exc).__name__}: {exc}); its bytes are "
                            "damaged, which a repair cannot mend"
                        ) from None
                    msg = None
            if receive_times:
                yield channel.topic, message.log_time, msg, who, message.publish_time
            else:
                yield channel.topic, message.log_time, msg, who


def bag_files(bag_path: Path) -> list[Path]:
    """The MCAP files of a bag: those its ``metadata.yaml`` lists, where it reads (a stray ``.mcap`` copied
    beside them is no part of it; a listed name that is a path, ``../x``, is none of the bag's), else every
    ``*.mcap`` of the folder (a bag the recorder did not close)."""
    try:
        names = [str(name) for name in _bagfile_information(bag_path)["relative_file_paths"]]
        listed = [bag_path / name for name in names if Path(name).name == name]
    except Exception:  # no metadata.yaml, or a damaged one: the folder's files
        listed = []
    files = listed if listed and all(f.is_file() for f in listed) else sorted(bag_path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag_path}")
    return files


def _bagfile_information(bag_path: str | Path) -> dict:
    """``rosbag2_bagfile_information`` of a bag's ``metadata.yaml`` (FileNotFoundError, a YAML error or a
    KeyError where it has none)."""
    info = (yaml.safe_load((Path(bag_path) / "metadata.yaml").read_text()) or {})["rosbag2_bagfile_information"]
    if not isinstance(info, dict):
        raise KeyError("rosbag2_bagfile_information")
    return info


def custom_data(bag_path: str | Path, *, strict: bool = False) -> dict[str, str]:
    """The custom data the recorder wrote to a bag's ``metadata.yaml``; {} when there is none (a bag the
    recorder did not close).  A damaged file (cut short, not YAML, not a bag's) gives {} too, or with
    ``strict`` raises what reading it raised (a bag read for its trajectory: it cannot be read)."""
    if not (Path(bag_path) / "metadata.yaml").exists():
        return {}
    try:
        return {str(k): str(v) for k, v in (_bagfile_information(bag_path).get("custom_data") or {}).items()}
    except KeyError:  # YAML, but not a bag's metadata: none, as before
        return {}
    except Exception:
        if strict:
            raise
        return {}


def bag_wall_ns(bag_path: str | Path) -> tuple[int, int] | None:
    """The recorder's wall-clock times of a bag (:data:`WALL_KEYS`), or None when it has none."""
    custom = custom_data(bag_path, strict=True)
    if not all(k in custom for k in WALL_KEYS):
        return None
    return int(custom[WALL_KEYS[0]]), int(custom[WALL_KEYS[1]])


def foreign_counts(
    bag_path: str | Path, in_bag: Mapping[str, Mapping[str, int]], live: Mapping | None = None
) -> dict[str, dict[str, int]]:
    """The strangers' messages per topic and sender (``messages_foreign``): the most that any record says.

    ``in_bag``: the messages the bag's stranger channels hold (at most
    :data:`pen_hand.ros.recorder.STRANGER_MESSAGES_WRITTEN` each); the recorder's own counts of every one
    it took, written or only counted: the bag's custom data (:data:`FOREIGN_KEY`, written as it closed the
    bag) and ``live``, its last state over the status pipe (a recorder killed before closing the bag)."""
    try:
        recorded = json.loads(custom_data(bag_path).get(FOREIGN_KEY) or "{}")
    except ValueError:
        recorded = {}
    out = {topic: dict(by) for topic, by in in_bag.items()}
    for counts in (recorded, live or {}):
        for topic, by in counts.items() if isinstance(counts, Mapping) else ():
            if not isinstance(by, Mapping):
                continue
            mine = out.setdefault(str(topic), {})
            for who, n in by.items():
                if isinstance(n, int) and n > mine.get(str(who), 0):
                    mine[str(who)] = n
    return out


def load_run_config(run_dir: str | Path) -> Config:
    """The configuration a run used (its ``config.yaml``)."""
    return load_config(Path(run_dir) / "config.yaml")


def summary_from_bag(run_dir: str | Path) -> dict:
    """Recompute a run's summary figures from its bag alone (and its config.yaml).

    Returns the keys of :meth:`pen_hand.core.inprocess.Trajectory.summary` plus
    ``message_counts`` and ``commands_held``.
    """
    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir)
    bag_dir = run_dir / "bag"
    traj, counts, extras = trajectory_from_messages(
        read_sourced_messages(bag_dir, receive_times=True), cfg, wall_ns=bag_wall_ns(bag_dir)
    )
    foreign = foreign_counts(bag_dir, extras["foreign"])
    return summary_of(traj, counts, extras["outcome"], extras["refused"], foreign, extras["live_changes"])


def trajectory_from_bag(run_dir: str | Path):
    """The :class:`~pen_hand.core.inprocess.Trajectory` of a run, from its bag."""
    run_dir = Path(run_dir)
    bag_dir = run_dir / "bag"
    traj, _, _ = trajectory_from_messages(
        read_sourced_messages(bag_dir, receive_times=True), load_run_config(run_dir), wall_ns=bag_wall_ns(bag_dir)
    )
    return traj
