"""A bag survives the crash of its writer (issue 11, item 4): a SIGKILLed orchestrator's bag is
repaired by ``pen-hand bag repair`` with every message older than the loss window, and a full
disk ends the run with one line, a summary.json and a bag a reader opens."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from .conftest import REPO, GraphRun, alive, assert_all_end, assert_cut_run_is_the_in_process_run

pytestmark = [pytest.mark.integration, pytest.mark.slow]

KILL_AT_SIM_S = 3.0


def _recorded_sim_s(mcap: Path) -> float:
    """The last ``/clock`` on file (sim seconds) of a bag being written: its complete chunks only."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    from rosbags.typesys import Stores, get_typestore

    if not mcap.exists():
        return 0.0
    clock_id, last = None, None
    with mcap.open("rb") as fh:
        try:
            for rec in StreamReader(fh).records:
                if isinstance(rec, Channel) and rec.topic == "/clock":
                    clock_id = rec.id
                elif isinstance(rec, Message) and rec.channel_id == clock_id:
                    last = rec.data
        except Exception:  # the chunk being written is not complete yet
            pass
    if last is None:
        return 0.0
    msg = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(last, "rosgraph_msgs/msg/Clock")
    return msg.clock.sec + msg.clock.nanosec * 1e-9


def _repair(out: Path, timeout: float) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pen_hand", "bag", "repair", str(out), "--summary", "--json"]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=timeout)


@pytest.mark.exclusive  # the loss window is wall-clock: a graph of another worker would stretch it unmeasured
def test_a_sigkilled_orchestrator_s_bag_is_repaired_up_to_the_loss_window(graph_run_factory, budget, tmp_path):
    """SIGKILL ``pen-hand run --duration 10`` once about 3 s of simulated time are on file: no node is
    left, ``pen-hand bag repair`` rebuilds index, footer and metadata.yaml, and the repaired bag holds
    every message received up to LOSS_WINDOW_S before the kill, equal bit for bit to the in-process run.

    The bag's log time is sim time, so the loss window is measured on the file: its last write (a
    flush, which writes every message received before it) against the wall-clock time of the kill."""
    from rosbags.rosbag2 import Reader

    from pen_hand.ros import bag
    from pen_hand.ros.bag_repair import bag_opens
    from pen_hand.ros.bag_writer import LOSS_WINDOW_S

    out = tmp_path / "killed"
    run = graph_run_factory("--duration", "10", "--out", str(out))
    run.wait_for("graph connected", timeout=budget.connect())
    mcap = out / "bag" / "bag.mcap"
    deadline = time.monotonic() + budget.run(KILL_AT_SIM_S)
    while _recorded_sim_s(mcap) < KILL_AT_SIM_S and run.proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert run.proc.poll() is None, "the run ended before the kill: " + run.output
    pids = run.pids()
    run.proc.send_signal(signal.SIGKILL)
    t_kill_ns = time.time_ns()
    run.proc.wait()
    assert set(pids) >= {"pen_sim", "pen_sensors", "pen_estimator", "pen_controller"}, run.output
    assert_all_end(pids, budget.bound(10.0))
    assert not (out / "bag" / "metadata.yaml").exists()
    # the file's last write (a flush: every message received before it is on file) against the kill
    loss_s = (t_kill_ns - mcap.stat().st_mtime_ns) * 1e-9
    assert bag_opens(out / "bag") is None  # no reader opens it as it is

    done = _repair(out, timeout=budget.probe(60.0))
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["status"] == "repaired" and report["chunks"] >= 2, report
    assert (out / "bag.unrepaired" / "bag.mcap").exists()
    with Reader(out / "bag") as reader:  # rosbags opens it: metadata.yaml, index and footer are back
        assert reader.message_count == report["messages"]
    from mcap.reader import make_reader

    with (out / "bag" / "bag.mcap").open("rb") as fh:  # and mcap's indexed reader
        assert make_reader(fh).get_summary().statistics.message_count == report["messages"]

    print(f"recovered {report['messages']} messages; the bag was last written {loss_s:.3f} s before the SIGKILL")
    assert loss_s <= budget.bound(LOSS_WINDOW_S), (loss_s, report)

    # every sample before the loss window: the repaired bag is the in-process run's beginning, bit for bit
    n = assert_cut_run_is_the_in_process_run(out)  # (the last sample may lack its command)
    assert n * 0.01 >= KILL_AT_SIM_S - 0.5, n
    s = json.loads((out / "summary.json").read_text())  # --summary: rebuilt from the repaired bag
    assert s["run_complete"] is False and s["samples"] >= n and s["bag_repair"]["status"] == "repaired"
    assert (out / "trajectory.npz").exists()
    assert bag.summary_from_bag(out)["samples"] == s["samples"]


DISK_BYTES = 2 * 1024 * 1024  # about 3 s of the graph's bag


class _FileSizeLimitedRun(GraphRun):
    """``pen-hand run`` whose process (and nodes) may write no file beyond ``limit`` bytes (RLIMIT_FSIZE)."""

    def __init__(self, *args: str, limit: int):
        full_env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.args = [sys.executable, "-m", "pen_hand", "run", *args]
        self.t_launch = time.monotonic()
        self.seen = {}

        def limit_file_size() -> None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

        self.proc = subprocess.Popen(
            self.args,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            cwd=REPO,
            env=full_env,
            text=True,
            preexec_fn=limit_file_size,
        )
        self.lines, self.times = [], []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs (we are root in the sandbox), or None when mounting is not permitted."""
    where = tmp_path / "disk"
    where.mkdir()
    cmd = ["mount", "-t", "tmpfs", "-o", f"size={DISK_BYTES}", "tmpfs", str(where)]
    try:
        mounted = subprocess.run(cmd, capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        mounted = False
    yield where if mounted else None
    if mounted:
        subprocess.run(["umount", "-l", str(where)], capture_output=True, timeout=30)


def test_a_full_disk_ends_the_run_in_one_line_with_a_summary_and_a_readable_bag(
    graph_run_factory, budget, tmp_path, small_disk
):
    """A 10 s run on a 2 MiB disk: exit 1, one ``FAILED`` line naming the bag's path and the free
    space (no traceback), ``summary.json`` written (room for it is held from the start), no node
    left, and a bag that rosbags opens (closed with what reached it, or after ``bag repair``).

    The disk is a 2 MiB tmpfs mounted by the test (ENOSPC, the real thing).  Where mounting is not
    permitted, the run's processes get RLIMIT_FSIZE = 2 MiB instead (set by ``preexec_fn`` in the
    child): the bag's write then fails with EFBIG, not ENOSPC, through the same code path (Python
    ignores SIGXFSZ), and the other files (summary.json, logs) are small enough to be written."""
    from rosbags.rosbag2 import Reader

    if small_disk is not None:
        out = small_disk / "run"
        run = graph_run_factory("--duration", "10", "--out", str(out))
        errno_text = "No space left on device"
    else:
        out = tmp_path / "limited"
        run = _FileSizeLimitedRun("--duration", "10", "--out", str(out), limit=DISK_BYTES)
        errno_text = "File too large"
    try:
        code = run.wait(timeout=budget.run(10.0))
    finally:
        run.kill()
    pids = run.pids()
    assert code == 1, run.output
    assert "Traceback" not in run.output, run.output
    failed = [line for line in run.lines if line.startswith("pen-hand: FAILED")]
    assert len(failed) == 1, run.output
    mcap = out / "bag" / "bag.mcap"
    assert str(mcap) in failed[0] and errno_text in failed[0] and "free on its file system" in failed[0], failed
    assert (out / "summary.json").exists(), run.output
    s = json.loads((out / "summary.json").read_text())
    assert s["failure"]["reason"].startswith("recording stopped: cannot write " + str(mcap)), s["failure"]
    assert not any(alive(p) for p in pids.values())
    if "the bag needs: pen-hand bag repair" in failed[0]:
        done = _repair(out, timeout=budget.probe(60.0))
        if done.returncode != 0:
            # Repair writes a copy of the bag; on the still-full disk it must refuse in one line and
            # say what to do, and the advice (copy the run folder elsewhere) must work.
            assert done.returncode == 2 and "no room to repair" in done.stderr, done.stderr
            assert "copy the run folder elsewhere" in done.stderr and "Traceback" not in done.stderr
            moved = tmp_path / "copied"
            shutil.copytree(out, moved)
            out = moved
            done = _repair(out, timeout=budget.probe(60.0))
        assert done.returncode == 0, done.stderr
    with Reader(out / "bag") as reader:
        n = reader.message_count
        assert n == sum(1 for _ in reader.messages())
    assert n > 1000, n
    print(f"full disk ({'tmpfs' if small_disk else 'RLIMIT_FSIZE'}): {n} messages readable; {failed[0]}")
