"""A watchdog thread that catches a node's in-process stalls with the main thread's stack.

A 10 ms ``SCHED_FIFO`` sleep loop on the project's 2-core machine wakes at most ~3 ms late under two
CPU burners, so a node that answers 90-120 ms late was stopped by something inside its own process.
:class:`StallProbe` finds what: a daemon thread wakes every ``period_s`` and

* **late wake-up** - when it wakes more than ``limit_s`` after it was due, the process could not run
  Python for that long (the GIL held by C code: a garbage collection, a kernel call, DDS; or the
  process not scheduled).  It records the lateness, how much CPU the main thread and the whole
  process used meanwhile (the main thread's near the lateness: it ran and held the GIL; the process's
  well above the main thread's: its other threads ran, DDS's; both near 0: the process was not
  scheduled, or waited holding the GIL) and the main thread's stack as it is when the GIL came free;
* **busy main thread** - when the main thread has been inside one callback (no
  :meth:`StallProbe.beat` from the spin loop, and a frame outside rclpy above the spin loop's) for
  more than ``limit_s``, it records that callback's stack while it is still running, and the main
  thread's CPU time since the callback was first seen (near the busy time: it computed; far below:
  it was preempted or waited inside the callback).  The same for each thread :meth:`StallProbe.watch`
  adds (the taking threads, which run a node's per-sample callbacks: :mod:`pen_common.ros.identified`),
  with that thread's name in the record.

Garbage collections longer than ``gc_limit_s`` are recorded too (``gc.callbacks``), with their
generation.  When nothing stalls the thread costs one wake-up per period (a ``sys._current_frames``
look-up and a walk of the main thread's few frames; ~50 us of CPU per wake-up, 0.25 % of a core)
and the spin loop one counter increment per event.  No rclpy import.
"""

from __future__ import annotations

import gc
import json
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from types import CodeType, FrameType

__all__ = ["LIMIT_ENV", "StallProbe", "limit_from_environment", "stalls_log_path"]

#: the stall limit in milliseconds (``0`` switches the probe off); see pen_common.core.environment
LIMIT_ENV = "PEN_HAND_STALL_LIMIT_MS"
DEFAULT_LIMIT_MS = 30.0
#: the probe's wake-up period [s]: a wake-up's lateness is measured from when it was due, so any
#: period below the limit sees every stall over the limit; 20 ms rather than the graph's 10 ms halves
#: its cost (one thread wake-up, ~30-50 us of CPU on this 2-core VM under load, measured 2026-12-23)
DEFAULT_PERIOD_S = 0.02
#: at most this many stalls are kept (a node that stalls all the time need not fill the disk)
MAX_RECORDS = 200
#: frames of a recorded stack (innermost last)
STACK_DEPTH = 25


def limit_from_environment(environ: dict[str, str] | None = None) -> float:
    """``$PEN_HAND_STALL_LIMIT_MS`` in seconds (default 30 ms; 0: no probe).

    Raises
    ------
    ValueError
        With a one-line message naming the variable, its value and what is allowed.
    """
    text = (os.environ if environ is None else environ).get(LIMIT_ENV, "").strip()
    if not text:
        return DEFAULT_LIMIT_MS * 1e-3
    try:
        ms = float(text)
    except ValueError:
        ms = float("nan")
    if not ms >= 0 or ms == float("inf"):
        raise ValueError(f"${LIMIT_ENV} = {text!r}: allowed: milliseconds >= 0 (0 switches the stall probe off)")
    return ms * 1e-3


def stalls_log_path(timing_log: str) -> str:
    """The stalls log beside a node's timing log: ``logs/<node>.stalls.json`` (empty: none)."""
    if not timing_log:
        return ""
    p = Path(timing_log)
    stem = p.name[: -len(".timing.json")] if p.name.endswith(".timing.json") else p.stem
    return str(p.with_name(f"{stem}.stalls.json"))


def _stack(frame: FrameType | None) -> list[str]:
    """``file:line function`` of ``frame`` and its callers, outermost first (at most STACK_DEPTH)."""
    if frame is None:
        return []
    summary = traceback.extract_stack(frame, limit=STACK_DEPTH)
    return [f"{Path(f.filename).name}:{f.lineno} {f.name}" for f in summary]


class _Watched:
    """One thread whose callbacks the probe times: where it idles, its episode counter, its busy state."""

    def __init__(self, thread_id: int, idle_code: CodeType | None, beats: Callable[[], int], name: str) -> None:
        self.thread_id = thread_id
        self.idle_code = idle_code
        self.beats = beats
        self.name = name
        try:
            self.cpu_clock: int | None = time.pthread_getcpuclockid(thread_id)
        except (AttributeError, OSError):
            self.cpu_clock = None
        self.busy_beat, self.busy_since, self.busy_reported, self.busy_cpu = -1, 0.0, False, float("nan")

    def cpu_s(self) -> float:
        """The thread's CPU time [s] (NaN once it has ended, or where the clock is missing)."""
        if self.cpu_clock is None:
            return float("nan")
        try:
            return time.clock_gettime(self.cpu_clock)
        except OSError:
            return float("nan")


class StallProbe:
    """Watch ``thread_id`` (default: the calling thread) for stalls longer than ``limit_s``.

    ``idle_code``: the code object of the spin loop's frame (the main thread is idle, waiting in the
    executor, when no frame outside ``idle_paths`` lies above it); ``idle_paths``: path prefixes of
    code that does not count as a callback (rclpy's executor).  Call :meth:`start`, :meth:`beat` after
    every ``spin_once``, :meth:`stop`, then :meth:`write` (or read :attr:`records`).
    """

    def __init__(
        self,
        limit_s: float = DEFAULT_LIMIT_MS * 1e-3,
        period_s: float = DEFAULT_PERIOD_S,
        thread_id: int | None = None,
        idle_code: CodeType | None = None,
        idle_paths: tuple[str, ...] = (),
        gc_limit_s: float | None = None,
        name: str = "node",
        wait_codes: tuple[CodeType, ...] = (),
    ) -> None:
        if not limit_s > 0 or not period_s > 0:
            raise ValueError(f"stall probe: limit_s = {limit_s!r}, period_s = {period_s!r}: allowed: > 0")
        self.limit_s = float(limit_s)
        self.period_s = float(period_s)
        self.gc_limit_s = self.limit_s / 3 if gc_limit_s is None else float(gc_limit_s)
        self.thread_id = threading.get_ident() if thread_id is None else thread_id
        self.idle_code = idle_code
        self.idle_paths = tuple(idle_paths)
        #: a thread whose innermost frame runs one of these waits (for a lock), it is not busy
        self.wait_codes = tuple(wait_codes)
        self.name = name
        self.records: list[dict] = []
        self.dropped = 0
        self.wakeups = 0
        self.beats = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.monotonic()
        self._gc_start = 0.0
        self._main = _Watched(self.thread_id, idle_code, lambda: self.beats, "main")
        self._watched: list[_Watched] = [self._main]

    def watch(self, thread_id: int, idle_code: CodeType, beats: Callable[[], int], name: str) -> None:
        """Time the callbacks of one more thread: ``idle_code``, the code of the frame it waits in between
        callbacks; ``beats()``, a count it raises once per callback episode (as :meth:`beat` for the main
        thread); ``name`` goes into its records."""
        self._watched.append(_Watched(thread_id, idle_code, beats, name))

    # ------------------------------------------------------------ main thread
    def beat(self) -> None:
        """The spin loop finished one ``spin_once``: a new callback episode starts."""
        self.beats += 1

    def start(self) -> StallProbe:
        gc.callbacks.append(self._on_gc)
        self._thread = threading.Thread(target=self._run, name=f"stall-probe-{self.name}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)

    # ----------------------------------------------------------------- probe
    def _record(self, entry: dict) -> None:
        if len(self.records) < MAX_RECORDS:
            self.records.append(entry)
        else:
            self.dropped += 1

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_start = time.monotonic()
            return
        took = time.monotonic() - self._gc_start
        if took > self.gc_limit_s:
            self._record(
                {
                    "kind": "gc",
                    "t_s": round(self._gc_start - self._t0, 4),
                    "duration_ms": round(took * 1e3, 2),
                    "generation": info.get("generation"),
                    "collected": info.get("collected"),
                }
            )

    def _callback_frame(self, frame: FrameType | None, idle_code: CodeType | None) -> FrameType | None:
        """The outermost frame above the idle frame (``idle_code``'s) that is not rclpy's: the running
        callback, if any; None too while the innermost frame is one of ``wait_codes`` (a wait for a lock)."""
        if frame is not None and frame.f_code in self.wait_codes:
            return None
        chain: list[FrameType] = []
        while frame is not None:
            if idle_code is not None and frame.f_code is idle_code:
                break
            chain.append(frame)
            frame = frame.f_back
        else:
            if idle_code is not None:
                return None  # not under the spin loop (start-up, teardown)
        for f in reversed(chain):
            if not f.f_code.co_filename.startswith(self.idle_paths) or not self.idle_paths:
                return f
        return None

    def _run(self) -> None:
        due = time.monotonic() + self.period_s
        cpu_before = self._main.cpu_s()
        process_before = time.process_time()
        while not self._stop.is_set():
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # cheaper than an Event's timed wait; stop() waits at most a period
            now = time.monotonic()
            self.wakeups += 1
            cpu_now = self._main.cpu_s()
            process_now = time.process_time()
            late = now - due
            frames = sys._current_frames()
            if late > self.limit_s:
                # the stack of a watched thread inside a callback (it ran and held the GIL), else the main thread's
                running = [w for w in self._watched if self._callback_frame(frames.get(w.thread_id), w.idle_code)]
                shown = running[0] if running else self._main
                self._record(
                    {
                        "kind": "late_wakeup",
                        "t_s": round(due - self._t0, 4),
                        "late_ms": round(late * 1e3, 2),
                        "main_cpu_ms": round((cpu_now - cpu_before) * 1e3, 2),
                        "process_cpu_ms": round((process_now - process_before) * 1e3, 2),
                        "thread": shown.name,
                        "stack": _stack(frames.get(shown.thread_id)),
                    }
                )
                for w in self._watched:
                    w.busy_beat = -1  # the lateness is this episode's record
            for w in self._watched:
                self._check_busy(w, frames.get(w.thread_id), now)
            del frames
            cpu_before, process_before = cpu_now, process_now
            due += self.period_s
            if due < now:  # missed several periods: the next one is counted from now
                due = now + self.period_s

    def _check_busy(self, w: _Watched, frame: FrameType | None, now: float) -> None:
        """Record ``w``'s callback once it has run longer than the limit (one record per episode)."""
        callback = self._callback_frame(frame, w.idle_code)
        beats = w.beats()
        if callback is None or beats != w.busy_beat:
            w.busy_beat, w.busy_since, w.busy_reported = (beats if callback is not None else -1), now, False
            w.busy_cpu = w.cpu_s()
        elif not w.busy_reported and now - w.busy_since > self.limit_s:
            w.busy_reported = True
            self._record(
                {
                    "kind": "busy_callback",
                    "t_s": round(w.busy_since - self._t0, 4),
                    "busy_ms_at_least": round((now - w.busy_since) * 1e3, 2),
                    "main_cpu_ms" if w is self._main else "thread_cpu_ms": round((w.cpu_s() - w.busy_cpu) * 1e3, 2),
                    "thread": w.name,
                    "stack": _stack(frame),
                }
            )

    # ------------------------------------------------------------------ file
    def summary(self) -> dict:
        kinds: dict[str, int] = {}
        for r in self.records:
            kinds[r["kind"]] = kinds.get(r["kind"], 0) + 1
        return {
            "node": self.name,
            "limit_ms": self.limit_s * 1e3,
            "period_ms": self.period_s * 1e3,
            "watched_s": round(time.monotonic() - self._t0, 3),
            "wakeups": self.wakeups,
            "counts": kinds,
            "dropped": self.dropped,
            "stalls": self.records,
        }

    def write(self, path: str) -> None:
        """Write :meth:`summary` as JSON to ``path`` (nothing when ``path`` is empty)."""
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(json.dumps(self.summary(), indent=1))
