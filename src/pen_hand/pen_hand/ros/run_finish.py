"""After the graph stopped: the run's final failure, its ``summary.json``, what is said, the exit code.

:func:`report_run` decides the run's failure once the recorder has closed the bag (the
simulator must have reported the end of the run; in lockstep the bag must hold every message,
in real time it is best effort: what a late recorder dropped is counted) and writes
``summary.json`` and ``trajectory.npz`` from the bag and the simulator's report (a minimal summary when no
figures could be computed: the outcome must still be written down);
:func:`finish_run` prints the summary and the failure and returns the exit
code: 0 done, 1 a node died or hung (or the plant faulted), 128 + the signal's
number when one stopped it (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP: the terminal
closed; 0 for ``keep_alive``, which runs until a Ctrl-C or SIGTERM).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

from pen_common.core.params import Config
from pen_common.core.sources import merge_strangers
from pen_common.ros import graph
from pen_hand.ros.live_graph import Ended, Graph
from pen_hand.ros.recorder_link import RecorderLink
from pen_hand.ros.run_failure import RunFailure, recording_stopped
from pen_hand.ros.run_options import RunOptions
from pen_hand.ros.run_setup import PreparedRun, network_record, signal_exit_code
from pen_hand.ros.run_summary import format_summary, minimal_summary, summarise, try_write_summary

__all__ = ["RUN_STEPS", "RunReport", "final_failure", "step_durations", "report_run", "finish_run"]

#: the run's steps as ``summary.json``'s ``timing.steps_s`` gives them: (name, mark at its start, mark at its end)
RUN_STEPS = (
    ("prepare", "entered", "prepared"),  # run folder, domain, environment
    ("process_start", "prepared", "spawned"),  # the four processes forked
    ("node_imports", "spawned", "released"),  # every node and the recorder imported (the start barrier)
    ("discovery", "released", "connected"),  # DDS discovery, every endpoint matched, the first /clock
    ("stepping", "connected", "final_word"),  # the run itself
    ("drain", "final_word", "drained"),  # the recorder catching up
    ("stop_nodes", "drained", "nodes_stopped"),  # every node stopped (SIGINT, its teardown)
    ("stop_recorder", "nodes_stopped", "stopped"),  # then the recorder (it closes the bag)
    ("bag_close", "stopped", "bag_closed"),  # the recording's end judged (its report and the simulator's)
    ("decode", "bag_closed", "decoded"),  # the recorded messages the summary reads, decoded
    ("trajectory_rebuild", "decoded", "rebuilt"),  # every sample's record from the messages
    ("trajectory_save", "rebuilt", "saved"),  # trajectory.npz
    ("summary", "saved", "summarised"),  # the figures (latencies, hops)
)


@dataclass(frozen=True)
class RunReport:
    """What :func:`finish_run` says: the summary (None when no figures could be computed), why
    ``summary.json`` could not be written (None: it was), the failure and the interruption."""

    summary: dict | None
    summary_unwritten: str | None
    failure: RunFailure | None
    interrupted: str | None


def final_failure(
    recorder: RecorderLink | None, failure: RunFailure | None, interrupted: str | None, keep_alive: bool
) -> RunFailure | None:
    """The run's failure once stopped (the recorder closed the bag): the simulator must have reported the end
    of the run and, in lockstep, the bag must hold every message (in real time it is best effort, as
    rosbag2's: a late recorder's drops are counted, never a failure of a run the simulator completed)."""
    if recorder is not None:
        if failure is None and recorder.write_error is not None:  # closing the bag failed (a full disk)
            failure = RunFailure(None, recording_stopped(recorder))
        if failure is None and interrupted is None and not recorder.run_status:
            failure = RunFailure(None, "the simulator did not report the end of the run")
        if failure is None and interrupted is None:
            missing = recorder.missing()
            if missing:
                failure = RunFailure(
                    graph.RECORDER,
                    "the bag misses messages the graph published: " + ", ".join(f"{t} {n}" for t, n in missing.items()),
                )
    if interrupted and not keep_alive:
        failure = failure or RunFailure(None, f"interrupted by {interrupted}")
    return failure


def step_durations(marks: dict[str, float]) -> dict[str, float]:
    """Seconds per step of :data:`RUN_STEPS` whose both marks were noted (a run that failed early has fewer)."""
    return {name: marks[b] - marks[a] for name, a, b in RUN_STEPS if a in marks and b in marks}


def report_run(g: Graph, ended: Ended, run: PreparedRun, cfg: Config, options: RunOptions) -> RunReport:
    """Close the bag, decide the failure, write ``summary.json`` (and ``trajectory.npz``); nothing printed
    but the step's line and, when no figures could be computed, why."""
    g.say("pen-hand: nodes stopped; writing the summary and trajectory.npz from the bag")
    interrupted = ended.interrupted
    failure = final_failure(g.recorder, ended.failure, interrupted, options.keep_alive)
    run.mark("bag_closed")
    folder, env = run.folder, run.env
    try:
        if g.recorder is None:
            raise RuntimeError("the graph did not start")
        summary = summarise(
            g.recorder,
            cfg,
            folder=folder,
            realtime=options.realtime,
            keep_alive=options.keep_alive,
            env=env,
            timing=g.timing,
            failure=failure,
            interrupted=interrupted,
            exit_codes=g.exit_codes,
            endpoints=g.graph_endpoints,
            mark=run.mark,
        )
    except Exception as exc:  # the run's outcome must still be written down
        minimal = minimal_summary(
            exc,
            folder=folder,
            env=env,
            timing=g.timing,
            failure=failure,
            interrupted=interrupted,
            exit_codes=g.exit_codes,
        )
        minimal["killed"] = g.killed  # what was killed, and where it was, even when no figures could be computed
        unwritten = try_write_summary(folder, minimal)
        print(f"pen-hand: no figures for this run ({minimal['summary_error']})", file=sys.stderr)
        if failure is None and not interrupted:
            failure = RunFailure(None, minimal["summary_error"])
        return RunReport(summary=None, summary_unwritten=unwritten, failure=failure, interrupted=interrupted)
    summary["foreign_nodes"] = sorted(merge_strangers(g.foreign_nodes, g.recorder.strangers if g.recorder else [])[0])
    summary["network"] = network_record(run.network, run.profile, g.processes.shm_removed)
    summary["scheduling"] = {"rt_priority": options.priority, "nodes": g.scheduling}
    summary["killed"] = g.killed  # {} when every process ended by itself
    run.mark("summarised")
    summary["timing"] = {"at_unix_s": dict(run.marks), "steps_s": step_durations(run.marks)}
    unwritten = try_write_summary(folder, summary)
    return RunReport(summary=summary, summary_unwritten=unwritten, failure=failure, interrupted=interrupted)


def finish_run(report: RunReport, options: RunOptions, folder: Path) -> int:
    """Say the summary (JSON when quiet) and the failure; the exit code.

    Returns
    -------
    int
        0 done; 1 a failure, a plant fault or a runaway of a run that kept the pen; 128 + the signal's number when one interrupted it
        (0 when ``keep_alive`` and the signal is not SIGHUP).
    """
    summary, failure, interrupted = report.summary, report.failure, report.interrupted
    if summary is not None and options.print_summary:
        if options.quiet:
            _say(json.dumps(summary, indent=2, default=str), sys.stdout)
        else:
            _say(format_summary(summary, not_saved=["summary.json"] if report.summary_unwritten else []), sys.stdout)
    if report.summary_unwritten is not None:  # a full disk: said, not a traceback
        _say(f"pen-hand: summary.json not written: {report.summary_unwritten}")
    if failure is not None and failure.node is not None:
        _say(f"pen-hand: FAILED: node {failure.node}: {failure.reason}")
    elif failure is not None and not interrupted:
        _say(f"pen-hand: FAILED: {failure.reason}")
    if interrupted:
        _say(f"pen-hand: interrupted ({interrupted}); graph stopped, bag closed: {folder}")
        # --keep-alive is ended on purpose (Ctrl-C, a service manager's SIGTERM); a closed terminal is not
        return 0 if options.keep_alive and interrupted != "SIGHUP" else signal_exit_code(interrupted)
    if failure is not None:
        return 1
    # a runaway fails a run that would otherwise say the pen was kept; a lost pen is the outcome either way
    runaway_kept = summary and summary.get("runaway") and not summary.get("pen_lost")
    return 1 if summary and (summary.get("fault") or runaway_kept) else 0


def _say(text: str, stream=None) -> None:
    """Print ``text`` (to stderr by default); a terminal that was closed (SIGHUP: EIO) or a reader that
    went away (EPIPE) loses the words, never the exit code nor the run folder already written."""
    try:
        print(text, file=stream if stream is not None else sys.stderr, flush=True)
    except OSError:
        pass
