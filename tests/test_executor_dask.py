"""Dask as the scale-out backend: the same rows on every backend, a killed
worker's task rerun, finished points never recomputed, and clear errors for bad backends.

Why this file is over 300 lines: the tests on a real LocalCluster share one, started once for the module (a second file would start its own).

The cluster tests start a real ``distributed.LocalCluster`` of two single-threaded worker
processes (one for the module, through :func:`pen_lab.core.executor.local_cluster`); nothing
is mocked.  Time-outs are generous: the machine is shared.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import pytest

from pen_hand.cli import main
from pen_lab.core.executor import Backend, BackendError, DaskExecutor, executor

distributed = pytest.importorskip("distributed")

#: a small sweep: 3 frequencies of 1 s (below, around and above the q_max peak)
OMEGAS = (5.0, 19.0, 40.0)
#: what may differ between two runs of the same point (the wall time)
NOT_COMPARED = {"wall_s"}


@pytest.fixture(scope="module")
def cluster():
    from pen_lab.core.executor import local_cluster

    c = local_cluster(2)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def backend(cluster):
    """The module's LocalCluster as a backend (``scheduler=``: the cluster outlives each executor)."""
    return Backend(scheduler=cluster.scheduler_address)


@pytest.fixture(scope="module")
def client(cluster):
    """A client of our own, to look at the scheduler."""
    with distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def cfg():
    from pen_common.core.params import load_config

    return load_config()


def same(a, b) -> bool:
    """Equal, point for point: floats exactly (NaN equal to NaN), containers element by element."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def compared(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in NOT_COMPARED}


def square(x):
    return x * x


def fail_at(i, bad):
    if i == bad:
        raise ValueError(f"task {i} fails")
    time.sleep(0.2)
    return i


def sleepy(marker_dir: str, i: int) -> int:
    (Path(marker_dir) / f"started-{i}").touch()
    time.sleep(2.0)
    return i


def die_once(marker_dir: str, i: int, kill: tuple) -> int:
    """``i * i``; the first run of an index in ``kill`` kills its own worker process instead."""
    d = Path(marker_dir)
    with open(d / f"runs-{i}", "a") as fh:
        fh.write(f"{os.getpid()}\n")
    first = not (d / f"killed-{i}").exists()
    if i in kill and first:
        (d / f"killed-{i}").write_text(str(os.getpid()))
        os._exit(1)
    return i * i


def wait_until(check, timeout: float = 120.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if check():
            return True
        time.sleep(0.2)
    return check()


# ---------------------------------------------------------------- validation (no cluster)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"scheduler": "localhost:8786"}, ("scheduler = 'localhost:8786'", "tcp://HOST:PORT")),
        ({"scheduler": "http://host:8786"}, ("scheduler = 'http://host:8786'", "tcp://HOST:PORT")),
        ({"scheduler": "tcp://host:99999"}, ("scheduler = 'tcp://host:99999'",)),
        ({"scheduler": "tcp://host"}, ("scheduler = 'tcp://host'",)),
        ({"workers": 0}, ("workers = 0", "integer >= 1")),
        ({"workers": 1.5}, ("workers = 1.5", "integer >= 1")),
        ({"workers": True}, ("workers = True",)),
        ({"jobs": 0}, ("jobs = 0", "integer >= 1")),
        ({"scheduler": "tcp://h:8786", "workers": 2}, ("scheduler = 'tcp://h:8786' and workers = 2", "give one")),
    ],
)
def test_backend_refuses_bad_values_naming_them(kwargs, words):
    with pytest.raises(BackendError) as err:
        Backend(**kwargs)
    for w in words:
        assert w in str(err.value)
    assert isinstance(err.value, ValueError)  # the CLI's exit 2


@pytest.mark.parametrize(
    "url", ["tcp://127.0.0.1:8786", "tcp://my-host.example.org:8786", "tls://10.0.0.2:8786", "tcp://[::1]:8786"]
)
def test_backend_accepts_dask_addresses(url):
    b = Backend(scheduler=url)
    assert b.dask and b.scheduler == url


def test_plain_integers_stay_local():
    assert not Backend(jobs=3).dask
    with executor(1) as ex:
        assert type(ex).__name__ == "SerialExecutor"
    with pytest.raises(ValueError, match="jobs = 0"):
        executor(0)


def test_unknown_scheduler_host_is_refused_at_once():
    # like docs/guide.md's placeholder HOST ("Clusters"): a name lookup says so at once (not distributed's 30 s connect time-out)
    with pytest.raises(BackendError, match="host 'no-such-host.invalid' is not known"):
        with executor(Backend(scheduler="tcp://no-such-host.invalid:8786"), tasks=1):
            pass


def test_no_task_starts_no_cluster():
    # a sweep whose every point is done: nothing to start, nothing to reach
    with executor(Backend(scheduler="tcp://127.0.0.1:1"), tasks=0) as ex:
        assert list(ex.imap_unordered(square, [])) == []


@pytest.mark.parametrize(
    "argv, words",
    [
        (["sweep", "--scheduler", "localhost:8786"], ("--scheduler = 'localhost:8786'", "tcp://HOST:PORT")),
        (["sweep", "--workers", "0"], ("--workers = 0", "integer >= 1")),
        (["sweep", "--jobs", "0"], ("--jobs = 0",)),
        (["sweep", "--graph", "--workers", "2"], ("--graph", "DDS")),
        (["sweep", "--graph", "--scheduler", "tcp://127.0.0.1:8786"], ("--graph", "DDS")),
        (["portraits", "--workers", "0"], ("--workers = 0",)),
        (["report", "--scheduler", "8786"], ("--scheduler = '8786'",)),
    ],
)
def test_cli_bad_backend_exits_2_before_anything_runs(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not out.exists()


@pytest.mark.parametrize("cmd", ["sweep", "portraits", "report"])
def test_cli_scheduler_and_workers_are_exclusive(cmd, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_cli_help_explains_the_backend_options(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--scheduler URL" in text and "existing Dask scheduler" in text and "tcp://HOST:8786" in text
    assert "--workers N" in text and "local Dask cluster" in text and "dashboard" in text


# ---------------------------------------------------------------- on a real LocalCluster


@pytest.mark.slow
def test_sweep_rows_identical_on_serial_processes_and_dask(backend, cfg):
    from pen_lab.core.experiments.sweep import SweepSpec, run_sweep

    spec = SweepSpec(omegas=OMEGAS, duration=1.0)
    rows = {
        name: run_sweep(spec, cfg, None, jobs=jobs, plot=False).rows
        for name, jobs in (("serial", 1), ("processes", 2), ("dask", backend))
    }
    assert [r["omega"] for r in rows["dask"]] == list(OMEGAS)
    for name in ("processes", "dask"):
        for a, b in zip(rows["serial"], rows[name], strict=True):
            diff = [k for k in compared(a) if not same(a[k], b.get(k))]
            assert compared(a).keys() == compared(b).keys() and not diff, (name, a["omega"], diff)
    assert any(not r["pen_lost"] for r in rows["dask"])  # the comparison is about real numbers


@pytest.mark.slow
def test_resumed_sweep_on_dask_computes_only_the_missing_points(backend, cfg, tmp_path):
    from pen_lab.core.experiments.sweep import SweepSpec, run_sweep

    out = tmp_path / "sweep"
    first = run_sweep(SweepSpec(omegas=OMEGAS[:2], duration=1.0), cfg, out, jobs=1, plot=False)
    assert first.ran == 2
    kept = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in (out / "points").iterdir()}
    res = run_sweep(SweepSpec(omegas=OMEGAS, duration=1.0), cfg, out, jobs=backend, plot=False)
    assert (res.ran, res.skipped) == (1, 2)
    now = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in (out / "points").iterdir()}
    assert len(now) == 3 and all(now[name] == kept[name] for name in kept)  # finished points untouched
    walls = {r["omega"]: r["wall_s"] for r in res.rows}
    assert all(walls[r["omega"]] == r["wall_s"] for r in first.rows)  # their rows are the recorded ones
    again = run_sweep(SweepSpec(omegas=OMEGAS, duration=1.0), cfg, out, jobs=backend, plot=False)
    assert (again.ran, again.skipped) == (0, 3)


@pytest.mark.slow
def test_results_in_completion_order_with_their_index(backend):
    with executor(backend, tasks=5) as ex:
        assert isinstance(ex, DaskExecutor) and ex.workers == 2
        got = list(ex.imap_unordered(square, [(i,) for i in range(5)]))
        assert sorted(got) == [(i, i * i) for i in range(5)]
        assert ex.map(square, [(i,) for i in range(5)]) == [i * i for i in range(5)]


@pytest.mark.slow
def test_exception_propagates_and_the_rest_is_cancelled(backend, client):
    with executor(backend) as ex:
        with pytest.raises(ValueError, match="task 0 fails"):
            for _ in ex.imap_unordered(fail_at, [(i, 0) for i in range(8)]):
                pass
        # still connected: the tasks are gone because they were cancelled, not because the client left
        assert wait_until(lambda: not any(k.startswith("fail_at-") for k in client.run_on_scheduler(_task_keys)))


@pytest.mark.slow
def test_a_consumer_that_stops_cancels_the_tasks_not_done(backend, client, tmp_path):
    with executor(backend) as ex:
        it = ex.imap_unordered(sleepy, [(str(tmp_path), i) for i in range(10)])
        first = next(it)
        it.close()
        assert first[0] in range(10)
        # still connected: 10 tasks of 2 s on 2 workers would keep the scheduler busy for 10 s
        assert wait_until(lambda: not any(k.startswith("sleepy-") for k in client.run_on_scheduler(_task_keys)))
        started = len(list(tmp_path.iterdir()))
        time.sleep(3.0)  # longer than a task: none starts any more
        assert len(list(tmp_path.iterdir())) == started < 10


def _task_keys(dask_scheduler=None):
    return [str(k) for k in dask_scheduler.tasks]


@pytest.mark.slow
def test_workers_backend_starts_and_closes_its_own_cluster(capsys):
    with executor(Backend(workers=2), tasks=1) as ex:  # never more workers than tasks
        assert ex.workers == 1
        assert ex.map(square, [(3,)]) == [9]
        address = ex._client.scheduler.address
    assert ex._cluster is None and ex._client is None
    assert capsys.readouterr().err.count("Dask dashboard") == 1
    with pytest.raises(OSError):  # the cluster is gone
        distributed.Client(address, timeout=2)


@pytest.mark.slow
def test_shared_backend_starts_one_cluster_for_several_executors(capsys):
    from pen_lab.core.executor import shared_backend

    with shared_backend(3) as same:
        assert same == 3  # local processes: nothing to share
    with shared_backend(Backend(workers=1)) as b:
        assert b.scheduler is not None
        for _ in range(2):
            with executor(b, tasks=2) as ex:
                assert ex.map(square, [(2,), (5,)]) == [4, 25]
    assert capsys.readouterr().err.count("Dask dashboard") == 1
    with pytest.raises(OSError):  # closed on exit
        distributed.Client(b.scheduler, timeout=2)


@pytest.mark.slow
def test_a_killed_workers_task_is_rerun(backend, tmp_path):
    # last of the module: the nanny restarts the two workers it kills
    kill = (1, 4)
    with executor(backend) as ex:
        got = list(ex.imap_unordered(die_once, [(str(tmp_path), i, kill) for i in range(6)]))
    assert sorted(i for i, _ in got) == list(range(6))  # every result, once each
    assert dict(got) == {i: i * i for i in range(6)}
    for i in kill:
        assert (tmp_path / f"killed-{i}").exists()
        assert len((tmp_path / f"runs-{i}").read_text().split()) >= 2  # killed, then rerun
