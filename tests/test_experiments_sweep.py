"""Frequency sweep: bad input refused before anything runs, resume, folder identity,
and a tiny real sweep through the in-process closed loop (parallel)."""

import json
import math
import time

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments.sweep import SweepError, SweepSpec, omega_grid, parse_omegas, run_sweep

CALLS = []


def fake_point(cfg, spec, omega):
    """A stand-in for the closed loop that records which ω it was asked for."""
    CALLS.append(omega)
    return {
        "omega": omega,
        "q_max": 1.0 / omega,
        "theta_max": 0.5 / omega,
        "pen_lost": omega > 30,
        "t_lost": 1.0 if omega > 30 else None,
        "lost_reason": None,
        "fault": None,
        "period": {"category": "period-1", "label": "period-1", "period": 1},
        "poincare_q": [0.1, 0.1],
        "squareness": 0.8,
        "mean_penetration": 5e-5,
        "omega_r": 16.0,
    }


class Interrupt(Exception):
    pass


def interrupting_point(cfg, spec, omega):
    if omega >= 3.0:
        raise Interrupt("killed")
    return fake_point(cfg, spec, omega)


@pytest.fixture
def cfg():
    return load_config()


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "args,match",
    [
        ((10.0, 5.0, 1.0), "reversed"),
        ((0.0, 5.0, 1.0), "omega_min"),
        ((-1.0, 5.0, 1.0), "omega_min"),
        ((1.0, 5.0, 0.0), "omega_step"),
        ((1.0, 5.0, -1.0), "omega_step"),
        ((1.0, math.nan, 1.0), "omega_max"),
    ],
)
def test_bad_frequency_range(args, match):
    with pytest.raises(SweepError, match=match):
        omega_grid(*args)


def test_grid_includes_both_ends():
    assert omega_grid(1, 60, 1) == tuple(float(w) for w in range(1, 61))
    assert omega_grid(2, 2, 1) == (2.0,)
    assert omega_grid(1, 2, 0.3) == (1.0, 1.3, 1.6, 1.9)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(omegas=()), "empty"),
        (dict(omegas=(1.0,), duration=0.0), "duration"),
        (dict(omegas=(1.0,), duration=-5.0), "duration"),
        (dict(omegas=(1.0,), amplitude=0.0), "amplitude"),
        (dict(omegas=(1.0,), amplitude=-0.7), "amplitude"),
        (dict(omegas=(1.0,), duration=None, settle=1.0, periods=0), "periods"),
        (dict(omegas=(1.0,), settle=1.0, periods=3), "either"),
    ],
)
def test_bad_spec(kw, match):
    with pytest.raises(SweepError, match=match):
        SweepSpec(**kw).validate()


def test_parse_omegas():
    assert parse_omegas("19, 4,58,4") == (4.0, 19.0, 58.0)
    for bad in ("", "a,3", "0", "-4"):
        with pytest.raises(SweepError):
            parse_omegas(bad)


def test_bad_input_refused_before_anything_runs(cfg, tmp_path):
    CALLS.clear()
    with pytest.raises(SweepError, match="duration"):
        run_sweep(SweepSpec(omegas=(1.0, 2.0), duration=-1.0), cfg, tmp_path / "x", jobs=1, point_fn=fake_point)
    with pytest.raises(SweepError, match="jobs"):
        run_sweep(SweepSpec(omegas=(1.0,)), cfg, tmp_path / "x", jobs=0, point_fn=fake_point)
    assert CALLS == []
    assert not (tmp_path / "x").exists()


# --------------------------------------------------------- folder and resume
def test_resume_skips_finished_points(cfg, tmp_path):
    out = tmp_path / "sweep"
    spec = SweepSpec(omegas=(1.0, 2.0, 3.0, 4.0), duration=0.5)
    CALLS.clear()
    with pytest.raises(Interrupt):
        run_sweep(spec, cfg, out, jobs=1, point_fn=interrupting_point, plot=False)
    # the points finished before the interruption are on disk
    kept = sorted(p.name for p in (out / "points").glob("*.json"))
    assert kept == ["omega_0001.0000.json", "omega_0002.0000.json"]
    CALLS.clear()
    res = run_sweep(spec, cfg, out, jobs=1, point_fn=fake_point, plot=False)
    assert CALLS == [3.0, 4.0]
    assert (res.ran, res.skipped) == (2, 2)
    assert [r["omega"] for r in res.rows] == [1.0, 2.0, 3.0, 4.0]
    # a wider range only adds points; a rerun of the same runs nothing
    CALLS.clear()
    res = run_sweep(
        SweepSpec(omegas=(1.0, 2.0, 3.0, 4.0, 31.0), duration=0.5), cfg, out, jobs=1, point_fn=fake_point, plot=False
    )
    assert CALLS == [31.0]
    assert res.lost.tolist() == [False, False, False, False, True]
    CALLS.clear()
    run_sweep(spec, cfg, out, jobs=1, point_fn=fake_point, plot=False)
    assert CALLS == []
    # outputs
    lines = (out / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("omega,q_max,theta_max,pen_lost")
    assert len(lines) == 1 + 4
    data = json.loads((out / "sweep.json").read_text())
    assert [p["omega"] for p in data["points"]] == [1.0, 2.0, 3.0, 4.0]


def test_unreadable_point_is_rerun(cfg, tmp_path):
    out = tmp_path / "sweep"
    spec = SweepSpec(omegas=(1.0, 2.0), duration=0.5)
    run_sweep(spec, cfg, out, jobs=1, point_fn=fake_point, plot=False)
    (out / "points" / "omega_0002.0000.json").write_text("{ truncated")
    CALLS.clear()
    run_sweep(spec, cfg, out, jobs=1, point_fn=fake_point, plot=False)
    assert CALLS == [2.0]


@pytest.mark.parametrize(
    "change,match",
    [
        (dict(amplitude=0.5), "amplitude"),
        (dict(duration=1.0), "duration"),
    ],
)
def test_folder_of_another_experiment_is_refused(cfg, tmp_path, change, match):
    out = tmp_path / "sweep"
    run_sweep(SweepSpec(omegas=(1.0,), duration=0.5), cfg, out, jobs=1, point_fn=fake_point, plot=False)
    CALLS.clear()
    with pytest.raises(SweepError, match=f"different experiment.*{match}"):
        run_sweep(
            SweepSpec(omegas=(2.0,), **{"duration": 0.5, **change}), cfg, out, jobs=1, point_fn=fake_point, plot=False
        )
    assert CALLS == []


def test_folder_of_another_config_is_refused(cfg, tmp_path):
    out = tmp_path / "sweep"
    run_sweep(SweepSpec(omegas=(1.0,), duration=0.5), cfg, out, jobs=1, point_fn=fake_point, plot=False)
    other = cfg.with_overrides({"friction.mu_static": 0.9})
    with pytest.raises(SweepError, match="config_sha256"):
        run_sweep(SweepSpec(omegas=(1.0,), duration=0.5), other, out, jobs=1, point_fn=fake_point, plot=False)
    # the reference frequency is set per point: not part of the identity
    same = cfg.with_overrides({"reference.frequency": 3.0})
    run_sweep(SweepSpec(omegas=(1.0,), duration=0.5), same, out, jobs=1, point_fn=fake_point, plot=False)


def test_non_sweep_folder_is_refused(cfg, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not a sweep folder"):
        run_sweep(SweepSpec(omegas=(1.0,), duration=0.5), cfg, tmp_path, jobs=1, point_fn=fake_point)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_graph_runner_needs_its_point_function(cfg, tmp_path):
    # the core never imports the ROS layer: the graph's point function is passed in
    with pytest.raises(SweepError, match="point_fn"):
        run_sweep(SweepSpec(omegas=(1.0,), duration=0.5, runner="graph"), cfg, tmp_path / "g", jobs=1)
    assert not (tmp_path / "g").exists()


# ---------------------------------------------------------------- real runs
def test_tiny_real_sweep_in_parallel(cfg, tmp_path):
    """Two points of the real closed loop in two worker processes, then resumed."""
    out = tmp_path / "real"
    spec = SweepSpec(omegas=(4.0, 19.0), duration=0.4)
    res = run_sweep(spec, cfg, out, jobs=2, plot=True)
    assert res.ran == 2
    for r in res.rows:
        assert r["runner"] == "inprocess"
        assert r["q_max"] >= 0 and r["theta_max"] >= 0
        assert isinstance(r["pen_lost"], bool)
        # the sweep's q_max is the largest |q| of the run: at least the steady amplitude
        if not r["pen_lost"]:
            assert r["q_max"] >= r["q_amp"] - 1e-12
    assert (out / "frequency_response.png").stat().st_size > 1000
    res2 = run_sweep(spec, cfg, out, jobs=2)
    assert (res2.ran, res2.skipped) == (0, 2)
    assert np.array_equal(res2.column("q_max"), res.column("q_max"))


def test_cli_bad_input_exit_code(tmp_path, capsys):
    from pen_hand.cli import main

    out = tmp_path / "cli"
    assert main(["sweep", "--out", str(out), "--omega-min", "10", "--omega-max", "5"]) == 2
    assert "reversed" in capsys.readouterr().err
    assert main(["sweep", "--out", str(out), "--duration", "0"]) == 2
    assert "duration" in capsys.readouterr().err
    assert main(["sweep", "--out", str(out), "--amplitude", "-1"]) == 2
    assert "amplitude" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("record_rate_hz", [1000.0, 1.0])
def test_a_point_without_its_samples_gives_the_row_a_full_run_gives(cfg, record_rate_hz):
    """simulate_point runs without recording the per-sample groups (its row reads the fine rows
    and the outcome); its row is the one of a run that records everything, number for number,
    also when the run writes no fine row at all (1 Hz over 0.4 s: the row then reads the truth)."""
    from pen_hand.core.inprocess import run
    from pen_lab.core.experiments.sweep_point import point_row, simulate_point
    from pen_lab.core.experiments.sweep_spec import point_config

    spec = SweepSpec(omegas=(19.0,), duration=0.4, record_rate_hz=record_rate_hz)
    row = simulate_point(cfg, spec, 19.0)
    pcfg = point_config(cfg, spec, 19.0)
    full = point_row(run(pcfg, duration=0.4, record_rate_hz=record_rate_hz), spec, 19.0, pcfg, 0.0)
    as_text = lambda r: json.dumps({k: v for k, v in r.items() if k != "wall_s"}, sort_keys=True, default=repr)  # noqa: E731
    assert as_text(row) == as_text(full)


@pytest.mark.parametrize(
    "make, match",
    [
        # found by a review: each failed only after the folder was claimed, or hung building the grid
        (lambda: SweepSpec(omegas=(20.0,), duration=None, settle=1e9, periods=1).validate(), "longest point is 1e"),
        (lambda: SweepSpec(omegas=(1e9,)).validate(), r"ω = 1000000000.0: allowed: > 0 and <= 1000 rad/s"),
        (lambda: omega_grid(1.0, 100.0, 1e-9), "99000000001 points"),
    ],
)
def test_a_sweep_too_long_or_too_fine_is_refused_before_its_folder_is_made(make, match):
    with pytest.raises(SweepError, match=match):
        make()


@pytest.mark.parametrize(
    "given, option",
    [
        ("pen_hand.duration=0.5", "--duration"),
        ("reference.amplitude=0.3", "--amplitude"),
        ("reference.frequency=3", "--omegas"),
    ],
)
def test_a_set_of_what_the_sweep_sets_at_every_point_is_refused_naming_the_option(tmp_path, capsys, given, option):
    """Dropped without a word before: ``--set pen_hand.duration=0.5`` ran 5 s a point (found by a review)."""
    from pen_hand import cli

    out = tmp_path / "s"
    assert cli.main(["sweep", "--out", str(out), "--omegas", "20", "--set", given]) == 2
    err = capsys.readouterr().err
    assert f"--set {given}: the sweep sets" in err and option in err, err
    assert not out.exists()


def test_a_rerun_leaves_no_figure_of_the_run_before(tmp_path):
    """A rerun with --no-plot, or with fewer formats, left the earlier run's frequency_response.* beside the new
    sweep.json (found by a review: a figure of ω = 10-30 next to data of ω = 40, 50)."""
    from pen_lab.core.experiments.sweep_folder import SweepResult, write_outputs

    result = SweepResult(
        SweepSpec(omegas=(10.0,), duration=1.0), [{"omega": 10.0, "q_max": 0.5, "theta_max": 0.7, "pen_lost": False}]
    )
    for name in ("frequency_response.png", "frequency_response.svg"):
        (tmp_path / name).write_bytes(b"old")
    write_outputs(result, tmp_path, plot=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv", "sweep.json"]


def _point_or_interrupt(cfg, spec, w):
    if w == 30.0:
        raise KeyboardInterrupt  # Ctrl-C while this point runs
    return {"omega": w, "q_max": 0.5, "theta_max": 0.7, "pen_lost": False}


def test_ctrl_c_keeps_the_points_finished_with_their_csv_and_json(tmp_path):
    """Ctrl-C left no sweep.csv or sweep.json (and a pool threw away the points it let finish): found by a
    review.  The points finished are kept, with the data files of them, and the message says how to resume."""
    from pen_lab.core.experiments.sweep import SweepInterrupted

    spec = SweepSpec(omegas=(10.0, 20.0, 30.0, 40.0), duration=1.0)
    with pytest.raises(SweepInterrupted, match="2 of 4 points kept") as err:
        run_sweep(spec, load_config(), tmp_path / "s", jobs=1, point_fn=_point_or_interrupt, plot=False)
    assert "resumes" in str(err.value)
    assert sorted(p.name for p in (tmp_path / "s" / "points").iterdir()) == [
        "omega_0010.0000.json",
        "omega_0020.0000.json",
    ]
    assert [r["omega"] for r in json.loads((tmp_path / "s" / "sweep.json").read_text())["points"]] == [10.0, 20.0]


def _sleep(s):
    time.sleep(s)
    return s


def test_ctrl_c_ends_a_pool_at_once_not_after_its_running_tasks():
    from pen_lab.core.executor import ProcessExecutor

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with ProcessExecutor(2) as ex:
            for _ in ex.imap_unordered(_sleep, [(0.05,), (30.0,), (30.0,)]):
                raise KeyboardInterrupt
    assert time.monotonic() - t0 < 10.0  # the two 30 s tasks were ended, not waited for


def test_a_record_rate_below_the_sample_rate_is_refused(tmp_path):
    """q_max is read from the recorded rows: at 50 Hz it fell from 0.36 to 0.28 rad without a word (a review)."""
    spec = SweepSpec(omegas=(20.0,), duration=0.1, record_rate_hz=50.0)
    with pytest.raises(SweepError, match=r"record_rate = 50.0 Hz: fewer rows than the 100 Hz samples"):
        run_sweep(spec, load_config(), tmp_path / "s", jobs=1)
    assert not (tmp_path / "s").exists()
