"""The node server (pen_hand.ros.node_server): a node it forks is the node a fresh ``python -m`` starts.

Its own server per module (not the suite's, tests/conftest.py): real processes, real signals, the real
graph.  The same lockstep run, served and fresh, gives the same trajectory bit for bit; a served node
ends with a fresh one's exit code and message, gets its descriptors at their numbers, its own session
and its node's name, and dies with the process that asked for it and with the server.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pipe_reads import read_until

from pen_common.core.environment import BARRIER_ENV
from pen_common.core.params import DEFAULT_CONFIG, load_config
from pen_common.ros import graph
from pen_hand.core.threads import SINGLE_THREADED
from pen_hand.ros import proc_stat, served_process
from pen_hand.ros.processes import NodeProcesses
from pen_hand.ros.served_process import NODE_SERVER_ENV

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # real servers and graph runs

ESTIMATOR = graph.MODULE[graph.ESTIMATOR]
#: a parameter out of its range: the node refuses it as it declares it (one line, exit 2)
BAD_ARGV = ["--ros-args", "--params-file", str(DEFAULT_CONFIG), "-p", "timing.sensor_period:=-1.0"]
#: a killed process is gone within this on a busy machine (the server notices a closed connection within 1 s)
GONE_WITHIN_S = 30.0


@pytest.fixture(scope="module")
def server():
    running = served_process.start_server()
    yield running.socket
    assert running.stop() == 0, "the server stops cleanly on SIGTERM"


def _env(**extra: str) -> dict[str, str]:
    """This process's environment as the orchestrator gives it to a node (one BLAS thread), no server named."""
    env = {k: v for k, v in os.environ.items() if k != NODE_SERVER_ENV}
    return {**SINGLE_THREADED, **env, **extra}


def _wait_gone(pid: int) -> bool:
    deadline = time.monotonic() + GONE_WITHIN_S
    while proc_stat.alive(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_a_served_node_that_fails_ends_as_a_fresh_one_exit_code_and_message(server, tmp_path):
    fresh = subprocess.run(
        [sys.executable, "-m", ESTIMATOR, *BAD_ARGV], env=_env(), capture_output=True, text=True, timeout=120
    )
    with open(tmp_path / "served.log", "wb") as log:
        p = served_process.start(server, [sys.executable, "-m", ESTIMATOR, *BAD_ARGV], _env(), stdout=log.fileno())
    p.stdin.close()
    code = p.wait(timeout=120)
    served = (tmp_path / "served.log").read_text()
    assert fresh.returncode == code == 2, (fresh.returncode, code, served)
    last = fresh.stderr.strip().splitlines()[-1]
    assert "timing.sensor_period" in last and served.strip().splitlines()[-1] == last


def test_refused_requests_say_why_and_the_orchestrator_would_start_them_fresh(server, tmp_path):
    with open(tmp_path / "x.log", "wb") as log:
        with pytest.raises(served_process.Refused, match="not a node of the graph"):
            served_process.start(server, [sys.executable, "-m", "json.tool"], _env(), stdout=log.fileno())
        cmd = [sys.executable, "-m", ESTIMATOR, *BAD_ARGV]
        for name in ("NUMBA_CACHE_DIR", "PYTHONPATH", "OMP_NUM_THREADS"):  # a name, each kind of rule
            with pytest.raises(served_process.Refused, match=name):
                served_process.start(server, cmd, _env(**{name: str(tmp_path)}), stdout=log.fileno())
        for env in (_env(PYTHONUNBUFFERED="1"), {k: v for k, v in _env().items() if k != "PYTHONUNBUFFERED"}):
            p = served_process.start(server, cmd, env, stdout=log.fileno())  # honoured by the child, not refused
            p.stdin.close()
            assert p.wait(timeout=120) == 2
    said: list[str] = []
    procs = NodeProcesses(tmp_path, say=said.append)
    p = procs.start(graph.ESTIMATOR, cmd, _env(**{NODE_SERVER_ENV: server, "NUMBA_CACHE_DIR": str(tmp_path)}))
    assert isinstance(p, subprocess.Popen) and "started as a fresh process" in said[0], said
    assert p.wait(timeout=120) == 2
    procs.stop()
    assert not served_process.servable(["/usr/bin/python3.9", "-m", ESTIMATOR])
    assert not served_process.servable([sys.executable, "-m", "json.tool"])
    assert served_process.servable([sys.executable, "-m", ESTIMATOR, "--ros-args"])


def test_no_server_at_the_socket_is_one_clear_error_before_the_run_folder(tmp_path):
    none = str(tmp_path / "none.sock")
    with pytest.raises(OSError, match=r"\$PEN_HAND_NODE_SERVER=.*no node server"):
        served_process.check_server({NODE_SERVER_ENV: none})
    # mid-run (the server gone since the check): refused, so that the node starts fresh
    with open(tmp_path / "x.log", "wb") as log, pytest.raises(served_process.Refused, match="no node server"):
        served_process.start(none, [sys.executable, "-m", ESTIMATOR], _env(), stdout=log.fileno())
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "pen_hand", "run", "--duration", "0.5", "--out", str(out)],
        env=_env(**{NODE_SERVER_ENV: none}),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and not out.exists(), done.stdout + done.stderr
    assert (
        done.stderr.strip().splitlines()[-1].startswith(f"pen-hand: error: ${NODE_SERVER_ENV}={none}: no node server")
    )


def test_a_served_node_has_its_descriptors_session_and_name_and_stops_on_sigint(server, tmp_path):
    """The start barrier's pipe arrives at its own number: the node says "imported" on it and waits for
    "go" on its stdin; then it spins until SIGINT to its process group, and exits 0 as a fresh one does."""
    r, w = os.pipe()
    os.set_inheritable(w, True)
    env = _env(**{BARRIER_ENV: str(w)})
    argv = ["--ros-args", "--params-file", str(DEFAULT_CONFIG)]
    with open(tmp_path / "served.log", "wb") as log:
        p = served_process.start(
            server, [sys.executable, "-m", ESTIMATOR, *argv], env, stdout=log.fileno(), pass_fds=(w,)
        )
    os.close(w)
    assert os.getsid(p.pid) == p.pid, "its own session, as start_new_session gives a fresh one"
    assert Path(f"/proc/{p.pid}/comm").read_text().strip() == graph.ESTIMATOR
    said = read_until(r, 60, b"\0")  # until it closes its end, after "imported": then it waits for "go"
    os.close(r)
    assert b"imported" in said, (said, (tmp_path / "served.log").read_text())
    # at the barrier, before rclpy: the descriptors it was given and nothing of the server's
    held = sorted(os.readlink(f"/proc/{p.pid}/fd/{fd}") for fd in os.listdir(f"/proc/{p.pid}/fd"))
    assert not [h for h in held if h.startswith("socket:")], held
    assert len(held) == 3 and str(tmp_path / "served.log") in held, held  # stdin, and the log twice
    p.stdin.write(b"go\n")
    p.stdin.close()
    deadline = time.monotonic() + 60
    while "endpoints created" not in (tmp_path / "served.log").read_text():
        assert p.poll() is None and time.monotonic() < deadline, (tmp_path / "served.log").read_text()
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=30) == 0, (tmp_path / "served.log").read_text()


@pytest.mark.parametrize("stop", ["sigint", "stdin closed"])
def test_a_start_stopped_at_the_barrier_ends_a_served_node_as_a_fresh_one(server, tmp_path, stop):
    """Stopped before "go" (a run stopped during start-up), both exit 0.  SIGINT: the handler ends the process at
    once.  Its stdin closed without "go" (the orchestrator's call-off): spin returns 0, and the module's
    sys.exit(0) goes up to the interpreter's top, through the server's frames in a served node."""
    argv = ["--ros-args", "--params-file", str(DEFAULT_CONFIG)]
    codes = {}
    for how in ("fresh", "served"):
        r, w = os.pipe()
        os.set_inheritable(w, True)
        env = _env(**{BARRIER_ENV: str(w)})
        with open(tmp_path / f"{how}.log", "wb") as log:
            cmd = [sys.executable, "-m", ESTIMATOR, *argv]
            if how == "served":
                p = served_process.start(server, cmd, env, stdout=log.fileno(), pass_fds=(w,))
            else:
                p = subprocess.Popen(
                    cmd, env=env, stdin=subprocess.PIPE, stdout=log, stderr=subprocess.STDOUT,
                    pass_fds=(w,), start_new_session=True,
                )  # fmt: skip
        os.close(w)
        said = read_until(r, 60, b"\0")
        os.close(r)
        assert b"imported" in said, (how, said, (tmp_path / f"{how}.log").read_text())
        if stop == "sigint":
            os.killpg(p.pid, signal.SIGINT)
        else:
            p.stdin.close()
        codes[how] = p.wait(timeout=60)
        p.stdin.close()
    served_log = (tmp_path / "served.log").read_text()
    assert codes == {"fresh": 0, "served": 0}, (codes, served_log[-2000:])
    assert "Error" not in served_log
    assert ("called off" in served_log) == (stop == "stdin closed"), served_log[-2000:]


_ASKER = """
import os, resource, sys, time
from pen_hand.ros import proc_stat, served_process
resource.setrlimit(resource.RLIMIT_FSIZE, (123456789, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
os.umask(0o027)
log = open(sys.argv[2], "wb")
p = served_process.start(sys.argv[1], [sys.executable, "-m", sys.argv[3], *sys.argv[4:]], dict(os.environ), stdout=log.fileno())
print(p.pid, flush=True)
time.sleep(600)
"""


def test_a_served_node_dies_with_the_process_that_asked_for_it(server, tmp_path):
    argv = ["--ros-args", "--params-file", str(DEFAULT_CONFIG)]
    asker = subprocess.Popen(
        [sys.executable, "-c", _ASKER, server, str(tmp_path / "node.log"), ESTIMATOR, *argv],
        env=_env(),
        stdout=subprocess.PIPE,
    )
    said = read_until(asker.stdout.fileno(), 120, b"\n")
    assert said.strip().isdigit(), said
    pid = int(said)
    assert proc_stat.alive(pid)
    # what a fresh child would have inherited from its parent: the asker's limits and umask
    assert re.search(r"Max file size\s+123456789\s", Path(f"/proc/{pid}/limits").read_text())
    assert "Umask:\t0027" in Path(f"/proc/{pid}/status").read_text()
    asker.kill()  # SIGKILL: nothing of it runs on; its connection closes with it
    asker.wait()
    assert _wait_gone(pid), f"the node {pid} outlived the process that asked for it"


def test_served_nodes_die_with_the_server(tmp_path):
    running = served_process.start_server()
    try:
        argv = ["--ros-args", "--params-file", str(DEFAULT_CONFIG)]
        with open(tmp_path / "node.log", "wb") as log:
            p = served_process.start(
                running.socket, [sys.executable, "-m", ESTIMATOR, *argv], _env(), stdout=log.fileno()
            )
        running.proc.kill()
        running.proc.wait()
        assert _wait_gone(p.pid), f"the node {p.pid} outlived its server"
        # the status went with the server: the orchestrator is told what the death signal did
        assert p.wait(timeout=GONE_WITHIN_S) == -signal.SIGKILL
    finally:
        running.stop()


def test_the_same_lockstep_run_served_and_fresh_is_the_same_trajectory(server, tmp_path):
    """The run the suite's graph tests make through the server is the run a user's fresh processes make."""
    runs, run_s = {}, 1.0
    for how, env in (("served", _env(**{NODE_SERVER_ENV: server})), ("fresh", _env())):
        out = tmp_path / how
        done = subprocess.run(
            [sys.executable, "-m", "pen_hand", "run", "--duration", str(run_s), "--out", str(out)],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        forked = done.stdout.count("forked by the node server") + done.stderr.count("forked by the node server")
        assert forked == (len(graph.MODULE) if how == "served" else 0), done.stdout + done.stderr
        runs[how] = np.load(out / "trajectory.npz")
        assert json.loads((out / "summary.json").read_text())["exit_codes"] == dict.fromkeys(graph.MODULE, 0)
    served, fresh = runs["served"], runs["fresh"]
    assert sorted(served.files) == sorted(fresh.files)
    differ = [
        k
        for k in fresh.files
        if k != "meta_json" and not np.array_equal(served[k], fresh[k], equal_nan=fresh[k].dtype.kind == "f")
    ]
    assert not differ, differ
    assert len(fresh["t"]) == round(run_s / load_config().get("timing.sensor_period"))  # every sample of the run
