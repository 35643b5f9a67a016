"""The orchestrator's side of the recorder process: its state, read from its status pipe, and the run's outcome.

The recorder (:mod:`pen_hand.ros.recorder`) runs as a process of its own and sends its state
(:meth:`pen_hand.ros.recorder.Recorder.status`) as one JSON line every
:data:`~pen_hand.ros.recorder.STATUS_PERIOD_S` on a pipe whose write end it inherits
(:data:`STATUS_FD_ENV`).  :class:`RecorderLink` holds the read end: :meth:`RecorderLink.poll` waits
up to a time-out for lines and keeps the latest state, and its attributes answer what the
orchestrator asks (counts per topic for the watchdog, the simulator's final word, a failed
write, the strangers seen).  After the recorder closed the bag, its last line (``closed``) is the
end-of-recording report (also written to ``recording.json`` in the run folder, read when the
line was lost).

The run's outcome is the simulator's own end-of-run report: its final word on ``/diagnostics`` as
the recorder received it, or, when the recorder missed it (a real-time recorder that fell
behind), ``logs/pen_sim.outcome.json``, which ``pen_sim`` writes before it exits
(:func:`sim_outcome`).  No rclpy.
"""

from __future__ import annotations

import json
import math
import os
import select
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Final

from pen_common.ros import graph

__all__ = [
    "STATUS_FD_ENV",
    "REPORT_NAME",
    "OUTCOME_SUFFIX",
    "STOPPED_SUFFIX",
    "fewer_than_samples",
    "merge_dropped",
    "sim_outcome_path",
    "sim_outcome",
    "sim_stopped_report",
    "RecorderLink",
]

#: the environment variable the recorder finds its status pipe's write end in
STATUS_FD_ENV: Final = "PEN_HAND_RECORDER_STATUS_FD"
#: the end-of-recording report in the run folder
REPORT_NAME: Final = "recording.json"
#: ``logs/<node><suffix>``: the simulator's own end-of-run report, next to its timing log
OUTCOME_SUFFIX: Final = ".outcome.json"
#: ``logs/<node><suffix>``: the simulator's report when it was stopped before its run's end (its counts)
STOPPED_SUFFIX: Final = ".stopped.json"
#: a status line longer than this is not one (the read buffer is bounded)
MAX_LINE_BYTES: Final = 1 << 20


def fewer_than_samples(
    counts: Mapping[str, int], samples: int | None, lockstep: bool, unpinned: Iterable[str] = ()
) -> dict[str, int]:
    """Per-sample topics with fewer messages than ``samples`` (``{topic: how many fewer}``).

    Parameters
    ----------
    counts : mapping
        Messages recorded per topic.
    samples : int or None
        The samples the simulator reported (None or 0: nothing is judged).
    lockstep : bool
        True: every per-sample topic (every stage answers every sample); False: the simulator's own
        only (in real time a stage may skip a sample it was too late for).
    unpinned : iterable of str
        Nodes whose name two processes claim (their messages were counted as a stranger's): not judged.
    """
    if not samples:
        return {}
    skip = set(unpinned)
    return {
        t.name: samples - counts.get(t.name, 0)
        for t in graph.TOPICS
        if t.per_sample
        and (lockstep or t.publisher == graph.SIM)
        and t.publisher not in skip
        and counts.get(t.name, 0) < samples
    }


def merge_dropped(by_samples: Mapping[str, int], in_sequence: Mapping[str, int]) -> dict[str, int]:
    """What a late recorder lost per topic: the larger of the two counts (the sample count's includes the gaps
    in the simulator's sequence and the samples lost at the end; the sequence numbers' cover every topic)."""
    return {
        t: max(int(by_samples.get(t, 0)), int(in_sequence.get(t, 0)))
        for t in sorted({*by_samples, *in_sequence})
        if max(int(by_samples.get(t, 0)), int(in_sequence.get(t, 0))) > 0
    }


def sim_outcome_path(folder: Path, suffix: str = OUTCOME_SUFFIX) -> Path:
    """Where ``pen_sim`` writes its end-of-run report in a run folder (beside its timing log)."""
    return Path(folder) / "logs" / f"{graph.SIM}{suffix}"


def sim_outcome(folder: Path, suffix: str = OUTCOME_SUFFIX) -> dict | None:
    """The simulator's own end-of-run report (its final word's values), or None when it wrote none."""
    try:
        value = json.loads(sim_outcome_path(folder, suffix).read_text())
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) and "samples" in value else None


def sim_stopped_report(folder: Path) -> dict | None:
    """The simulator's report when it was stopped before its run's end (Ctrl-C; a ``--keep-alive`` run's
    end): the end-of-run report's counts, ``stopped`` set; None when it wrote none (it ended by itself,
    or was killed).  It does not say the run is over (:attr:`RecorderLink.run_status`)."""
    value = sim_outcome(folder, STOPPED_SUFFIX)
    return value if value is not None and "stopped" in value else None


class RecorderLink:
    """The recorder process's state as its status pipe tells it (see the module docstring).

    Parameters
    ----------
    folder : Path
        The run folder (``bag/``, ``recording.json``, ``logs/pen_sim.outcome.json``).
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.read_fd, False)
        self._buffer = b""
        self.state: dict[str, Any] = {}
        #: time.monotonic() here when the last status line arrived (0: none yet)
        self.heard_at = 0.0
        self._sim_outcome: dict | None = None

    # ------------------------------------------------------------------ the pipe
    def child_env(self) -> dict[str, str]:
        """What the recorder's environment needs to find the pipe (pass :attr:`write_fd` too)."""
        return {STATUS_FD_ENV: str(self.write_fd)}

    def spawned(self) -> None:
        """The recorder has its copy of the write end: close ours (its end of file is then the recorder's)."""
        if self.write_fd >= 0:
            os.close(self.write_fd)
            self.write_fd = -1

    def poll(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for status lines and keep the latest; True when one came."""
        if self.read_fd < 0:
            time.sleep(timeout)
            return False
        ready, _, _ = select.select([self.read_fd], [], [], timeout)
        if not ready:
            return False
        heard = False
        while True:
            try:
                chunk = os.read(self.read_fd, 65536)
            except BlockingIOError:
                break
            except OSError:
                chunk = b""
            if not chunk:  # the recorder closed its end (it ended)
                os.close(self.read_fd)
                self.read_fd = -1
                break
            self._buffer += chunk
        *lines, self._buffer = self._buffer.split(b"\n")
        if len(self._buffer) > MAX_LINE_BYTES:
            self._buffer = b""
        for line in reversed(lines):
            try:
                state = json.loads(line)
            except ValueError:  # a line written in part (a full pipe): the next one says it all again
                continue
            if isinstance(state, dict) and "counts" in state:
                self.state = state
                self.heard_at = time.monotonic()
                heard = True
                break
        return heard

    def read_report(self) -> None:
        """After the recorder ended: its end-of-recording report, if its last line did not come."""
        if self.closed:
            return
        try:
            state = json.loads((self.folder / REPORT_NAME).read_text())
        except (OSError, ValueError):
            return
        if isinstance(state, dict) and "counts" in state:
            self.state = state

    def close(self) -> None:
        """Close the pipe's ends still held here (idempotent)."""
        for name in ("read_fd", "write_fd"):
            fd = getattr(self, name)
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
                setattr(self, name, -1)

    # ------------------------------------------------------------------ the recorder's state
    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded per topic (the expected publishers' only)."""
        counts = {t.name: 0 for t in graph.TOPICS}
        counts.update(self.state.get("counts") or {})
        return counts

    @property
    def started(self) -> bool:
        """The first ``/clock`` was recorded: the graph is connected and stepping."""
        return bool(self.state.get("started"))

    @property
    def closed(self) -> bool:
        """The recorder closed the bag and said its last."""
        return bool(self.state.get("closed"))

    @property
    def status_mono(self) -> float:
        """The recorder's ``time.monotonic()`` at its latest status (the machine's clock), else 0."""
        return float(self.state.get("mono") or 0.0)

    @property
    def write_error(self) -> str | None:
        return self.state.get("write_error")

    @property
    def bag_closed(self) -> bool | None:
        return self.state.get("bag_closed")

    @property
    def bag_path(self) -> Path:
        return Path(self.state.get("bag") or self.folder / "bag")

    @property
    def foreign(self) -> dict[str, dict[str, int]]:
        return dict(self.state.get("foreign") or {})

    @property
    def strangers(self) -> list[str]:
        """The nodes on the domain that are not the run's (``foreign_nodes`` of summary.json)."""
        return list(self.state.get("strangers") or [])

    @property
    def endpoints(self) -> dict:
        """Per node, its subscriptions and publications as the recorder saw them once stepping started."""
        return dict(self.state.get("endpoints") or {})

    @property
    def foxglove_url(self) -> str | None:
        """The live view's server in the recorder's process, once it listens (``--foxglove``)."""
        return self.state.get("foxglove_url")

    def unmatched(self) -> list[str]:
        """The recorder's own endpoints not yet matched (while the graph connects)."""
        if not self.state:
            return ["the recorder (pen_hand) has not started"]
        return list(self.state.get("unmatched") or [])

    def silent_for(self) -> float:
        """Seconds the recorder had received nothing for when it last said its state (inf: nothing yet).
        By its own clock: a recorder that was stopped or starved has not been silent, it was not there
        (its messages wait in its reader's history; :func:`~pen_hand.ros.watchdog.end_wait_over` bounds the wait)."""
        last = int(self.state.get("last_ns") or 0)
        said = int(self.state.get("wall_ns") or 0) or time.time_ns()
        return max(0.0, (said - last) * 1e-9) if last else math.inf

    def wall_clock(self) -> dict[str, str]:
        """The bag's wall-clock custom data (:data:`pen_hand.ros.bag.WALL_KEYS`), as the recorder set it."""
        return dict(self.state.get("wall") or {})

    # ------------------------------------------------------------------ the run's outcome
    @property
    def recorded_outcome(self) -> dict | None:
        """The simulator's final word as the recorder received it."""
        return self.state.get("outcome")

    def outcome(self) -> dict | None:
        """The simulator's end-of-run report: its final word as recorded, else the one it wrote itself."""
        recorded = self.recorded_outcome
        if recorded is not None:
            return recorded
        if self._sim_outcome is None:
            self._sim_outcome = sim_outcome(self.folder)
        return self._sim_outcome

    @property
    def run_status(self) -> dict | None:
        """The run is over when the simulator said so (recorded, or in its own report): its outcome, else None."""
        return self.outcome()

    def _lockstep(self) -> bool:
        return (self.outcome() or {}).get("clock_mode", "lockstep") == "lockstep"

    def missing(self) -> dict[str, int]:
        """In lockstep: the messages the bag lacks per topic (the run fails); empty in real time."""
        if not self._lockstep():
            return {}
        samples = (self.outcome() or {}).get("samples")
        return fewer_than_samples(self.counts, samples, True, self.state.get("unpinned") or ())

    def dropped(self) -> dict[str, int]:
        """In real time: what a recorder that fell behind did not record, per recorded topic (by the run's
        publishers' sequence numbers, as the recorder counted them; for the simulator's per-sample topics at
        least its sample count minus the bag's; the run's outcome stays its report); empty in lockstep."""
        if self._lockstep():
            return {}
        samples = (self.outcome() or {}).get("samples")
        by_samples = fewer_than_samples(self.counts, samples, False, self.state.get("unpinned") or ())
        return merge_dropped(by_samples, self.state.get("dropped_in_sequence") or {})
