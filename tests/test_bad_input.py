"""Bad input and an unlucky machine: one line naming what is wrong and what is allowed, exit 2
(1 for a full disk found during a run, or a runaway), never a traceback nor a hang.

The graph-side cases that need a running graph (SIGHUP, HOME, a held forced domain) are in
tests/integration/test_graph_bad_input.py."""

from __future__ import annotations

import gc
import json
import os
import resource
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pen_hand import cli

REPO = Path(__file__).resolve().parents[1]


def _one_line(capsys, argv, code, *needles) -> str:
    got = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert got == code, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def _pen_hand(*args, env=None, preexec_fn=None, timeout=120.0):
    """``python -m pen_hand ARGS`` as a user runs it: its exit code and stderr."""
    full = dict(os.environ) | {"PYTHONDONTWRITEBYTECODE": "1"} | dict(env or {})
    proc = subprocess.run(
        [sys.executable, "-m", "pen_hand", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=full,
        timeout=timeout,
        preexec_fn=preexec_fn,
    )
    return proc.returncode, proc.stderr.strip()


def _assert_one_line(code, err, want, *needles):
    assert code == want, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err


# ----------------------------------------------------------------------------- the environment
@pytest.mark.parametrize("value", ["abc", "-1", "233", "1e3"])
def test_a_bad_forced_domain_is_one_line(capsys, monkeypatch, tmp_path, value):
    monkeypatch.setenv("PEN_HAND_DOMAIN_ID", value)
    _one_line(capsys, ["run", "--duration", "0.1", "--out", str(tmp_path / "r")], 2, "PEN_HAND_DOMAIN_ID", "0 to 232")


def test_a_runtime_dir_with_no_room_for_the_domain_locks_is_one_line(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_RUNTIME_DIR", "/proc")
    _one_line(capsys, ["run", "--duration", "0.1", "--out", str(tmp_path / "r")], 2, "XDG_RUNTIME_DIR=/proc", "allowed")


def test_a_forced_domain_held_by_another_reservation_is_refused(monkeypatch, tmp_path):
    from pen_hand.ros.domain import DomainError, reserve_domain_id

    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    monkeypatch.setenv("PEN_HAND_DOMAIN_ID", "213")
    with reserve_domain_id() as held:  # flock: a second open file description cannot take it, even here
        assert held.domain == 213 and held.locked
        with pytest.raises(DomainError, match="another pen-hand run holds that domain"):
            reserve_domain_id()
    with reserve_domain_id() as again:  # released: free again
        assert again.domain == 213


def test_an_rmw_that_is_not_installed_is_refused_before_rcl_loads():
    """rcl checks RMW_IMPLEMENTATION when it is loaded and ends the process with code 102: the
    check must come before the graph runner imports rclpy (a real process, to prove it)."""
    code, err = _pen_hand("run", "--duration", "0.1", env={"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"})
    _assert_one_line(code, err, 2, "RMW_IMPLEMENTATION='rmw_cyclonedds_cpp'", "not installed", "rmw_fastrtps_cpp")


def test_a_small_address_space_limit_is_one_line():
    """``ulimit -v`` of 200 MB ended in llvmlite's "could not load", 600 MB in std::bad_alloc, 1.1 GiB in a
    segmentation fault of a node: refused before any library is loaded."""
    limit = 600_000 * 1024

    def small() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, resource.RLIM_INFINITY))

    code, err = _pen_hand("run", "--duration", "0.1", preexec_fn=small)
    _assert_one_line(code, err, 2, "ulimit -v", "600000 KiB", "allowed")


# ----------------------------------------------------------------------------- paths
def test_an_out_longer_than_path_max_is_one_line(capsys, tmp_path):
    long = str(tmp_path / ("a" * 250) / ("b" * 250)) * 10  # well beyond PATH_MAX (4096)
    err = _one_line(capsys, ["run", "--in-process", "--duration", "0.1", "--out", long], 2, "run folder")
    assert len(err) < 400, err  # the path is cut short in the message


def test_report_refuses_an_out_under_proc_before_any_experiment(capsys):
    t0 = time.monotonic()
    _one_line(capsys, ["report", "--quick", "--out", "/proc/report"], 2, "--out '/proc/report'")
    assert time.monotonic() - t0 < 30.0


def test_drop_refuses_an_animation_under_proc_before_simulating(capsys):
    t0 = time.monotonic()
    _one_line(capsys, ["drop", "--animate", "/proc/drop.gif"], 2, "--animate '/proc/drop.gif'", "cannot write")
    assert time.monotonic() - t0 < 30.0


def test_animate_refuses_an_out_under_proc(capsys, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("{}\n")
    (run / "trajectory.npz").write_bytes(b"")
    _one_line(capsys, ["animate", str(run), "--out", "/proc/run.gif"], 2, "--out '/proc/run.gif'", "cannot write")


def _bag(folder: Path, n: int = 60, close: bool = True) -> Path:
    """A real bag of ``n`` /clock messages (the project's writer); left open (half-written) if not ``close``."""
    from rosbags.typesys import Stores, get_typestore

    from pen_hand.ros.bag_writer import BagWriter

    ts = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(folder / "bag", version=9)
    writer.open()
    conn = writer.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=ts)
    for i in range(n):
        msg = ts.types["rosgraph_msgs/msg/Clock"](clock=ts.types["builtin_interfaces/msg/Time"](sec=i, nanosec=0))
        writer.write(conn, i * 10_000_000, ts.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"))
        if i % 10 == 9:
            writer.flush()
    if close:
        writer.close()
    else:
        snapshot = folder.with_name(folder.name + "-half")
        import shutil

        shutil.copytree(folder, snapshot)
        writer.close()
        shutil.rmtree(folder)
        snapshot.rename(folder)
    return folder / "bag"


def _truncate(bag: Path) -> None:
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])


def _random(bag: Path) -> None:
    (mcap,) = bag.glob("*.mcap")
    mcap.write_bytes(os.urandom(mcap.stat().st_size))


def _zero(bag: Path) -> None:
    (mcap,) = bag.glob("*.mcap")
    mcap.write_bytes(b"")


def _bad_metadata(bag: Path) -> None:
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: [[[\n")


def _empty(bag: Path) -> None:
    for f in bag.iterdir():
        f.unlink()


@pytest.mark.parametrize(
    "spoil",
    [_empty, _zero, _random, _truncate, _bad_metadata, "half-written"],
    ids=["empty", "zero-byte", "random", "truncated", "bad-metadata", "half-written"],
)
def test_animate_on_a_bag_it_cannot_read_is_one_line(capsys, tmp_path, spoil):
    from pen_common.core.params import load_config

    run = tmp_path / "run"
    run.mkdir()
    load_config().write(run / "config.yaml")
    bag = _bag(run, close=spoil != "half-written")
    if callable(spoil):
        spoil(bag)
    _one_line(capsys, ["animate", str(run), "--out", str(tmp_path / "a.gif")], 2, "cannot be read", "allowed")


# ----------------------------------------------------------------------------- disks, folders
def _file_size_limit(limit: int):
    def child() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # writes beyond: EFBIG (Python ignores SIGXFSZ)

    return child


@pytest.mark.slow
def test_a_disk_full_before_a_run_is_refused_in_one_line(tmp_path):
    """No room for even the run's config.yaml: refused before simulating, exit 2 (a file-size limit
    stands in for a full disk: the same write error, EFBIG for ENOSPC)."""
    out = tmp_path / "full"
    code, err = _pen_hand(
        "run", "--in-process", "--duration", "0.1", "--out", str(out), preexec_fn=_file_size_limit(64)
    )
    _assert_one_line(code, err, 2, f"run folder '{out}'", "config.yaml", "File too large", "free on its file system")


@pytest.mark.slow
def test_a_disk_filling_during_an_in_process_run_is_one_line(tmp_path):
    """config.yaml fits, trajectory.npz does not: one line naming the file and the free space, exit 1."""
    out = tmp_path / "filling"
    code, err = _pen_hand(
        "run", "--in-process", "--duration", "0.5", "--out", str(out), preexec_fn=_file_size_limit(64 * 1024)
    )
    _assert_one_line(code, err, 1, "cannot write", "trajectory.npz", "File too large", "free on its file system")


def _race_for(out: Path, racers: int) -> tuple[list, list[str]]:
    """``racers`` threads asking for the run folder ``out`` at the same moment: who got it, who was refused."""
    from pen_hand.core.runfolder import RunFolderError, new_run_folder

    go = threading.Barrier(racers)
    won: list = []
    refused: list[str] = []

    def race() -> None:
        go.wait()
        try:
            won.append(new_run_folder(out, "graph"))
        except RunFolderError as exc:
            refused.append(str(exc))

    threads = [threading.Thread(target=race) for _ in range(racers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return won, refused


def test_two_runs_given_one_out_at_once_never_share_it(tmp_path):
    """The folder is claimed atomically (its config.yaml created with O_EXCL), not checked then made:
    of eight racers exactly one gets it, the others are refused in one line."""
    for attempt in range(5):
        won, refused = _race_for(tmp_path / f"shared-{attempt}", 8)
        assert len(won) == 1 and len(refused) == 7, (won, refused)
        assert all("never" in r and "\n" not in r for r in refused), refused


# ----------------------------------------------------------------------------- a runaway
def test_a_runaway_is_reported_as_such_not_as_pen_kept(capsys, tmp_path):
    """The wrist damping at the top of its live range spins the hand (800 rad/s) and then loses the
    pen: both are said (RUNAWAY and the loss, never "pen kept"), and the run exits 0 as every lost pen
    does; a run that keeps the pen but leaves the bounds (here a bound set below the default run's
    wrist speed) exits 1: it must not pass for a good run."""
    out = tmp_path / "runaway"
    code = cli.main(
        ["run", "--in-process", "--duration", "0.3", "--set", "manipulation.damping=1.0", "--out", str(out)]
    )
    printed = capsys.readouterr().out
    assert code == 0, printed
    s = json.loads((out / "summary.json").read_text())
    assert s["runaway"] and "pen_hand.runaway.max_wrist_speed" in s["runaway"], s["runaway"]
    assert s["pen_lost"], s
    assert "RUNAWAY" in printed and "pen LOST" in printed and "pen kept" not in printed, printed
    kept = tmp_path / "kept"
    code = cli.main(
        ["run", "--in-process", "--duration", "0.3", "--set", "runaway.max_wrist_speed=1.0", "--out", str(kept)]
    )
    printed = capsys.readouterr().out
    assert code == 1, printed
    s = json.loads((kept / "summary.json").read_text())
    assert s["runaway"] and not s["pen_lost"], s
    assert "RUNAWAY" in printed and "pen kept" not in printed, printed


def test_the_default_run_is_no_runaway(tmp_path):
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run
    from pen_hand.core.runaway import runaway_reason

    cfg = load_config()
    traj = run(cfg, duration=0.5)
    b = cfg.run.runaway
    assert runaway_reason(traj, b.max_pen_angle, b.max_wrist_speed) is None
    assert runaway_reason(traj, b.max_pen_angle, 1.0) is not None  # the check can fail


# ----------------------------------------------------------------------------- Dask
@pytest.fixture
def silent_listener():
    """A TCP listener that accepts and never says a word (a Dask client used to wait for ever)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    srv.settimeout(0.2)
    stop = threading.Event()
    conns = []

    def serve() -> None:
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except OSError:
                pass

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    t.join(timeout=5)
    for c in conns:
        c.close()
    srv.close()


def test_a_scheduler_that_never_answers_is_given_up_in_its_time_out(monkeypatch, silent_listener):
    from pen_lab.core.executor import Backend, BackendError, executor

    monkeypatch.setenv("PEN_HAND_DASK_TIMEOUT", "1")
    t0 = time.monotonic()
    with pytest.raises(BackendError, match="said nothing in 1 s") as info:
        executor(Backend(scheduler=silent_listener))
    assert time.monotonic() - t0 < 15.0
    assert "\n" not in str(info.value) and "PEN_HAND_DASK_TIMEOUT" in str(info.value)


def test_an_inproc_scheduler_of_no_cluster_is_one_line_at_once(capfd):
    from pen_lab.core.executor import Backend, BackendError, executor

    t0 = time.monotonic()
    with pytest.raises(BackendError, match="inproc://bogus") as info:
        executor(Backend(scheduler="inproc://bogus"))
    gc.collect()  # a half-made Client's __del__ used to wait 20 s and print a traceback
    assert time.monotonic() - t0 < 10.0
    assert "not enough values" not in str(info.value)
    assert "Traceback" not in capfd.readouterr().err


def test_a_bad_dask_time_out_is_one_line(monkeypatch, silent_listener):
    from pen_lab.core.executor import Backend, BackendError, executor

    monkeypatch.setenv("PEN_HAND_DASK_TIMEOUT", "soon")
    with pytest.raises(BackendError, match="PEN_HAND_DASK_TIMEOUT='soon'"):
        executor(Backend(scheduler=silent_listener))


@pytest.mark.slow
def test_the_local_dask_dashboard_and_scheduler_bind_loopback():
    from pen_lab.core.executor import local_cluster

    cluster = local_cluster(1)
    try:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:"), cluster.scheduler_address
        assert "127.0.0.1" in cluster.dashboard_link, cluster.dashboard_link
        hosts = {sock.getsockname()[0] for sock in cluster.scheduler.http_server._sockets.values()}
        assert hosts == {"127.0.0.1"}, hosts  # Dask's default was 0.0.0.0: every interface
    finally:
        cluster.close()


# ----------------------------------------------------------------------------- signals
def test_sighup_is_caught_like_ctrl_c_unless_nohup_ignored_it():
    import signal

    from pen_hand.ros.run_setup import Interrupts, signal_exit_code

    before = signal.getsignal(signal.SIGHUP)
    try:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        with Interrupts() as caught:
            os.kill(os.getpid(), signal.SIGHUP)  # the default would end this process at once
            assert caught.signal == "SIGHUP"
        assert signal.getsignal(signal.SIGHUP) == signal.SIG_DFL
        signal.signal(signal.SIGHUP, signal.SIG_IGN)  # `nohup pen-hand run`: asked to outlive the terminal
        with Interrupts() as caught:
            os.kill(os.getpid(), signal.SIGHUP)
            assert caught.signal is None
    finally:
        signal.signal(signal.SIGHUP, before)
    assert (signal_exit_code("SIGINT"), signal_exit_code("SIGTERM"), signal_exit_code("SIGHUP")) == (130, 143, 129)


# ----------------------------------------------------------------------------- found by a review of the parameters
def test_use_sim_time_false_is_refused_before_anything_runs(capsys):
    """Every stamp of the graph is sim time: a run with the wall clock's stamps lost the pen at 1.03 s, exit 0,
    with command ages of -1.8e12 ms; a live set of the same value was refused already."""
    _one_line(capsys, ["run", "--set", "use_sim_time=false"], 2, "parameter 'use_sim_time' = False", "allowed: true")


def test_an_in_process_duration_meets_the_wall_time_rule_and_is_the_one_recorded(capsys, tmp_path):
    """``--duration`` of an in-process run bypassed the wall-time rule (3000 s at a 1 µs step started) and the
    run folder's config.yaml kept the file's 5 s; it is now applied to the configuration, as the graph's is."""
    argv = [
        "run",
        "--in-process",
        "--set",
        "timing.physics_step=1e-6",
        "--duration",
        "3000",
        "--out",
        str(tmp_path / "a"),
    ]
    _one_line(capsys, argv, 2, "parameter 'timing.physics_step' = 1e-06", "at most 600 s of physics")
    assert not (tmp_path / "a").exists()
    assert cli.main(["run", "--in-process", "--duration", "0.05", "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    from pen_common.core.params import load_config

    assert load_config(tmp_path / "b" / "config.yaml").get("pen_hand.duration") == 0.05
