"""The nodes started by hand, as a ROS user does (issue 12): no orchestrator.

Each node is its console script from the venv's ``bin`` (what ``ros2 run``
starts: the same entry points colcon installs to ``lib/<package>``), started
one after the other with ``--ros-args --params-file config/pen_hand.yaml``, on a
ROS_DOMAIN_ID of its own (picked free, as ``pen-hand run`` does) with
discovery limited to this host.  Waits are generous: the machine may be busy.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import REPO, call_service, probe_context

pytestmark = [pytest.mark.integration, pytest.mark.slow]

BIN = Path(sys.executable).parent
PARAMS = ["--ros-args", "--params-file", "config/pen_hand.yaml"]
DURATION = 5.0  # s: 500 samples at 100 Hz
SAMPLES = 500
#: no fixed short deadline: a by-hand graph discovers late joiners at Fast DDS's periodic announcement,
#: and the machine may be busy; a run of 5 s simulated takes seconds when quiet
RUN_TIMEOUT_S = 600.0
STOP_TIMEOUT_S = 60.0


class ByHand:
    """Node processes started from their console scripts, each with its log file."""

    def __init__(self, tmp_path: Path):
        from pen_hand.ros.domain import graph_environment, pick_domain_id

        self.domain = pick_domain_id()
        self.env = graph_environment(self.domain)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.env.pop("PEN_HAND_BARRIER_FD", None)
        self.logs = tmp_path / "logs"
        self.logs.mkdir()
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, executable: str, *args: str) -> subprocess.Popen:
        exe = BIN / executable
        assert os.access(exe, os.X_OK), f"{exe}: not installed (make venv)"
        log = open(self.logs / f"{executable}.log", "wb")
        self.procs[executable] = subprocess.Popen(
            [str(exe), *PARAMS, *args], cwd=REPO, env=self.env, stdout=log, stderr=subprocess.STDOUT
        )
        log.close()
        return self.procs[executable]

    def start_argv(self, executable: str, argv: list[str]) -> subprocess.Popen:
        """``executable`` with exactly ``argv`` (e.g. what launch_ros gives it), in a process group of its own."""
        exe = BIN / executable
        log = open(self.logs / f"{executable}.log", "wb")
        self.procs[executable] = subprocess.Popen(
            [str(exe), *argv], cwd=REPO, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        log.close()
        return self.procs[executable]

    def log(self, executable: str) -> str:
        return (self.logs / f"{executable}.log").read_text(errors="replace")

    def logs_text(self) -> str:
        return "\n".join(f"--- {name}\n{self.log(name)[-3000:]}" for name in self.procs)

    def wait(self, executable: str, timeout: float) -> int:
        try:
            return self.procs[executable].wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{executable} still running after {timeout:g} s\n{self.logs_text()}") from None

    def interrupt(self, executable: str) -> int:
        """Ctrl-C, as in the user's terminal; the exit code."""
        p = self.procs[executable]
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        return self.wait(executable, STOP_TIMEOUT_S)

    def kill_all(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


@pytest.fixture
def by_hand(tmp_path):
    nodes = ByHand(tmp_path)
    yield nodes
    nodes.kill_all()


def _samples_in_log(text: str) -> int:
    m = re.search(r"run over: \{'samples': (\d+)", text)
    assert m, text[-3000:]
    return int(m.group(1))


def test_four_nodes_by_hand_run_500_lockstep_samples_and_stop(by_hand):
    """Without a recorder and without the orchestrator: pen_sim runs stop_after and exits 0."""
    by_hand.start("pen_sim", "-p", f"stop_after:={DURATION}")
    for executable in ("pen_sensors", "pen_estimator", "pen_controller"):
        by_hand.start(executable)
    assert by_hand.wait("pen_sim", RUN_TIMEOUT_S) == 0, by_hand.logs_text()
    log = by_hand.log("pen_sim")
    assert _samples_in_log(log) == SAMPLES
    assert "'pen_lost': False" in log and "'commands_rejected': 0" in log, log[-2000:]
    for executable in ("pen_sensors", "pen_estimator", "pen_controller"):
        assert by_hand.interrupt(executable) == 0, by_hand.logs_text()


def test_nodes_and_recorder_by_hand_record_the_run_of_the_in_process_runner(by_hand, tmp_path):
    """The recorder's own executable: every node waits for it, its bag holds the 500 samples,
    it exits 0 by itself, and the run equals the in-process run bit for bit."""
    import numpy as np

    from pen_common.core.params import load_config
    from pen_common.ros import graph
    from pen_hand.core import inprocess
    from pen_hand.ros import bag

    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(REPO / "config" / "pen_hand.yaml", run / "config.yaml")
    wait = ["-p", "wait_for_recorder:=true"]
    by_hand.start("pen_recorder", "-p", f"out:={run / 'bag'}")
    by_hand.start("pen_sim", *wait, "-p", f"stop_after:={DURATION}")
    for executable in ("pen_sensors", "pen_estimator", "pen_controller"):
        by_hand.start(executable, *wait)
    assert by_hand.wait("pen_recorder", RUN_TIMEOUT_S) == 0, by_hand.logs_text()
    assert by_hand.wait("pen_sim", STOP_TIMEOUT_S) == 0, by_hand.logs_text()
    assert _samples_in_log(by_hand.log("pen_sim")) == SAMPLES
    for executable in ("pen_sensors", "pen_estimator", "pen_controller"):
        assert by_hand.interrupt(executable) == 0, by_hand.logs_text()

    counts: dict[str, int] = {}
    for topic, _, _ in bag.read_messages(run / "bag"):
        counts[topic] = counts.get(topic, 0) + 1
    for t in graph.TOPICS:
        if t.per_sample:
            assert counts.get(t.name) == SAMPLES, (t.name, counts.get(t.name))
    graph_traj = bag.trajectory_from_bag(run)
    local = inprocess.run(load_config(run / "config.yaml"), duration=DURATION, record_rate_hz=None)
    assert np.array_equal(graph_traj.t, local.t) and len(local.t) == SAMPLES
    for group in ("truth", "perception", "estimate", "command", "reference"):
        a, b = getattr(local, group), getattr(graph_traj, group)
        assert set(a) == set(b), group
        for name in a:
            assert np.array_equal(a[name], b[name], equal_nan=True), (group, name)


def _call(node, executor, client, request, timeout: float):
    return call_service(lambda t: executor.spin_once(timeout_sec=t), client, request, timeout)


def test_start_up_only_parameters_are_read_only_over_dds(by_hand):
    """`ros2 param describe` / `set` as the CLI does them: describe_parameters and set_parameters services."""
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, SetParameters
    from rclpy.executors import SingleThreadedExecutor

    # the probe's participant exists before the nodes' (a late joiner waits for the periodic announcement)
    with probe_context(by_hand.domain) as ctx:
        node = rclpy.create_node("param_probe", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        by_hand.start("pen_sim")  # waits for the other nodes: its parameter services answer meanwhile
        by_hand.start("pen_controller")
        timeout = 120.0

        def describe(target: str, name: str):
            client = node.create_client(DescribeParameters, f"/{target}/describe_parameters")
            return _call(node, executor, client, DescribeParameters.Request(names=[name]), timeout).descriptors[0]

        def set_double(target: str, name: str, value: float):
            client = node.create_client(SetParameters, f"/{target}/set_parameters")
            p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
            return _call(node, executor, client, SetParameters.Request(parameters=[p]), timeout).results[0]

        stiffness = describe("pen_sim", "contact.stiffness")
        assert stiffness.read_only, stiffness
        assert "start-up" in stiffness.additional_constraints and "N/m^a" in stiffness.description
        assert stiffness.floating_point_range[0].from_value == 0.0  # the range the file may hold stays
        refused = set_double("pen_sim", "contact.stiffness", 1.0e5)
        assert not refused.successful and "read-only" in refused.reason and "contact.stiffness" in refused.reason
        assert describe("pen_controller", "pen.mass").read_only  # a shared key, start-up only here too

        frequency = describe("pen_controller", "reference.frequency")  # live: settable, with its range
        assert not frequency.read_only and frequency.floating_point_range[0].to_value == 1000.0
        assert set_double("pen_controller", "reference.frequency", 12.0).successful
        bad = set_double("pen_controller", "grasp.gain", -5.0)
        assert not bad.successful and "grasp.gain" in bad.reason
        # a live gain has a finite range: a stranger on the domain cannot set 1e9 (the hand would spin)
        gain = describe("pen_controller", "grasp.gain")
        assert not gain.read_only and gain.floating_point_range[0].to_value == 1e5, gain
        huge = set_double("pen_controller", "grasp.gain", 1e9)
        assert not huge.successful and "grasp.gain" in huge.reason, huge
        node.destroy_node()
    assert by_hand.interrupt("pen_sim") == 0, by_hand.logs_text()
    assert by_hand.interrupt("pen_controller") == 0, by_hand.logs_text()


def test_launched_as_launch_ros_does_the_arguments_reach_the_nodes_and_two_sigints_stop_each_cleanly(
    by_hand, tmp_path, monkeypatch
):
    """Each node started with exactly the argv launch_ros gives it for the launch file's ``Node``
    (``--params-file`` the config, then launch_ros's temporary file of the arguments), then Ctrl-C as
    ``ros2 launch`` delivers it: the terminal's SIGINT to the process group and launch's own, two each."""
    import rclpy
    from launch_stand_in import launch_file_nodes, launch_ros_argv
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor

    from pen_common.ros import graph

    nodes = launch_file_nodes(monkeypatch)(
        config=str(REPO / "config" / "pen_hand.yaml"), controller="predictive", duration="0"
    )
    with probe_context(by_hand.domain) as ctx:
        probe = rclpy.create_node("launch_probe", context=ctx)  # before the nodes: no late-joiner wait
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        for node in nodes.values():
            by_hand.start_argv(node["executable"], launch_ros_argv(node, tmp_path))
        deadline = time.monotonic() + RUN_TIMEOUT_S
        while "graph connected; stepping" not in by_hand.log("pen_sim"):
            assert time.monotonic() < deadline and by_hand.procs["pen_sim"].poll() is None, by_hand.logs_text()
            time.sleep(0.1)
        client = probe.create_client(GetParameters, f"/{graph.CONTROLLER}/get_parameters")
        reply = _call(probe, executor, client, GetParameters.Request(names=["kind", "clock_mode"]), 120.0)
        assert [v.string_value for v in reply.values] == ["predictive", "lockstep"]
        probe.destroy_node()
    for p in by_hand.procs.values():
        for _ in range(2):
            p.send_signal(signal.SIGINT)
            time.sleep(0.005)
    codes = {name: by_hand.wait(name, STOP_TIMEOUT_S) for name in list(by_hand.procs)}
    assert codes == {name: 0 for name in codes}, by_hand.logs_text()


def test_a_second_simulator_on_the_domain_is_named_and_refused(by_hand, tmp_path):
    """One simulator per run: a pen_sim started once the graph steps refuses to run (exit 1, saying why),
    and the run's own keeps stepping, reporting it."""
    by_hand.start("pen_sim", "-p", "stop_after:=0.0")
    for executable in ("pen_sensors", "pen_estimator", "pen_controller"):
        by_hand.start(executable)
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while "graph connected; stepping" not in by_hand.log("pen_sim"):
        assert time.monotonic() < deadline and by_hand.procs["pen_sim"].poll() is None, by_hand.logs_text()
        time.sleep(0.1)
    exe = BIN / "pen_sim"
    log = tmp_path / "second_sim.log"
    with open(log, "wb") as fh:
        second = subprocess.Popen([str(exe), *PARAMS], cwd=REPO, env=by_hand.env, stdout=fh, stderr=subprocess.STDOUT)
    try:
        code = second.wait(timeout=RUN_TIMEOUT_S)
    finally:
        if second.poll() is None:
            second.kill()
            second.wait()
    text = log.read_text(errors="replace")
    assert code == 1, text
    assert f"refused to run: 2 nodes named /pen_sim on ROS_DOMAIN_ID {by_hand.domain}; one simulator per run" in text
    assert by_hand.procs["pen_sim"].poll() is None, by_hand.logs_text()  # the run's own simulator steps on
    deadline = time.monotonic() + STOP_TIMEOUT_S
    while "a second node named /pen_sim joined" not in by_hand.log("pen_sim"):
        assert time.monotonic() < deadline, by_hand.logs_text()
        time.sleep(0.1)
    for executable in ("pen_sim", "pen_sensors", "pen_estimator", "pen_controller"):
        assert by_hand.interrupt(executable) == 0, by_hand.logs_text()


def _until_ready_or_exit(by_hand, executable: str, timeout: float) -> int | None:
    """The node's exit code if it ends, None once it logs that its endpoints are created (it is then killed)."""
    deadline = time.monotonic() + timeout
    p = by_hand.procs[executable]
    while time.monotonic() < deadline:
        if p.poll() is not None:
            return p.returncode
        if "endpoints created" in by_hand.log(executable):
            p.kill()
            p.wait()
            return None
        time.sleep(0.05)
    raise AssertionError(f"{executable} neither ready nor ended after {timeout:g} s\n{by_hand.logs_text()}")


@pytest.mark.parametrize(
    "args, needle",
    [
        # a misspelt key: rclpy ignored it, so the default ran without a word
        (
            ["-p", "reference.frequncy:=12.0"],
            "parameter 'reference.frequncy' is not one of /pen_controller's (did you mean 'reference.frequency'?)",
        ),
        # the graph's stamps are sim time: a node on the wall clock stamped its commands 1.8e12 ms away
        (["-p", "use_sim_time:=false"], "parameter 'use_sim_time' = False: not an allowed value; allowed: true"),
        # the graph's tables name its nodes: a renamed one ended in a KeyError
        (["-r", "__node:=renamed"], "node renamed to 'renamed'"),
        # out of range: rclpy's traceback before
        (["-p", "gravity:=-1.0"], "parameter 'gravity' = -1.0: InvalidParameterValue; allowed: a finite number >= 0"),
    ],
)
def test_a_node_refuses_what_it_cannot_take_in_one_line_before_it_runs(by_hand, args, needle):
    by_hand.start("pen_controller", *args)
    code = _until_ready_or_exit(by_hand, "pen_controller", timeout=120.0)
    log = by_hand.log("pen_controller")
    assert code == 2, log
    assert needle in log and "Traceback" not in log, log


def test_a_number_given_as_the_other_kind_is_read_as_the_loader_reads_it(by_hand):
    """``gravity:=10`` (an int for a float) and ``delay_seed:=1.0`` (a float for an int): the in-process run took
    them, rclpy refused them with a traceback."""
    by_hand.start("pen_estimator", "-p", "gravity:=10")
    by_hand.start("pen_sensors", "-p", "delay_seed:=1.0")
    for executable in ("pen_estimator", "pen_sensors"):
        assert _until_ready_or_exit(by_hand, executable, timeout=120.0) is None, by_hand.log(executable)
