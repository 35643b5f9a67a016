"""What the kernel says of a process: its CPU time and run state (``/proc/PID/stat``).

A slow process and a stuck one look alike from outside the graph (no messages); the kernel tells
them apart: a slow one's CPU time grows, a stopped one (SIGSTOP, state ``T``) or one blocked on a
lock (state ``S`` with no CPU time added) does not.  Linux only; elsewhere every answer is None
(nothing is then concluded).  No rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

__all__ = ["ProcStat", "read", "alive", "STOPPED_STATES", "BUSY_CPU_FRACTION", "STOPPED_FOR_S"]

#: ``T`` stopped by a signal, ``t`` stopped by a tracer
STOPPED_STATES = ("T", "t")
#: a process that used less than this fraction of a core over a window is blocked, not busy: an idle node
#: waiting for its input wakes 20 times a second (``spin.SPIN_SLICE_S``) and uses well under 1 % (the watchdog's hang test and the
#: stop grace's both read it here)
BUSY_CPU_FRACTION = 0.05
#: a node found stopped (SIGSTOP) this long while the graph starts or connects is named at once, and
#: SIGKILLed as hung (a stopped process cannot act on SIGINT) [s]
STOPPED_FOR_S = 1.0
_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 0.01


@dataclass(frozen=True)
class ProcStat:
    """One reading: ``state`` (R running, S sleeping, D disk, T stopped, Z zombie, ...),
    ``cpu_s``, user + system CPU seconds of the process so far, and ``ppid``, its parent's pid."""

    state: str
    cpu_s: float
    ppid: int

    @property
    def stopped(self) -> bool:
        """Stopped by a signal or a tracer: it makes no progress until continued."""
        return self.state in STOPPED_STATES


def read(pid: int) -> ProcStat | None:
    """``/proc/<pid>/stat`` of ``pid``; None when the process is gone or the file cannot be read."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            text = f.read().decode("ascii", "replace")
    except OSError:
        return None
    # "pid (comm) state ...": comm may hold spaces and parentheses, so split after the last ")"
    fields = text[text.rfind(")") + 2 :].split()
    try:
        # fields[0] is field 3 (state), fields[1] field 4 (ppid); utime and stime are fields 14 and 15
        return ProcStat(state=fields[0], cpu_s=(int(fields[11]) + int(fields[12])) * _TICK_S, ppid=int(fields[1]))
    except (IndexError, ValueError):
        return None


def alive(pid: int) -> bool:
    """Whether ``pid`` exists and has not ended (a zombie, ended but not yet reaped, has)."""
    stat = read(pid)
    return stat is not None and stat.state != "Z"
