"""The closed loop in-process (issue 3): the default oscillation keeps the pen,
the finger centre-point sag, loss ends a run, the trajectory file, the timing
architecture, and bad input refused before anything runs."""

import argparse
import json

import numpy as np
import pytest

from pen_common.core.params import ConfigError, load_config
from pen_hand.cli import run as cmd_run
from pen_hand.core.inprocess import run
from pen_hand.core.trajectory import FINE_FIELDS, Trajectory

CFG = load_config()


@pytest.fixture(scope="module")
def default_run():
    return run(CFG)  # A = 0.7 rad, ω = 19 rad/s, 5 s


def test_default_oscillation_keeps_the_pen_and_wiggles_it(default_run):
    s = default_run.summary()
    assert not s["pen_lost"] and s["fault"] is None
    assert s["duration_sim_s"] == pytest.approx(5.0)
    # near resonance the pen swings further than the wrist that drives it (§6.2)
    assert s["q_max"] > 1.2 * s["theta_max"] > 0.2  # measured 0.678 and 0.512 rad
    # the pen stays between the fingertips: its centre within 5 mm of the wrist axis
    f = default_run.fine
    assert np.hypot(f["pen_x"], f["pen_y"]).max() < 5e-3
    assert s["estimator_rms_q_err"] < 5e-4 and s["detected_fraction"] == 1.0


def test_trajectory_holds_every_series_and_round_trips_through_npz(default_run, tmp_path):
    tr = default_run
    n = len(tr.t)
    # duration x rate samples, t = 0 .. 4.99 s; the last command drives the plant to 5 s
    assert n == 500 and np.all(np.diff(tr.t) > 0) and tr.t[-1] == pytest.approx(4.99, abs=1e-12)
    assert tr.summary()["duration_sim_s"] == pytest.approx(5.0, abs=1e-12)
    for group in (tr.truth, tr.perception, tr.estimate, tr.command, tr.reference):
        assert all(len(v) == n for v in group.values())
    assert set(tr.fine) == set(FINE_FIELDS) and len(tr.fine["t"]) == 5000  # 1 kHz rows
    # the recorded reference is q_r = A sin(ωt) and the torque eq 5.10 of the held estimate
    A, w = CFG.get("reference.amplitude"), CFG.get("reference.frequency")
    assert np.allclose(tr.reference["q_r"], A * np.sin(w * tr.t), atol=1e-12)
    kt, dt = CFG.get("manipulation.stiffness"), CFG.get("manipulation.damping")
    torque = kt * (tr.reference["q_r"] - tr.estimate["angle"]) + dt * (tr.reference["q_r_rate"] - tr.estimate["rate"])
    assert np.allclose(tr.command["wrist_torque"], torque, rtol=1e-12, atol=1e-15)
    # the plant applied command k during sample k -> k+1
    assert np.allclose(tr.truth["wrist_torque"][1:], tr.command["wrist_torque"][:-1], rtol=0, atol=0)
    path = tr.save(tmp_path / "t.npz")
    back = Trajectory.load(path)
    assert back.summary() == tr.summary()
    for g in ("truth", "perception", "estimate", "command", "reference", "fine"):
        for k, v in getattr(tr, g).items():
            np.testing.assert_array_equal(getattr(back, g)[k], v)
            assert getattr(back, g)[k].dtype == v.dtype
    assert load_config().with_overrides({}).sections == CFG.sections
    assert "pen_controller" in back.config_yaml  # the config travels with the file


def test_runs_are_deterministic():
    a, b = run(CFG, duration=0.5), run(CFG, duration=0.5)
    np.testing.assert_array_equal(a.truth["pen_angle"], b.truth["pen_angle"])
    np.testing.assert_array_equal(a.command["finger_upper_force"], b.command["finger_upper_force"])


def test_finger_centre_point_sag_under_gravity():
    """§5.1 sizes K_p,f for 0.5 mm of sag under (m_p + 2 m_f) g; both fingers apply
    K_p,f to the centre point (eq 5.1 and its mirror), so it sags by half that:
    (m_p + 2 m_f) g / (2 K_p,f) ≈ 0.25 mm (the grasp forces of eq 5.3 cancel)."""
    cfg = CFG.with_overrides({"reference.amplitude": 0.0})
    tr = run(cfg, duration=1.0)
    centre = 0.5 * (tr.truth["finger_upper"] - tr.truth["finger_lower"])
    m_p, m_f, g = CFG.get("pen.mass"), CFG.get("finger.mass"), CFG.get("gravity")
    kpf = CFG.get("hand.servo.center_stiffness")
    expected = -(m_p + 2 * m_f) * g / (2 * kpf)
    assert centre[-1] == pytest.approx(expected, rel=0.02)  # measured -0.250 mm
    assert abs(centre[-1]) == pytest.approx(0.5 * 5e-4, rel=0.02)  # half the study's 0.5 mm (eq 5.2)
    assert np.ptp(centre[-20:]) < 1e-6  # settled


def test_study_gain_loses_the_pen_and_ends_the_run():
    """[A-KT]: K_T = 10, D_T = 0 read as SI loses the pen; the run stops there and keeps its record."""
    cfg = CFG.with_overrides({"manipulation.stiffness": 10.0, "manipulation.damping": 0.0})
    tr = run(cfg)
    s = tr.summary()
    assert s["pen_lost"] and s["t_lost"] < 0.5 and s["lost_reason"]
    assert tr.t[-1] == pytest.approx(s["t_lost"]) and len(tr.fine["t"]) > 0
    assert s["duration_sim_s"] == pytest.approx(s["t_lost"])


def test_finger_servo_at_100_hz_loses_the_pen_at_1_khz_keeps_it():
    """Timing: eq 5.1 in the controller at 100 Hz with zero-order hold (K_v,f T / m_f ≈ 6)
    loses the pen within 0.1 s; at 1 kHz it holds (docs/model.md, "Timing")."""
    over = {
        "pen_sim.hand.servo.center_stiffness": 0.0,
        "pen_sim.hand.servo.center_damping": 0.0,
        "pen_sim.hand.servo.finger_damping": 0.0,
        "pen_controller.finger_servo.enabled": True,
    }
    slow = run(CFG.with_overrides(over)).summary()
    assert slow["pen_lost"] and slow["t_lost"] <= 0.1
    fast = run(
        CFG.with_overrides({**over, "timing.sensor_period": 1e-3, "timing.control_period": 1e-3}), duration=1.0
    ).summary()
    assert not fast["pen_lost"]


# ------------------------------------------------------------------ bad input
def _cli(argv):
    parser = argparse.ArgumentParser(prog="pen-hand")
    sub = parser.add_subparsers(dest="command")
    cmd_run.register(sub)
    return parser.parse_args(argv)


@pytest.mark.parametrize(
    "setting, name",
    [
        ("timing.sensor_period=0.0100001", "timing.sensor_period"),  # not a whole number of physics steps
        ("timing.sensor_period=1e-5", "timing.sensor_period"),  # above the physics rate
        ("timing.control_period=0.015", "timing.control_period"),  # not a whole number of sensor periods
        ("pen_sensors.delay_samples=-1", "pen_sensors.delay_samples"),
        ("reference.amplitude=nan", "pen_controller.reference.amplitude"),
        ("reference.frequency=.inf", "pen_controller.reference.frequency"),
        ("reference.frequency=inf", "pen_controller.reference.frequency"),
        ("no_such.key=1", "no_such.key"),
    ],
)
def test_bad_input_is_refused_before_anything_runs(setting, name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = _cli(["run", "--in-process", "--set", setting])
    with pytest.raises(ConfigError, match=f"'{name}'"):
        args.func(args)
    assert not (tmp_path / "runs").exists()  # no run folder: nothing ran


@pytest.mark.parametrize("duration", ["nan", "-1", "0", "inf", "abc"])
def test_bad_duration_is_refused(duration, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = _cli(["run", "--in-process", "--duration", duration])
    with pytest.raises(ConfigError, match="'duration'"):
        args.func(args)
    assert not (tmp_path / "runs").exists()


def test_cli_run_saves_the_trajectory_and_never_overwrites(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = _cli(["run", "--in-process", "--duration", "0.2", "--json"])
    assert args.func(args) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in (
        "q_max",
        "theta_max",
        "pen_lost",
        "t_lost",
        "duration_sim_s",
        "wall_s",
        "realtime_factor",
        "estimator_rms_q_err",
    ):
        assert key in summary
    folder = tmp_path / summary["run_folder"]
    assert (folder / "trajectory.npz").is_file() and (folder / "config.yaml").is_file()
    assert Trajectory.load(folder / "trajectory.npz").summary()["duration_sim_s"] == pytest.approx(0.2)
    assert args.func(args) == 0  # a second run gets its own folder
    assert len(list((tmp_path / "runs").iterdir())) == 2
    out = _cli(["run", "--in-process", "--duration", "0.1", "--out", str(folder)])
    with pytest.raises(ValueError, match="never overwritten"):
        out.func(out)


def test_graph_only_flags_are_refused_in_process(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = _cli(["run", "--in-process", "--realtime"])
    with pytest.raises(ValueError, match="node graph only"):
        args.func(args)
    assert not (tmp_path / "runs").exists()
