"""The timing table's runs (pen_lab.core.experiments.timing_rows): on worker processes they are the
same runs as in this process, given back in the order asked for."""

from __future__ import annotations

from pen_common.core.params import load_config
from pen_lab.core.executor import executor
from pen_lab.core.experiments.timing_rows import MARGIN_FACTORS, RATES, margin_overrides, run_summaries, variants


def test_the_rows_cover_both_servo_placements_at_every_rate_and_the_margin_every_factor_at_both_rates():
    cfg = load_config()
    rows = list(variants(cfg.get("timing.physics_step")))
    assert [(servo, label) for servo, label, _, _ in rows] == [(s, r) for s in ("hand", "controller") for r in RATES]
    assert rows[0][2] == cfg.get("timing.physics_step")  # the physics rate's period is the step's
    for servo, _, period, over in rows:
        assert over["timing.sensor_period"] == over["timing.control_period"] == period
        assert over.get("pen_controller.finger_servo.enabled", False) == (servo == "controller")
    cells = list(margin_overrides(2.0))
    assert [(m, p) for m, p, _ in cells] == [(m, p) for m in MARGIN_FACTORS for p in (1e-2, 1e-3)]
    assert all(over["pen_controller.grasp.gain"] == 2.0 * m for m, _, over in cells)


def test_runs_on_two_workers_are_the_runs_of_this_process_in_the_order_asked(monkeypatch):
    from pen_lab.core.experiments import timing_rows

    made = []

    def spy(*args, **kwargs):
        ex = executor(*args, **kwargs)
        made.append(type(ex).__name__)
        return ex

    monkeypatch.setattr(timing_rows, "executor", spy)
    base = load_config()
    # a held grasp, a lost one (the controller's servo at 100 Hz loses the pen at once) and a short 1 kHz run
    configs = [base.with_overrides(over) for *_, over in variants(base.get("timing.physics_step"), ("1 kHz", "100 Hz"))]
    here = list(run_summaries(configs, 0.3, jobs=1))
    there = list(run_summaries(configs, 0.3, jobs=2))
    assert made == ["SerialExecutor", "ProcessExecutor"]  # jobs=2 ran on worker processes
    assert [i for i, _ in here] == [i for i, _ in there] == list(range(len(configs)))
    for (_, a), (_, b) in zip(here, there, strict=True):
        a, b = dict(a), dict(b)
        a.pop("wall_s"), b.pop("wall_s"), a.pop("realtime_factor"), b.pop("realtime_factor")
        assert a == b
    assert {s["pen_lost"] for _, s in here} == {True, False}
