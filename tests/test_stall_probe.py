"""The stall probe: a blocked main thread is recorded with its stack; a quiet one records nothing."""

from __future__ import annotations

import json
import random
import sys
import threading
import time

import pytest

from pen_common.ros import stall_probe
from pen_common.ros.stall_probe import StallProbe

# exclusive: any wake-up 0.2 s late is a record, whatever delayed it; a graph of make test's other workers
# could make one where these tests assert none (tests/conftest.py)
pytestmark = pytest.mark.exclusive


def _idle_loop(probe: StallProbe, until: threading.Event, work, worked: threading.Event | None = None) -> None:
    """A stand-in for the spin loop: waits (idle) in short sleeps, runs ``work`` once (then sets ``worked``),
    beats."""
    done = False
    while not until.is_set():
        time.sleep(0.002)
        if not done:
            work()
            done = True
            if worked is not None:
                worked.set()
        probe.beat()


#: limits well above what a busy 2-core machine's scheduler adds at normal priority (~50 ms), so that
#: only the stall the test makes is seen
LIMIT_S = 0.2
#: the probe's looks after the work has ended that a window waits for: a busy callback is recorded during
#: it, a late wake-up at the first look once the GIL is back; the window then ends (no fixed length)
LOOKS_AFTER = 3
#: the quiet test's window [s]: 25 of the probe's looks
QUIET_S = 0.5


def _looked_after(probe: StallProbe, worked: threading.Event, min_s: float = 0.0) -> None:
    """Return once ``worked`` is set and the probe has looked :data:`LOOKS_AFTER` times since, and ``min_s``
    has passed (each wait bounded: a test that cannot see its work end fails on its records, not here)."""
    t0 = time.monotonic()
    assert worked.wait(10), "the work never ended"
    seen = probe.wakeups
    end = time.monotonic() + 5.0
    while (probe.wakeups < seen + LOOKS_AFTER or time.monotonic() - t0 < min_s) and time.monotonic() < end:
        time.sleep(0.005)


def _end_after(probe: StallProbe, worked: threading.Event, until: threading.Event) -> None:
    """Set ``until`` from a thread of its own once the probe has looked again after ``worked``."""
    threading.Thread(target=lambda: (_looked_after(probe, worked), until.set()), daemon=True).start()


def _watch(work, limit_s: float = LIMIT_S, min_s: float = 0.0) -> StallProbe:
    """Run ``work`` once inside a spin-like loop on a fresh thread watched by a probe, until the probe has
    looked again after it (:func:`_looked_after`; at least ``min_s``); the probe."""
    until, worked, started = threading.Event(), threading.Event(), threading.Event()
    holder: dict = {}

    def target() -> None:
        probe = StallProbe(limit_s, thread_id=threading.get_ident(), idle_code=_idle_loop.__code__, name="t")
        holder["probe"] = probe.start()
        started.set()
        _idle_loop(probe, until, work, worked)
        probe.stop()

    t = threading.Thread(target=target)
    t.start()
    assert started.wait(10)
    _looked_after(holder["probe"], worked, min_s)
    until.set()
    t.join(5)
    return holder["probe"]


def busy_callback_for(seconds: float) -> None:
    """A callback that keeps the main thread busy in Python (it holds the GIL between switches)."""
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        x += 1


def test_a_blocked_main_thread_is_recorded_with_its_stack():
    probe = _watch(lambda: busy_callback_for(0.6))
    assert probe.records, "a 600 ms callback was not recorded"
    for r in probe.records:  # a busy callback, or a late wake-up if the machine kept the probe waiting
        assert any("busy_callback_for" in line for line in r["stack"]), r
    busy = [r for r in probe.records if r["kind"] == "busy_callback"]
    # recorded at the probe's first look past the limit: at least the limit (exactly it, when that look is on time)
    assert len(busy) <= 1 and all(r["busy_ms_at_least"] >= LIMIT_S * 1e3 for r in busy), busy


def test_a_quiet_main_thread_records_nothing():
    probe = _watch(lambda: busy_callback_for(0.002), min_s=QUIET_S)
    assert probe.records == []
    assert probe.wakeups > 10  # it was watching


def test_a_callback_shorter_than_the_limit_is_not_recorded_however_often_it_runs():
    probe = _watch(lambda: [busy_callback_for(0.05) for _ in range(10)])
    # ten 50 ms pieces inside one call are one 500 ms callback: recorded once (as busy or, on a busy
    # machine, as a late wake-up, which closes the episode)
    kinds = [r["kind"] for r in probe.records]
    assert kinds and kinds.count("busy_callback") <= 1, probe.records


def test_a_main_thread_that_holds_the_gil_shows_as_a_late_wakeup_with_its_cpu():
    # one long C call that keeps the GIL: sorting a million random floats (~0.35 s of CPU)
    rng = random.Random(1)
    data = [rng.random() for _ in range(1_000_000)]
    probe = _watch(lambda: sorted(data))
    late = [r for r in probe.records if r["kind"] == "late_wakeup"]
    if not late:
        pytest.skip("the sort finished within the limit on this machine")
    # the main thread computed (held the GIL) for a good part of the longest wait, whatever the load
    longest = max(late, key=lambda r: r["late_ms"])
    assert longest["late_ms"] > LIMIT_S * 1e3 and longest["main_cpu_ms"] > 100.0, late


def test_the_log_is_written_beside_the_timing_log(tmp_path):
    assert stall_probe.stalls_log_path(str(tmp_path / "logs" / "pen_sim.timing.json")) == str(
        tmp_path / "logs" / "pen_sim.stalls.json"
    )
    assert stall_probe.stalls_log_path("") == ""
    probe = _watch(lambda: busy_callback_for(0.6))
    path = tmp_path / "logs" / "x.stalls.json"
    probe.write(str(path))
    data = json.loads(path.read_text())
    assert sum(data["counts"].values()) == len(data["stalls"]) >= 1 and data["limit_ms"] == pytest.approx(200.0)


@pytest.mark.parametrize("text", ["abc", "-1", "inf", "nan"])
def test_a_bad_limit_is_refused_naming_the_variable(text):
    with pytest.raises(ValueError, match=stall_probe.LIMIT_ENV):
        stall_probe.limit_from_environment({stall_probe.LIMIT_ENV: text})


def test_the_limit_defaults_to_30_ms_and_0_switches_it_off():
    assert stall_probe.limit_from_environment({}) == pytest.approx(0.03)
    assert stall_probe.limit_from_environment({stall_probe.LIMIT_ENV: "0"}) == 0.0
    assert sys.getswitchinterval() < 0.03  # the probe thread gets the GIL while a callback runs


def test_a_busy_callback_on_a_watched_second_thread_is_recorded_with_that_thread():
    # the main thread stays idle; a second thread (as a taking thread runs a node's per-sample callbacks)
    # runs one 600 ms callback: recorded once, named by that thread, with its stack
    until, worked = threading.Event(), threading.Event()
    rounds = [0]

    def taking_loop() -> None:
        done = False
        while not until.is_set():
            rounds[0] += 1
            time.sleep(0.002)
            if not done:
                busy_callback_for(0.6)
                done = True
                worked.set()

    probe = StallProbe(LIMIT_S, thread_id=threading.get_ident(), idle_code=_idle_loop.__code__, name="t")
    taker = threading.Thread(target=taking_loop, name="take /probe ...")
    taker.start()
    probe.watch(taker.ident, taking_loop.__code__, lambda: rounds[0], taker.name)
    probe.start()
    _end_after(probe, worked, until)
    _idle_loop(probe, until, lambda: None)  # the main thread: idle for the second
    probe.stop()
    taker.join(5)
    # recorded as that thread's busy callback, or, if the machine kept the probe waiting, as a late wake-up
    # showing that thread (which closes the episode), as the first test accepts for the main thread
    mine = [r for r in probe.records if r.get("thread") == "take /probe ..."]
    assert mine and all(any("busy_callback_for" in line for line in r["stack"]) for r in mine), probe.records
    assert not [r for r in probe.records if r["kind"] == "busy_callback" and r["thread"] == "main"], probe.records
    busy = [r for r in mine if r["kind"] == "busy_callback"]
    assert len(busy) <= 1 and all(r["busy_ms_at_least"] >= LIMIT_S * 1e3 and "thread_cpu_ms" in r for r in busy), busy


def test_a_thread_waiting_for_the_node_lock_is_not_recorded_as_busy():
    # a taking thread holds the node's callback lock for 600 ms inside a callback; the main thread's timer
    # callback waits for the lock meanwhile (node_shell.locked_call): one record, the holder's, not the waiter's
    from pen_common.ros.node_shell import locked_call

    lock = threading.RLock()
    until, worked = threading.Event(), threading.Event()
    callbacks = [0]
    holding = threading.Event()

    def deliver() -> None:  # stands for IdentifiedTaker._deliver: callbacks are called from here
        callbacks[0] += 1
        with lock:
            holding.set()
            busy_callback_for(0.6)

    def taking_loop() -> None:
        deliver()
        worked.set()
        until.wait(5)

    probe = StallProbe(
        LIMIT_S,
        thread_id=threading.get_ident(),
        idle_code=_idle_loop.__code__,
        name="t",
        wait_codes=(locked_call.__code__,),
    )
    taker = threading.Thread(target=taking_loop, name="take /probe ...")
    taker.start()
    probe.watch(taker.ident, deliver.__code__, lambda: callbacks[0], taker.name)
    probe.start()
    holding.wait(5)
    _end_after(probe, worked, until)
    _idle_loop(probe, until, lambda: locked_call(lock, lambda: None, (), {}))  # the timer callback waits for the lock
    probe.stop()
    taker.join(5)
    # the holder is seen (busy, or shown by a late wake-up on a busy machine); the waiter never as busy
    assert [r for r in probe.records if r.get("thread") == "take /probe ..."], probe.records
    assert not [r for r in probe.records if r["kind"] == "busy_callback" and r["thread"] == "main"], probe.records
