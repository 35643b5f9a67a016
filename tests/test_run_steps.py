"""The node-graph run's steps and its summary, each alone and without a ROS graph: the options,
the step times, the signals caught, the latency figures, the summary and its failure records."""

from __future__ import annotations

import json
import math
import os
import signal
import sys

import pytest

from pen_hand.ros import processes, run_latency, run_summary
from pen_hand.ros.run_failure import RunFailure, failure_record


# ---------------------------------------------------------------- summary
def _write_notes(folder, node: str, rows: dict) -> None:
    (folder / "logs").mkdir(parents=True, exist_ok=True)
    (folder / "logs" / f"{node}.timing.json").write_text(json.dumps({"node": node, "rows": sorted(rows.items())}))


def test_tick_latency_pairs_each_sample_with_the_command_stamped_for_it_and_is_never_negative(tmp_path):
    ms = 1_000_000
    # samples 0, 10, 20 ms sent at 100, 110, 120 ms; the controller answers 0 and 20 (not 10), and its
    # control clock bridged a command stamped 30 ms before the late answer of sample 20 (also stamped 30)
    _write_notes(
        tmp_path,
        "pen_sim",
        {
            0: {"out": 100 * ms},
            10 * ms: {"out": 110 * ms, "command_in": 103 * ms},
            20 * ms: {"out": 120 * ms},
            30 * ms: {"out": 130 * ms, "command_in": 119 * ms},
        },
    )
    _write_notes(tmp_path, "pen_controller", {0: {"command_stamp": 10 * ms}, 20 * ms: {"command_stamp": 30 * ms}})
    assert run_latency.tick_latencies_ms(tmp_path) == [3.0, 0.0]
    assert run_latency.tick_latencies_ms(tmp_path / "none") == []
    p50, p99 = run_latency.percentiles([1.0, 2.0, 3.0])
    assert p50 == 2.0 and 2.9 < p99 < 3.0
    assert all(math.isnan(v) for v in run_latency.percentiles([]))


SUMMARY = {
    "mode": "lockstep",
    "duration_sim_s": 2.0,
    "samples": 200,
    "wall_s": 0.9,
    "realtime_factor": 2.22,
    "startup_s": None,
    "q_max": 1.1761,
    "theta_max": 0.9164,
    "tick_latency_ms_p50": 3.0,
    "tick_latency_ms_p99": 10.5,
    "commands_held": 0,
    "fault": None,
    "pen_lost": False,
    "run_folder": "/runs/x",
}


def test_format_summary():
    text = run_summary.format_summary(SUMMARY)
    assert text.splitlines()[0] == (
        "node graph (lockstep): 2.000 s simulated, 200 samples, 0.900 s wall (2.22x real time), start-up 0.00 s"
    )
    assert "q_max     = 1.1761 rad" in text and "p99 10.50 ms" in text
    assert "held" not in text and "LOST" not in text and "fault" not in text
    assert text.splitlines()[-1] == "  saved: /runs/x/bag, trajectory.npz, summary.json, config.yaml"
    lost = run_summary.format_summary(
        {**SUMMARY, "pen_lost": True, "t_lost": 0.13, "lost_reason": "apart", "commands_held": 3, "fault": "NaN state"}
    )
    assert "pen LOST at t = 0.130 s: apart" in lost and "commands held (late): 3" in lost
    assert "plant fault: NaN state" in lost


def test_failure_records_and_the_minimal_summary(tmp_path):
    assert failure_record(None) is None
    assert failure_record(RunFailure("pen_sim", "x")) == {"node": "pen_sim", "reason": "x", "kind": "died"}
    assert failure_record(RunFailure(None, "y"))["kind"] == "run"
    m = run_summary.minimal_summary(
        RuntimeError("boom"),
        folder=tmp_path,
        env={"ROS_DOMAIN_ID": "5"},
        timing={"startup_s": 1.5},
        failure=RunFailure("pen_sim", "x", hung=True),
        interrupted=None,
        exit_codes={"pen_sim": -9},
    )
    assert m == {
        "failure": {"node": "pen_sim", "reason": "x"},
        "interrupted": None,
        "summary_error": "RuntimeError: boom",
        "exit_codes": {"pen_sim": -9},
        "startup_s": 1.5,
        "ros_domain_id": 5,
        "run_folder": str(tmp_path),
    }
    run_summary.write_summary(tmp_path, m)
    assert (tmp_path / "summary.json").read_text().endswith("}\n")


def test_hang_timeout_comes_from_the_environment_and_is_checked(monkeypatch):
    import pytest

    from pen_hand.ros.watchdog import HANG_TIMEOUT_S, hang_timeout_s

    monkeypatch.delenv("PEN_HAND_HANG_TIMEOUT", raising=False)
    assert hang_timeout_s() == HANG_TIMEOUT_S
    monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", "12.5")
    assert hang_timeout_s() == 12.5
    for bad in ("0", "-1", "nan", "soon"):
        monkeypatch.setenv("PEN_HAND_HANG_TIMEOUT", bad)
        with pytest.raises(ValueError, match="PEN_HAND_HANG_TIMEOUT"):
            hang_timeout_s()


def test_the_controller_s_notes_are_summarised_in_ms(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    rows = [
        [k * 10_000_000, {"command_stamp": k * 10_000_000, "motor_latency_ns": lat}]
        for k, lat in enumerate([50_000_000, 30_000_000, 30_000_000, 40_000_000])
    ]
    (logs / "pen_controller.timing.json").write_text(json.dumps({"node": "pen_controller", "rows": rows}))
    notes = run_latency.controller_notes_ms(tmp_path)
    assert notes == {"motor_latency": {"p50": 35.0, "min": 30.0, "max": 50.0, "last": 40.0, "n": 4}}
    # a controller that notes nothing, or a node that wrote no file: nothing, no error
    assert run_latency.controller_notes_ms(tmp_path / "nowhere") == {}


def test_a_node_s_scheduling_policy_is_read_back_as_granted():
    import subprocess

    assert processes.scheduling_policy(os.getpid()) == "other"
    probe = "import os; print(os.sched_getscheduler(0) == os.SCHED_FIFO)"
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read(); " + probe],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        preexec_fn=processes.realtime_priority_setter(10),
    )
    seen = processes.scheduling_policy(child.pid)  # what the parent reports in summary.json
    out, _ = child.communicate("", timeout=60)
    # granted (CAP_SYS_NICE, as root here) or refused (an ordinary user): the report says which
    assert seen in ("fifo", "other")
    assert (seen == "fifo") == (out.strip() == "True")


# ------------------------------------------------------------------ the run's steps
def test_run_options_are_frozen_keyword_only_and_resolved_before_anything_starts():
    import dataclasses

    from pen_common.core.params import ConfigError, load_config
    from pen_hand.ros.run_options import RunOptions

    with pytest.raises(TypeError):
        RunOptions(5.0)  # type: ignore[misc]  # a positional choice is refused
    opts, cfg = RunOptions(duration=2.0, keep_alive=True, rt_priority=5).resolved(load_config())
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.realtime = False  # type: ignore[misc]
    assert opts.realtime and opts.stop_after == 0.0 and opts.priority == 5
    assert cfg.get("pen_hand.duration") == 2.0
    lockstep, _ = RunOptions(rt_priority=5, progress=True).resolved(load_config())
    assert lockstep.priority == 0 and lockstep.stop_after == load_config().get("pen_hand.duration")
    assert lockstep.progress_bar
    with pytest.raises(ConfigError, match="--network 'moon'"):
        RunOptions(network="moon").resolved(load_config())
    with pytest.raises(ConfigError, match="duration"):
        RunOptions(duration=-1.0).resolved(load_config())


def test_step_durations_cover_the_steps_both_of_whose_marks_were_noted():
    from pen_hand.ros.run_finish import RUN_STEPS, step_durations

    marks = {"entered": 10.0, "prepared": 10.5, "spawned": 11.0, "stopped": 20.0}
    assert step_durations(marks) == {"prepare": 0.5, "process_start": 0.5}
    ends = [b for _, _, b in RUN_STEPS]
    assert [a for _, a, _ in RUN_STEPS][1:] == ends[:-1]  # each step starts where the last ended


def test_interrupts_name_the_signal_and_give_the_handlers_back():
    from pen_hand.ros.run_setup import Interrupts

    before = signal.getsignal(signal.SIGTERM)
    with Interrupts() as caught:
        assert caught.signal is None
        os.kill(os.getpid(), signal.SIGTERM)  # delivered to this thread before kill returns; handled next bytecode
        assert caught.signal == "SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is before


def test_the_command_s_interrupts_leave_the_signals_ignored_once_the_exit_code_is_decided():
    """A Ctrl-C between the run's end and the process's exit must not raise KeyboardInterrupt (it would end the
    ``pen-hand`` command by SIGINT and lose the first cause): ``ignore_after`` leaves every signal ignored."""
    from pen_hand.ros.run_setup import Interrupts

    before = {s: signal.getsignal(s) for s in Interrupts.SIGNALS}
    try:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        with Interrupts(ignore_after=True) as caught:
            os.kill(os.getpid(), signal.SIGINT)
            assert caught.signal == "SIGINT"
        assert all(signal.getsignal(s) == signal.SIG_IGN for s in Interrupts.SIGNALS)
        os.kill(os.getpid(), signal.SIGINT)  # ignored: no KeyboardInterrupt, no handler to name it
        assert caught.signal == "SIGINT"
    finally:
        for s, h in before.items():
            signal.signal(s, h)


def test_a_run_that_never_stepped_prints_no_nan():
    nan = float("nan")
    never = {**SUMMARY, "samples": 0, "wall_s": nan, "realtime_factor": nan, "q_max": nan, "theta_max": nan}
    never |= {"tick_latency_ms_p50": nan, "tick_latency_ms_p99": nan, "duration_sim_s": 0.0}
    text = run_summary.format_summary(never)
    assert "nan" not in text.lower(), text
    assert "no wall time measured" in text and "no sample recorded" in text
