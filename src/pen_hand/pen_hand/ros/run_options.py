"""What a ``pen-hand run`` of the node graph is asked to do: :class:`RunOptions`.

Frozen and keyword-only, so that a caller names every choice
(``RunOptions(duration=5.0, realtime=True)``) and nothing changes it once the
run has begun; :meth:`RunOptions.resolved` checks every input before anything
starts and derives what the run's steps read (the duration the configuration
gives, ``keep_alive`` implying real time, the simulated seconds to stop after).
No rclpy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from pen_common.core.params import Config, check_duration
from pen_common.core.schema import ConfigError
from pen_hand.ros.barrier import startup_timeout_s
from pen_hand.ros.domain import NETWORKS
from pen_hand.ros.processes import allow_foreign
from pen_hand.ros.watchdog import hang_timeout_s

__all__ = ["RunOptions"]


@dataclass(frozen=True, kw_only=True)
class RunOptions:
    """How one run of the node graph goes (the keywords of :func:`pen_hand.ros.orchestrator.run_graph`).

    Attributes
    ----------
    duration : float, optional
        Simulated seconds; default ``pen_hand.duration`` of the configuration.
    out : path-like, optional
        Run folder (absent or empty); default ``runs/<timestamp>-graph``.
    realtime : bool
        Pace the simulator by the wall clock instead of lockstep.
    keep_alive : bool
        Real time until Ctrl-C (implies ``realtime``).
    quiet : bool
        Print only the JSON summary.
    progress : bool
        Show a progress bar of the recorded samples (not with ``keep_alive``).
    print_summary : bool
        Print the summary at the end (JSON when ``quiet``); False for a caller that
        reads ``summary.json`` and says what it needs itself (``sweep --graph``).
    foxglove_port : int, optional
        Serve every topic over the Foxglove WebSocket protocol on 127.0.0.1 at this port
        (0: any free port; printed) for the run's life (:mod:`pen_hand.ros.foxglove_bridge`).
    network : str
        ``localhost`` (default): every process binds loopback and shared memory only, through the
        Fast DDS profile written to ``<run>/fastdds_profile.xml``; ``ROS_STATIC_PEERS`` is ignored.
        ``subnet``: Fast DDS's defaults, ``ROS_STATIC_PEERS`` honoured (:mod:`pen_hand.ros.domain`).
    rt_priority : int
        Real time only: 0 (default) the nodes run at normal priority; 1-99 they ask for
        ``SCHED_FIFO`` at this priority (refused without the privilege: said, and recorded in
        ``summary.json``'s ``scheduling``) [A-rt-priority].
    ignore_signals_after : bool
        SIGINT, SIGTERM and SIGHUP stay ignored once the run has ended (its exit code decided and said):
        for the ``pen-hand`` command, whose process then exits with that code; False (default): the
        caller's handlers are given back (:class:`pen_hand.ros.run_setup.Interrupts`).
    """

    duration: float | None = None
    out: str | Path | None = None
    realtime: bool = False
    keep_alive: bool = False
    quiet: bool = False
    progress: bool = False
    print_summary: bool = True
    foxglove_port: int | None = None
    network: str = "localhost"
    rt_priority: int = 0
    ignore_signals_after: bool = False

    def resolved(self, cfg: Config) -> tuple[RunOptions, Config]:
        """These options checked and completed, and the configuration with their duration.

        Returns
        -------
        (RunOptions, Config)
            ``duration`` set (the configuration's when None), ``realtime`` true when
            ``keep_alive``; the configuration with ``pen_hand.duration`` = that duration.

        Raises
        ------
        ConfigError
            Bad duration, ``$PEN_HAND_HANG_TIMEOUT``, ``$PEN_HAND_STARTUP_TIMEOUT``, ``$PEN_HAND_ALLOW_FOREIGN``, network or
            priority (one line naming it), before any process starts or any file is written.
        """
        duration = check_duration(self.duration) if self.duration is not None else cfg.get("pen_hand.duration")
        cfg = cfg.with_overrides({"pen_hand.duration": duration})
        try:
            hang_timeout_s()  # a bad $PEN_HAND_HANG_TIMEOUT is refused before any process starts
            startup_timeout_s()  # and a bad $PEN_HAND_STARTUP_TIMEOUT
            allow_foreign()  # and a bad $PEN_HAND_ALLOW_FOREIGN
            if self.network not in NETWORKS:
                raise ValueError(f"--network {self.network!r}: allowed: {', '.join(NETWORKS)}")
            if not (isinstance(self.rt_priority, int) and 0 <= self.rt_priority <= 99):
                raise ValueError(f"rt_priority = {self.rt_priority!r}: allowed: an integer 0 (off) to 99")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        return dataclasses.replace(self, duration=duration, realtime=self.realtime or self.keep_alive), cfg

    @property
    def stop_after(self) -> float:
        """Simulated seconds the simulator runs (0: until stopped, ``keep_alive``)."""
        return 0.0 if self.keep_alive else float(self.duration or 0.0)

    @property
    def priority(self) -> int:
        """The ``SCHED_FIFO`` priority the nodes ask for: :attr:`rt_priority` in real time, else 0."""
        return self.rt_priority if self.realtime else 0

    @property
    def progress_bar(self) -> bool:
        """Whether a progress bar is shown (asked for, and the run is bounded)."""
        return self.progress and self.stop_after > 0
