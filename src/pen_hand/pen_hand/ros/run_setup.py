"""Before a graph runs and after it: the run folder, the domain, the environment, the signals.

:func:`prepare_run` is a context manager: on entry it opens the Foxglove server
when asked (a taken port is refused before anything is written; the graph hands the port over to the
recorder's process, which serves it), creates a
fresh run folder with the resolved ``config.yaml`` and the room
``summary.json`` needs on a full disk, reserves a free ``ROS_DOMAIN_ID`` (a
lock held until the run is over, so a parallel run cannot pick it), writes the
loopback-only Fast DDS profile unless ``network="subnet"``, points ROS 2's
log files (``ROS_LOG_DIR``, unless the user set it) into the run folder's
``logs/ros``, and sets this process's own environment (the recorder's participant reads the same); it
says where the graph is and how to watch it.  On exit it gives all of it back.
:class:`Interrupts` catches SIGINT, SIGTERM and SIGHUP (the terminal closed)
while a run is on (the graph stops by itself, the bag is closed and
``summary.json`` written, instead of a KeyboardInterrupt at any bytecode or,
for SIGHUP, the process ending at once).  No rclpy.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from pen_common.core.params import Config
from pen_hand.core.runfolder import new_run_folder, write_first_file
from pen_hand.ros import served_process
from pen_hand.ros.domain import (
    NETWORK_ENV,
    DomainReservation,
    check_rmw,
    dropped_settings,
    graph_environment,
    reserve_domain_id,
    write_loopback_profile,
)
from pen_hand.ros.foxglove_bridge import FoxgloveBridge
from pen_hand.ros.run_options import RunOptions
from pen_hand.ros.run_summary import release_summary_room, reserve_summary_room

__all__ = ["PreparedRun", "prepare_run", "Interrupts", "network_record", "say_foxglove", "signal_exit_code"]


@dataclass(frozen=True, kw_only=True)
class PreparedRun:
    """Where a run happens, as :func:`prepare_run` set it up.

    Attributes
    ----------
    folder : Path
        The fresh run folder (``config.yaml`` written).
    env : dict
        The graph's environment (this process's, plus ``ROS_DOMAIN_ID`` and the network's variables).
    network : str
        ``localhost`` or ``subnet``.
    profile : Path or None
        The run's Fast DDS profile (``localhost``), else None.
    bridge : FoxgloveBridge or None
        The Foxglove WebSocket server (``foxglove_port``), else None.
    say : callable
        Prints a progress line (nothing when quiet).
    marks : dict
        Wall-clock times [s since the epoch] of the run's steps, filled as they happen
        (``summary.json``'s ``timing``; ``benchmarks/graph_speed.py`` reads them).
    """

    folder: Path
    env: dict[str, str]
    network: str
    profile: Path | None
    bridge: FoxgloveBridge | None
    say: Callable[[str], None]
    marks: dict[str, float] = field(default_factory=dict)

    def mark(self, step: str) -> None:
        """Note that ``step`` happened now."""
        self.marks[step] = time.time()

    @property
    def domain_id(self) -> int:
        """The run's ``ROS_DOMAIN_ID``."""
        return int(self.env["ROS_DOMAIN_ID"])


def network_record(network: str, profile: Path | None, shm_removed: list[str]) -> dict:
    """``summary.json``'s ``network``: the mode, the run's Fast DDS profile, the shared-memory files
    its killed nodes left and the orchestrator removed."""
    return {
        "mode": network,
        "profile": str(profile) if profile is not None else None,
        "shm_files_removed": len(shm_removed),
    }


def _quiet_or_say(quiet: bool) -> Callable[[str], None]:
    def say(text: str) -> None:
        if not quiet:
            print(text, flush=True)

    return say


def _set_own_environment(env: dict[str, str]) -> None:
    """This process's environment as the graph's: the recorder's participant reads the same profile
    (Fast DDS loads it at the first one)."""
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    if LOG_DIR_ENV in env:
        os.environ[LOG_DIR_ENV] = env[LOG_DIR_ENV]
    for key in NETWORK_ENV:
        if key in env:
            os.environ[key] = env[key]
        else:
            os.environ.pop(key, None)


#: ROS 2's variable for the folder of its log files (rcl's logging); default ``$ROS_HOME/log``, else ``~/.ros/log``
LOG_DIR_ENV = "ROS_LOG_DIR"
#: where a run's processes write ROS 2's log files when the user has not set :data:`LOG_DIR_ENV`: inside
#: the run folder, which is known to be writable (a read-only, unset or impossible ``HOME`` otherwise ends
#: every node in rcl's "failed to initialize logging")
ROS_LOG_SUBDIR = "logs/ros"


@contextmanager
def prepare_run(cfg: Config, options: RunOptions, *, marks: dict[str, float] | None = None) -> Iterator[PreparedRun]:
    """The run folder, the domain and the environment of one run (see the module docstring).

    Parameters
    ----------
    cfg : Config
        The run's configuration (written to ``<folder>/config.yaml``).
    options : RunOptions
        Resolved (:meth:`RunOptions.resolved`).
    marks : dict, optional
        Step times noted before this (``entered``); the run's own are added.

    Raises
    ------
    RunFolderError
        The run folder exists and is not empty, or cannot be made.
    OSError
        The Foxglove port is taken, or ``$PEN_HAND_NODE_SERVER`` names a socket no node server listens on.
    """
    say = _quiet_or_say(options.quiet)
    check_rmw(options.network)  # an rmw not installed would end every node in rcl's raw exit 102
    served_process.check_server()  # a node server named and not there: refused before the run folder
    bridge = FoxgloveBridge(cfg, options.foxglove_port) if options.foxglove_port is not None else None
    reservation: DomainReservation | None = None
    folder: Path | None = None
    log_dir_before: Any = ...  # not looked at yet
    try:
        folder = new_run_folder(options.out, "graph")
        write_first_file(folder, "config.yaml", cfg.write)  # a disk already full: refused now, in one line
        reserve_summary_room(folder)  # summary.json fits even when the bag fills the disk
        reservation = reserve_domain_id()
        profile = write_loopback_profile(folder) if options.network == "localhost" else None
        env = graph_environment(reservation.domain, network=options.network, profile=profile)
        log_dir_before = os.environ.get(LOG_DIR_ENV)
        if not log_dir_before:
            env[LOG_DIR_ENV] = str(folder / ROS_LOG_SUBDIR)
        _set_own_environment(env)
        run = PreparedRun(
            folder=folder,
            env=env,
            network=options.network,
            profile=profile,
            bridge=bridge,
            say=say,
            marks=dict(marks or {}),
        )
        run.mark("prepared")
        _say_where(run, options, dropped_settings(options.network))
        yield run
    finally:
        if bridge is not None:
            bridge.close()
        if reservation is not None:
            reservation.release()
        if folder is not None:
            release_summary_room(folder)
        if log_dir_before is None:
            os.environ.pop(LOG_DIR_ENV, None)
        elif log_dir_before is not ...:
            os.environ[LOG_DIR_ENV] = log_dir_before


def _say_where(run: PreparedRun, options: RunOptions, ignored: list[str]) -> None:
    """The domain and how to watch it, the settings ignored, the folder."""
    env = run.env
    if run.profile is not None:
        where = f"network localhost: loopback and shared memory only ({run.profile.name}; --network subnet opens it)"
        watch = f"export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
    else:
        where = f"network subnet: ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
        watch = f"export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}"
    run.say(f"pen-hand: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} {where}  (watch: {watch}; ros2 topic list)")
    if ignored:
        run.say(f"pen-hand: ignored on loopback: {', '.join(ignored)} (--network subnet uses them)")
    run.say(f"pen-hand: run folder {run.folder}")


def say_foxglove(url: str, quiet: bool) -> None:
    """The Foxglove server's address, once it listens (in the recorder's process: the port was checked free
    by :func:`prepare_run`, then handed over); said even with --json (on stderr then): a client needs the
    port, and 0 picks one."""
    print(
        f"pen-hand: Foxglove WebSocket server on {url} (Foxglove: Open connection, "
        f"Foxglove WebSocket, {url}; layout: config/foxglove/pen_hand_layout.json)",
        file=sys.stderr if quiet else sys.stdout,
        flush=True,
    )


def signal_exit_code(name: str) -> int:
    """The exit code of a run a signal stopped: 128 + its number, as a shell reports a process that
    signal ended (130 SIGINT, 143 SIGTERM, 129 SIGHUP)."""
    try:
        return 128 + int(signal.Signals[name])
    except KeyError:
        return 128 + int(signal.SIGINT)


class Interrupts:
    """SIGINT, SIGTERM and SIGHUP, caught while entered: :attr:`signal` names the last one (None: none came).

    SIGHUP (the terminal was closed) ends a run as Ctrl-C does: its default action would end the
    orchestrator at once, leaving no ``summary.json`` and a bag that needs repair.

    The handlers stay until the exit code is decided and said (the context's end): a Ctrl-C that
    lands after a failure was found, while it is reported, must not replace the first cause.
    ``ignore_after``: at the end the signals are ignored instead of given back (the ``pen-hand`` command,
    whose process ends with that exit code: a Ctrl-C between the end and the exit would otherwise raise
    KeyboardInterrupt and end it by SIGINT, the first cause lost); a library caller gets its handlers back.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self, ignore_after: bool = False) -> None:
        self.signal: str | None = None
        self.ignore_after = ignore_after
        self._old: dict[int, Any] = {}

    def _caught(self, signum: int, frame: FrameType | None) -> None:
        self.signal = signal.Signals(signum).name

    def __enter__(self) -> Interrupts:
        # a SIGHUP ignored on entry stays ignored: `nohup pen-hand run ...` asked to outlive its terminal
        watched = [s for s in self.SIGNALS if not (s == signal.SIGHUP and signal.getsignal(s) == signal.SIG_IGN)]
        self._old = {s: signal.signal(s, self._caught) for s in watched}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, signal.SIG_IGN if self.ignore_after else h)
