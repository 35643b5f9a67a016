"""``summary.json`` of a node-graph run, and its printed form.

Why this file is over 300 lines: computing, writing (with its reserved room) and printing ``summary.json`` share its keys.

:func:`summarise` computes the in-process summary's keys from the bag (read back
once the recorder closed it) and the simulator's end-of-run report, and
adds the graph's own: mode, domain, start-up and run wall times, tick
latencies, what the recorder dropped, failure, exit codes, endpoints.  :func:`minimal_summary` is what is
written when no figures could be computed (the run's outcome must still be
written down).  :func:`format_summary` prints a summary for a person.  No rclpy.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from pen_common.core.params import Config
from pen_common.ros import graph
from pen_hand.core.diskspace import write_error_line
from pen_hand.core.runaway import runaway_reason
from pen_hand.ros import bag
from pen_hand.ros.recorder_link import sim_stopped_report
from pen_hand.ros.run_failure import RunFailure, failure_record
from pen_hand.ros.run_latency import (
    HOPS,
    controller_notes_ms,
    hop_latencies_ms,
    percentiles,
    stage_latencies_ms,
    superseded_counts,
    tick_latencies_ms,
)

__all__ = [
    "summarise",
    "minimal_summary",
    "write_summary",
    "try_write_summary",
    "reserve_summary_room",
    "release_summary_room",
    "format_summary",
]


#: the topics whose fields the summary reads (:func:`pen_hand.ros.bag.trajectory_from_messages`, the
#: hops of :func:`~pen_hand.ros.run_latency.hop_latencies_ms`); every other topic is only counted, so its
#: messages stay undecoded bytes (decoding them was over half the decode: the scene's markers alone 40 %)
DECODED_TOPICS = frozenset(
    bag.TRUTH_TOPICS
    + bag.PERCEPTION_TOPICS
    + bag.ESTIMATE_TOPICS
    + (graph.STAMPED_COMMAND_TOPIC, graph.REFERENCE_TOPIC, graph.CLOCK_TOPIC, graph.DIAGNOSTICS_TOPIC)
    + (bag.PARAMETER_EVENTS_TOPIC,)
    + tuple(topic for _, a, b in HOPS for topic in (a, b))
)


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
    mark: Callable[[str], None] = lambda step: None,
) -> dict:
    """The whole ``summary.json`` of a run; also writes the run's ``trajectory.npz``.

    Parameters
    ----------
    recorder : pen_hand.ros.recorder_link.RecorderLink
        The recorder's last state (its end-of-recording report) and the simulator's outcome.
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
    mark : callable, optional
        Called with ``"decoded"``, ``"rebuilt"`` and ``"saved"`` as those steps end (the run's time budget).

    Returns
    -------
    dict
        The in-process summary's keys plus the graph's.
    """
    # (topic, log time, message, sender, receive time): the receive time is the MCAP publish time
    decoded = list(bag.read_sourced_messages(folder / "bag", receive_times=True, decode=DECODED_TOPICS))
    source = "bag (rosbags)"
    mark("decoded")
    wall = recorder.wall_clock()  # the bag's log time is sim time: wall_s from the recorder's receive times
    wall_ns = (int(wall[bag.WALL_KEYS[0]]), int(wall[bag.WALL_KEYS[1]])) if wall else bag.bag_wall_ns(folder / "bag")
    # the simulator's end-of-run report; of a run stopped before its end (Ctrl-C), the report it wrote as
    # it stopped, for its counts only (commands refused, strangers: what the bag does not hold), the
    # rest (t_end, the pen lost) from the bag as before, so that the bag alone gives the same figures
    stopped = None if recorder.outcome() else sim_stopped_report(folder)
    counted = None if stopped is None else {k: stopped.get(k) for k in bag.SIM_REPORT_KEYS}
    traj, counts, extras = bag.trajectory_from_messages(
        decoded, cfg, outcome=recorder.outcome() or counted, wall_ns=wall_ns, lockstep=not realtime
    )
    mark("rebuilt")
    # the receive-time figures: the expected publishers' messages at the recorder's wall-clock receive times
    timed = [(m[0], m[4], m[2]) for m in decoded if m[3] is None]
    # the same record an in-process run writes (its 100 Hz samples: the bag has no 1 kHz rows)
    trajectory_error = None
    try:
        traj.save(folder / "trajectory.npz")
    except OSError as exc:  # a full disk: the figures still go to summary.json if it fits (issue 11)
        (folder / "trajectory.npz").unlink(missing_ok=True)
        trajectory_error = write_error_line(folder / "trajectory.npz", exc)
    mark("saved")
    foreign = bag.foreign_counts(folder / "bag", extras["foreign"], recorder.foreign)
    summary = bag.summary_of(traj, counts, extras["outcome"], extras["refused"], foreign, extras["live_changes"])
    bounds = cfg.run.runaway
    summary["runaway"] = runaway_reason(traj, bounds.max_pen_angle, bounds.max_wrist_speed)
    if trajectory_error is not None:
        summary["trajectory_error"] = trajectory_error
    p50, p99 = percentiles(tick_latencies_ms(folder))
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
            # real time: messages of the run's publishers a late recorder did not record, per topic
            "recorder_dropped": recorder.dropped(),
            # real time: samples each node dropped unfinished, a newer one done first (its timing log's marks)
            "superseded": superseded_counts(folder),
            "samples_simulated": (recorder.outcome() or stopped or {}).get("samples"),
            "outcome_source": (
                "recorded"
                if recorder.recorded_outcome is not None
                else "pen_sim report"
                if recorder.outcome()
                else "pen_sim report when stopped"
                if stopped
                else None
            ),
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


def _finite(value) -> bool:
    """A number to print (a run that failed before stepping has none: NaN or None)."""
    return isinstance(value, int | float) and math.isfinite(value)


def _fixed(value, digits: int) -> str:
    """``value`` with ``digits`` decimals, or "n/a" when there is none."""
    return f"{value:.{digits}f}" if _finite(value) else "n/a"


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
    wall = f"{s['wall_s']:.3f} s wall" if _finite(s.get("wall_s")) else "no wall time measured"
    if _finite(s.get("realtime_factor")):
        wall += f" ({s['realtime_factor']:.2f}x real time)"
    lines = [
        f"node graph ({s['mode']}): {_fixed(s.get('duration_sim_s'), 3)} s simulated, {s['samples']} samples, "
        f"{wall}, start-up {s['startup_s'] or 0:.2f} s",
    ]
    if _finite(s.get("q_max")):
        lines += [
            f"  q_max     = {s['q_max']:.4f} rad   (max |pen angle|, 100 Hz samples)",
            f"  theta_max = {_fixed(s.get('theta_max'), 4)} rad   (max |wrist angle|)",
        ]
    else:
        lines.append("  q_max, theta_max: no sample recorded")
    if _finite(s.get("tick_latency_ms_p50")):
        lines.append(
            f"  tick latency (sample sent -> its command back at pen_sim) p50 {s['tick_latency_ms_p50']:.2f} ms, "
            f"p99 {_fixed(s.get('tick_latency_ms_p99'), 2)} ms"
        )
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
    if s.get("second_simulators"):
        lines.append(f"  a second node named /pen_sim joined (refused to step): {s['second_simulators']}")
    if s.get("recorder_dropped"):
        dropped = s["recorder_dropped"]
        topic, most = max(dropped.items(), key=lambda kv: kv[1])
        lines.append(
            f"  recorder late: {sum(dropped.values())} messages of {len(dropped)} topics not in the bag (most: "
            f"{most} of {topic}; pen_sim ran {s.get('samples_simulated')} samples) (real time: the bag is best "
            "effort; the outcome is pen_sim's own report)"
        )
    if s.get("fault"):
        lines.append(f"  plant fault: {s['fault']}")
    if s.get("runaway"):
        lines.append(f"  RUNAWAY: the state left its physical bounds: {s['runaway']}")
    if s.get("pen_lost"):
        lines.append(f"  pen LOST at t = {s['t_lost']:.3f} s: {s['lost_reason']}")
    missing = set(not_saved) | ({"trajectory.npz"} if s.get("trajectory_error") else set())
    names = [n for n in ("bag", "trajectory.npz", "summary.json", "config.yaml") if n not in missing]
    lines.append(f"  saved: {s['run_folder']}/" + ", ".join(names))
    return "\n".join(lines)
