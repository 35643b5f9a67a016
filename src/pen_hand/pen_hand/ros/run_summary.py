"""``summary.json`` of a node-graph run, and its printed form.

:func:`summarise` computes the in-process summary's keys from the recorded
messages (the recorder's memory, or the bag for unbounded and long runs) and
adds the graph's own: mode, domain, start-up and run wall times, tick
latencies, failure, exit codes, endpoints.  :func:`minimal_summary` is what is
written when no figures could be computed (the run's outcome must still be
written down).  :func:`format_summary` prints a summary for a person.
rclpy is imported only to decode the recorder's memory.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pen_common.core.params import Config
from pen_common.ros import graph
from pen_hand.core.diskspace import write_error_line
from pen_hand.ros.run_failure import RunFailure, failure_record

__all__ = [
    "percentiles",
    "tick_latencies_ms",
    "latency_stats_ms",
    "HOPS",
    "hop_latencies_ms",
    "STAGES",
    "stage_latencies_ms",
    "recorded_messages",
    "summarise",
    "minimal_summary",
    "write_summary",
    "try_write_summary",
    "reserve_summary_room",
    "release_summary_room",
    "format_summary",
]

#: the pipeline's hops, each as (name, the topic that starts it, the topic that ends it); a sample's
#: stage is done when its last output is out (pen_sim publishes /clock first and the lower
#: fingertip's wrench last of what pen_sensors needs; pen_sensors /tactile/contacts last; ...)
HOPS = (
    ("sim: /clock -> truth out", graph.CLOCK_TOPIC, "/sim/fingertip/lower/wrench"),
    ("sensors: truth -> perception", "/sim/fingertip/lower/wrench", "/tactile/contacts"),
    ("estimator: perception -> estimate", "/tactile/contacts", "/pen/estimate_status"),
    ("controller: estimate -> command", "/pen/estimate_status", graph.STAMPED_COMMAND_TOPIC),
    ("hand: command -> next period", graph.STAMPED_COMMAND_TOPIC, graph.CLOCK_TOPIC),
)


def percentiles(values: Iterable[float]) -> tuple[float, float]:
    """Median and 99th percentile of ``values`` (NaN, NaN when there are none).

    Parameters
    ----------
    values : iterable of float

    Returns
    -------
    (p50, p99) : tuple of float
    """
    values = list(values)
    if not values:
        return math.nan, math.nan
    import numpy as np

    a = np.asarray(values)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def latency_stats_ms(durations_ns) -> dict[str, float]:
    """``{"p50", "p99", "max"}`` [ms] and ``"n"`` of durations in integer nanoseconds."""
    import numpy as np

    ms = np.asarray(durations_ns, dtype=float) * 1e-6
    return {
        "p50": float(np.percentile(ms, 50)),
        "p99": float(np.percentile(ms, 99)),
        "max": float(ms.max()),
        "n": int(ms.size),
    }


def tick_latencies_ms(messages: Iterable[tuple[str, int, Any]]) -> list[float]:
    """Per sample: receive time of its /clock to receive time of its command [ms].

    Parameters
    ----------
    messages : iterable of (topic, receive time [ns], message)
        In receive order; the k-th /clock is paired with the k-th command.

    Returns
    -------
    list of float
    """
    messages = list(messages)
    clocks = [t for topic, t, _ in messages if topic == graph.CLOCK_TOPIC]
    commands = [t for topic, t, _ in messages if topic == graph.COMMAND_TOPIC]
    return [(c - k) * 1e-6 for k, c in zip(clocks, commands)]


def hop_latencies_ms(messages: Iterable[tuple[str, int, Any]]) -> dict[str, dict[str, float]]:
    """Where a sample's time goes, hop by hop (:data:`HOPS`), from the recorder's receive times [ms].

    One observer (the recorder) times every message, so its own delivery
    latency is in both ends of a hop.  The first three hops pair the
    messages of one sample by stamp (a perception's stamp is the truth's when
    no simulated sensory delay is set); a command is paired with the latest
    estimate received before it, and the hand's hop ends at the first
    ``/clock`` after the command (the period that applies it).

    Returns
    -------
    dict
        ``{hop: {"p50": ms, "p99": ms, "max": ms, "n": count}}``; empty when nothing was recorded.
    """
    from pen_common.ros.stamps import stamp_ns

    recv: dict[str, dict[int, int]] = {}
    order: dict[str, list[int]] = {}
    for topic, t, msg in messages:
        order.setdefault(topic, []).append(t)
        if topic == graph.CLOCK_TOPIC:
            s = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        elif hasattr(msg, "header"):
            s = stamp_ns(msg)
        else:
            continue
        recv.setdefault(topic, {}).setdefault(s, t)
    import bisect

    out: dict[str, dict[str, float]] = {}
    for name, a, b in HOPS:
        if a not in recv or b not in recv:
            continue
        if b == graph.STAMPED_COMMAND_TOPIC or b == graph.CLOCK_TOPIC and a == graph.STAMPED_COMMAND_TOPIC:
            starts = sorted(recv[a].values())
            ends = sorted(order.get(b, []))
            d = []
            for t_end in ends if b == graph.STAMPED_COMMAND_TOPIC else []:
                i = bisect.bisect_right(starts, t_end) - 1
                if i >= 0:
                    d.append(t_end - starts[i])
            for t_start in starts if b == graph.CLOCK_TOPIC else []:
                j = bisect.bisect_right(ends, t_start)
                if j < len(ends):
                    d.append(ends[j] - t_start)
        else:
            d = [recv[b][s] - t0 for s, t0 in recv[a].items() if s in recv[b]]
        if d:
            out[name] = latency_stats_ms(d)
    return out


#: the pipeline's stages and hops, per sample, from the nodes' own wall-clock notes: (name, (node, mark)
#: that starts it, (node, mark) that ends it); a command's marks at pen_sim are keyed by its own stamp
STAGES = (
    ("truth: pen_sim -> pen_sensors", ("pen_sim", "out"), ("pen_sensors", "in")),
    ("pen_sensors (sensing, section 3.3)", ("pen_sensors", "in"), ("pen_sensors", "out")),
    ("perception: pen_sensors -> pen_estimator", ("pen_sensors", "out"), ("pen_estimator", "in")),
    ("pen_estimator (eqs 4.1-4.18)", ("pen_estimator", "in"), ("pen_estimator", "out")),
    ("estimate: pen_estimator -> pen_controller", ("pen_estimator", "out"), ("pen_controller", "in")),
    ("pen_controller", ("pen_controller", "in"), ("pen_controller", "out")),
    ("command: pen_controller -> pen_sim", ("pen_controller", "out"), ("pen_sim", "command_in")),
    ("pen_sim: command held until its period", ("pen_sim", "command_in"), ("pen_sim", "command_applied")),
    ("total: sample out -> its command applied", ("pen_sim", "out"), ("pen_sim", "command_applied")),
)


def stage_latencies_ms(folder: Path) -> dict[str, dict[str, float]]:
    """Per stage and hop of :data:`STAGES`: p50, p99, max [ms] and the samples counted.

    Joins the nodes' ``logs/<node>.timing.json`` (written when they stop) by
    the sample's stamp; the command's marks at ``pen_sim`` by the command
    stamp the controller noted for that sample.  A node that did not stop
    cleanly wrote nothing: its stages are missing.
    """

    rows: dict[str, dict[int, dict[str, int]]] = {}
    for node in graph.NODES:
        path = Path(folder) / "logs" / f"{node}.timing.json"
        try:
            rows[node] = {int(s): v for s, v in json.loads(path.read_text())["rows"]}
        except (OSError, ValueError, KeyError):
            continue
    ctl = rows.get("pen_controller", {})
    sim = rows.get("pen_sim", {})

    def at(node: str, mark: str, stamp: int):
        if node == "pen_sim" and mark.startswith("command"):
            c = ctl.get(stamp, {}).get("command_stamp")
            return None if c is None else sim.get(c, {}).get(mark)
        return rows.get(node, {}).get(stamp, {}).get(mark)

    out: dict[str, dict[str, float]] = {}
    stamps = sorted(rows.get("pen_sensors", {}))
    for name, (n0, m0), (n1, m1) in STAGES:
        d = []
        for s in stamps:
            a, b = at(n0, m0, s), at(n1, m1, s)
            if a is not None and b is not None:
                d.append(b - a)
        if d:
            out[name] = latency_stats_ms(d)
    return out


def controller_notes_ms(folder: Path) -> dict[str, dict[str, float]]:
    """The controller's per-sample notes ending in ``_ns`` (``Controller.notes``: the predictive
    controller's ``motor_latency_ns`` and ``horizon_ns``) from ``logs/pen_controller.timing.json``,
    as {name without ``_ns``: {p50, min, max, last, n}} in ms; empty when it noted none or wrote nothing."""
    path = Path(folder) / "logs" / "pen_controller.timing.json"
    try:
        rows = json.loads(path.read_text())["rows"]
    except (OSError, ValueError, KeyError):
        return {}
    series: dict[str, list[float]] = {}
    for _, marks in sorted(rows, key=lambda r: int(r[0])):
        for name, value in marks.items():
            if name.endswith("_ns") and name != "command_stamp":
                series.setdefault(name[: -len("_ns")], []).append(value * 1e-6)
    return {
        name: {
            "p50": float(statistics.median(v)),
            "min": float(min(v)),
            "max": float(max(v)),
            "last": float(v[-1]),
            "n": len(v),
        }
        for name, v in series.items()
    }


def recorded_messages(recorder, folder: Path) -> tuple[list, str]:
    """Every recorded message, decoded, and where they came from.

    Parameters
    ----------
    recorder : pen_hand.ros.recorder.Recorder
        The run's (closed) recorder; with ``keep`` its memory is used.
    folder : Path
        The run folder (``bag/`` is read otherwise).

    Returns
    -------
    messages : list of (topic, receive time [ns], message)
    source : str
        ``"recorder memory (rclpy)"`` or ``"bag (rosbags)"``.
    """
    if recorder.keep:
        from rclpy.serialization import deserialize_message

        from pen_common.ros.node_shell import message_class

        classes = {t.name: message_class(t.type) for t in graph.TOPICS}
        classes.update({name: message_class(type_name) for name, type_name in graph.INFRASTRUCTURE_TOPICS})
        # a stranger's message (with its sender: the recorder's fourth field) is counted, never decoded
        decoded = [
            (item[0], item[1], deserialize_message(item[2], classes[item[0]]))
            if len(item) == 3
            else (item[0], item[1], None, item[3])
            for item in recorder.messages
        ]
        return decoded, "recorder memory (rclpy)"
    from pen_hand.ros import bag

    return list(bag.read_sourced_messages(folder / "bag")), "bag (rosbags)"


def summarise(
    recorder,
    cfg: Config,
    *,
    folder: Path,
    realtime: bool,
    keep_alive: bool,
    env: Mapping[str, str],
    timing: Mapping[str, float],
    failure: RunFailure | None,
    interrupted: str | None,
    exit_codes: Mapping[str, int | None],
    endpoints: Mapping,
) -> dict:
    """The whole ``summary.json`` of a run; also writes the run's ``trajectory.npz``.

    Parameters
    ----------
    recorder : pen_hand.ros.recorder.Recorder
        The run's closed recorder.
    cfg : Config
        The run's configuration.
    folder : Path
        The run folder.
    realtime, keep_alive : bool
        How the run was paced.
    env : mapping
        The graph's environment (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``).
    timing : mapping
        ``startup_s`` and ``run_wall_s`` where measured.
    failure : RunFailure or None
    interrupted : str or None
        The signal that interrupted the run.
    exit_codes : mapping
        Per node.
    endpoints : mapping
        Per node, its subscriptions and publications as the recorder saw them.

    Returns
    -------
    dict
        The in-process summary's keys plus the graph's.
    """
    from pen_hand.ros import bag

    decoded, source = recorded_messages(recorder, folder)
    wall = recorder.wall_clock()  # the bag's log time is sim time: wall_s from the recorder's receive times
    wall_ns = (int(wall[bag.WALL_KEYS[0]]), int(wall[bag.WALL_KEYS[1]])) if wall else None
    traj, counts, extras = bag.trajectory_from_messages(decoded, cfg, outcome=recorder.outcome(), wall_ns=wall_ns)
    # the receive-time figures need wall-clock receive times: the recorder's memory has them, the bag not
    timed = [m for m in decoded if len(m) == 3] if recorder.keep else []  # the expected publishers' only
    # the same record an in-process run writes (its 100 Hz samples: the bag has no 1 kHz rows)
    trajectory_error = None
    try:
        traj.save(folder / "trajectory.npz")
    except OSError as exc:  # a full disk: the figures still go to summary.json if it fits (issue 11)
        (folder / "trajectory.npz").unlink(missing_ok=True)
        trajectory_error = write_error_line(folder / "trajectory.npz", exc)
    summary = bag.summary_of(traj, counts, extras["outcome"], extras["refused"], extras["foreign"])
    if trajectory_error is not None:
        summary["trajectory_error"] = trajectory_error
    p50, p99 = percentiles(tick_latencies_ms(timed))
    summary.update(
        {
            "mode": "realtime" if realtime else "lockstep",
            "keep_alive": keep_alive,
            "ros_domain_id": int(env["ROS_DOMAIN_ID"]),
            "discovery_range": env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"),
            "startup_s": timing.get("startup_s"),
            "run_wall_s": timing.get("run_wall_s"),
            "tick_latency_ms_p50": p50,
            "tick_latency_ms_p99": p99,
            "hop_latency_ms": stage_latencies_ms(folder),
            "recorder_hop_latency_ms": hop_latencies_ms(timed),
            "controller_notes_ms": controller_notes_ms(folder),
            "summary_source": source,
            "run_complete": recorder.run_status is not None,
            "failure": failure_record(failure),
            "interrupted": interrupted,
            "exit_codes": exit_codes,
            "graph": endpoints,
            "run_folder": str(folder),
        }
    )
    return summary


def minimal_summary(
    error: BaseException,
    *,
    folder: Path,
    env: Mapping[str, str],
    timing: Mapping[str, float],
    failure: RunFailure | None,
    interrupted: str | None,
    exit_codes: Mapping[str, int | None],
) -> dict:
    """What ``summary.json`` holds when no figures could be computed.

    Parameters
    ----------
    error : BaseException
        Why :func:`summarise` failed.
    folder, env, timing, failure, interrupted, exit_codes
        As for :func:`summarise`.

    Returns
    -------
    dict
        ``failure`` (without ``kind``), ``interrupted``, ``summary_error``,
        ``exit_codes``, ``startup_s``, ``ros_domain_id``, ``run_folder``.
    """
    return {
        "failure": failure_record(failure, with_kind=False),
        "interrupted": interrupted,
        "summary_error": f"{type(error).__name__}: {error}",
        "exit_codes": exit_codes,
        "startup_s": timing.get("startup_s"),
        "ros_domain_id": int(env["ROS_DOMAIN_ID"]),
        "run_folder": str(folder),
    }


def write_summary(folder: Path, summary: Mapping) -> None:
    """Write ``<folder>/summary.json`` (indented JSON; anything else as its ``str``)."""
    (Path(folder) / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")


#: a file held in the run folder while the run goes on, so that summary.json fits on a disk the bag filled
SUMMARY_RESERVE = ".summary-reserve"
SUMMARY_RESERVE_BYTES = 64 * 1024  # a summary.json is 3-10 KiB


def reserve_summary_room(folder: Path) -> None:
    """Hold :data:`SUMMARY_RESERVE_BYTES` in the run folder (written, not sparse) until the summary is written."""
    try:
        with (Path(folder) / SUMMARY_RESERVE).open("wb") as fh:
            fh.write(bytes(SUMMARY_RESERVE_BYTES))
    except OSError:  # no room even for that: summary.json will say why it is missing
        release_summary_room(folder)


def release_summary_room(folder: Path) -> None:
    """Free the room :func:`reserve_summary_room` held."""
    try:
        (Path(folder) / SUMMARY_RESERVE).unlink(missing_ok=True)
    except OSError:
        pass


def try_write_summary(folder: Path, summary: Mapping) -> str | None:
    """:func:`write_summary` into the room :func:`reserve_summary_room` held; on a failed write
    (a full disk) no partial file is left and the reason comes back in one line (path, error,
    free space) instead of an exception."""
    path = Path(folder) / "summary.json"
    release_summary_room(folder)
    try:
        write_summary(folder, summary)
    except OSError as exc:
        try:
            path.unlink(missing_ok=True)
        except OSError:
            pass
        return write_error_line(path, exc)
    return None


def format_summary(s: Mapping, not_saved: Iterable[str] = ()) -> str:
    """A summary for a person: the run's figures in a few lines.

    Parameters
    ----------
    s : mapping
        A :func:`summarise` result.
    not_saved : iterable of str
        Files of the run folder that could not be written (``summary.json`` on a full disk).

    Returns
    -------
    str
        Lines: mode, simulated and wall time, q_max, theta_max, tick latency,
        held commands, fault, lost pen (when there are any), where it is saved.
    """
    lines = [
        f"node graph ({s['mode']}): {s['duration_sim_s']:.3f} s simulated, {s['samples']} samples, "
        f"{s['wall_s']:.3f} s wall ({s['realtime_factor']:.2f}x real time), start-up {s['startup_s'] or 0:.2f} s",
        f"  q_max     = {s['q_max']:.4f} rad   (max |pen angle|, 100 Hz samples)",
        f"  theta_max = {s['theta_max']:.4f} rad   (max |wrist angle|)",
        f"  tick latency p50 {s['tick_latency_ms_p50']:.2f} ms, p99 {s['tick_latency_ms_p99']:.2f} ms",
    ]
    if s.get("command_age_ms_max"):
        lines.append(
            f"  command age at the hand p50 {s['command_age_ms_p50']:.1f} ms, "
            f"p99 {s['command_age_ms_p99']:.1f} ms, max {s['command_age_ms_max']:.1f} ms"
        )
    if s.get("commands_held"):
        lines.append(f"  commands held (late): {s['commands_held']}")
    if s.get("commands_rejected"):
        lines.append(f"  commands rejected (not the answer to the published sample): {s['commands_rejected']}")
    if s.get("commands_foreign"):
        lines.append(f"  commands ignored (not from the run's /pen_controller): {s['commands_foreign']}")
    if s.get("second_controllers"):
        lines.append(f"  a second node named /pen_controller: {', '.join(s['second_controllers'])}")
    if s.get("fault"):
        lines.append(f"  plant fault: {s['fault']}")
    if s.get("pen_lost"):
        lines.append(f"  pen LOST at t = {s['t_lost']:.3f} s: {s['lost_reason']}")
    missing = set(not_saved) | ({"trajectory.npz"} if s.get("trajectory_error") else set())
    names = [n for n in ("bag", "trajectory.npz", "summary.json", "config.yaml") if n not in missing]
    lines.append(f"  saved: {s['run_folder']}/" + ", ".join(names))
    return "\n".join(lines)
