"""Where a node's callbacks run (pen_common.ros.identified): a per-sample input calls back on its taking
thread, a timer on the executor's, and the node's callback lock keeps the two from ever overlapping; a
callback that raises on the taking thread ends the node with its traceback, as on the executor's; a
node on sim time counts its /clock input among the endpoints it waits for.

Real rclpy processes (tests/integration/callback_probe_node.py) on a reserved domain, on loopback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pen_common.ros.identified import DELIVERY_ENV
from pen_hand.ros.domain import reserve_domain_id

pytestmark = pytest.mark.integration

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[1] / "config" / "pen_hand.yaml"
#: a probe run is ~1 s of imports and 150 samples at 2 ms; generous for a busy machine
TIMEOUT_S = 120.0


def _probe(mode: str, delivery: str | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop(DELIVERY_ENV, None)
    if delivery is not None:
        env[DELIVERY_ENV] = delivery
    with reserve_domain_id() as reservation:
        env["ROS_DOMAIN_ID"] = str(reservation.domain)
        cmd = [sys.executable, str(HERE / "callback_probe_node.py"), mode, "--ros-args", "--params-file", str(CONFIG)]
        return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)


def _report(done: subprocess.CompletedProcess) -> dict:
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def counted() -> dict:
    """One probe run's report, default delivery (on the taking thread)."""
    return _report(_probe("count"))


def test_samples_call_back_on_the_taking_thread_and_never_overlap_a_timer(counted):
    report = counted
    # both kinds ran many times, on two threads, each inside for a millisecond: without the lock they overlap
    assert report["sample_threads"] == ["other"], report
    assert report["ticks"] >= report["samples"] > 0, report
    assert report["overlaps"] == 0, report


def test_a_node_on_sim_time_waits_for_a_clock_publisher_before_it_announces_itself(counted):
    # a /clock reader matched only after the first steps left a node's clock at 0 while the samples'
    # stamps passed it, until, a second of sim time on, every input was refused as ahead of the clock
    assert "/clock (no publisher)" in counted["clock_unmatched"], counted


def test_executor_delivery_calls_back_on_the_main_thread():
    report = _report(_probe("count", delivery="executor"))
    assert report["sample_threads"] == ["main"], report
    assert report["overlaps"] == 0, report


@pytest.mark.parametrize("delivery", ["thread", "executor"])
def test_a_callback_that_raises_ends_the_node_with_its_traceback(delivery):
    done = _probe("raise", delivery=delivery)
    assert done.returncode == 1, (done.returncode, done.stderr[-3000:])
    assert "ValueError: a callback failed on purpose" in done.stderr, done.stderr[-3000:]
    assert "on_sample" in done.stderr, done.stderr[-3000:]  # the traceback names the callback
