"""``pen-hand run`` (without ``--in-process``): the node graph, each node its own OS process.

:func:`run_graph` validates the configuration (nothing starts on a bad one),
creates a fresh run folder (never overwritten), picks a free ``ROS_DOMAIN_ID``
(printed, so ``ros2 topic list`` can join from another shell), confines the
graph to loopback and shared memory (a Fast DDS profile written to the run
folder, ``ROS_STATIC_PEERS`` ignored) unless ``network="subnet"`` opens it
(:mod:`pen_hand.ros.domain`), then

1. starts the four nodes ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller``
   and the recorder ``pen_hand`` as processes, all with the same priority
   (``python -m <module> --ros-args --params-file <run>/config.yaml``;
   :mod:`pen_hand.ros.processes`), which create their DDS participants
   together (:mod:`pen_hand.ros.barrier`); the recorder streams every topic to
   the bag and tells this process its counts on a pipe (:mod:`pen_hand.ros.recorder_link`:
   this process holds no DDS participant and no message);
2. waits until the graph is connected: every node announces on
   ``/diagnostics`` once all its endpoints are matched, and ``pen_sim``
   steps only after it has seen all of them;
3. runs until ``pen_sim`` reports the end of the run (duration reached, pen
   lost or plant fault; it writes its end-of-run report and exits by itself, code 0, once every
   subscriber has its messages), watching every process: a node that dies, or a
   pipeline stage that stops answering for
   :data:`~pen_hand.ros.watchdog.HANG_TIMEOUT_S`
   (:mod:`pen_hand.ros.watchdog`), is a failure, Ctrl-C an interruption;
4. stops the nodes, then the recorder (SIGINT, then SIGKILL after
   :data:`~pen_hand.ros.processes.STOP_GRACE_S`), which closes the bag (always
   readable) and writes its end-of-recording report, and writes ``summary.json``
   from the bag read back and ``pen_sim``'s report (:mod:`pen_hand.ros.run_summary`).
   In lockstep the bag must hold every message; in real time it is best effort, as
   rosbag2's: what a recorder that fell behind dropped is counted (``recorder_dropped``),
   never a failure of a run ``pen_sim`` completed.

This module only composes those parts, in steps: :class:`RunOptions` (what is
asked, checked before anything starts), :func:`prepare_run` (folder, domain,
environment; given back at the end), :class:`Graph` (its life: starting,
stepping, draining, stopping), :func:`report_run` (``summary.json``) and
:func:`finish_run` (what is said, the exit code).

Run folder: ``bag/`` (rosbag2, MCAP), ``config.yaml`` (the resolved
configuration every node read), ``summary.json`` (the in-process summary's
keys computed from the bag, message counts per topic, timing,
failure if any, the graph's endpoints), ``recording.json`` (the recorder's end-of-recording
report: counts per topic, drops, strangers), ``logs/<node>.log`` (and ``logs/pen_sim.outcome.json``,
the simulator's end-of-run report, or ``logs/pen_sim.stopped.json``, its counts when it was stopped
before the run's end).

Exit code: 0 done, 1 a node died or hung (or the state ran away), 2 bad input, 128 + the signal's
number when one stopped the run (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).
"""

from __future__ import annotations

import time
from typing import Any

from pen_common.core.params import Config
from pen_hand.ros.live_graph import STARTUP_TIMEOUT_S, Graph
from pen_hand.ros.run_failure import RunFailure
from pen_hand.ros.run_finish import finish_run, report_run
from pen_hand.ros.run_options import RunOptions
from pen_hand.ros.run_setup import Interrupts, prepare_run

__all__ = [
    "STARTUP_TIMEOUT_S",
    "RunFailure",
    "RunOptions",
    "Graph",
    "prepare_run",
    "finish_run",
    "run_graph",
]


def run_graph(cfg: Config, **options: Any) -> int:
    """Run the node graph (see the module docstring); returns the exit code.

    Parameters
    ----------
    cfg : Config
        The validated configuration every node reads (written to the run folder).
    **options
        The fields of :class:`RunOptions`, by keyword: ``duration``, ``out``, ``realtime``,
        ``keep_alive``, ``quiet``, ``progress``, ``print_summary``, ``foxglove_port``,
        ``network``, ``rt_priority``, ``ignore_signals_after`` (an unknown one is a TypeError).

    Raises
    ------
    ConfigError, RunFolderError
        Bad duration, ``$PEN_HAND_HANG_TIMEOUT``, network, priority or run folder, before any process starts.
    """
    entered = {"entered": time.time()}
    opts, cfg = RunOptions(**options).resolved(cfg)
    # the handlers are caught first and restored last: they stay through prepare_run's clean-up until the
    # exit code is decided and said, so a late Ctrl-C never replaces the first cause (Interrupts)
    with Interrupts(ignore_after=opts.ignore_signals_after) as interrupts, prepare_run(cfg, opts, marks=entered) as run:
        with Graph(run=run, cfg=cfg, options=opts, interrupts=interrupts) as g:
            ended = g.live()
            report = report_run(g, ended, run, cfg, opts)
        return finish_run(report, opts, run.folder)
