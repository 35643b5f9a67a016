"""Numerically impossible settings are refused (issue 11, item 6): the physics step against the
integrator's stability bound (pen_common.core.stability, docs/model.md "Integrator stability"), and a
lost pen that ran away numerically says so."""

from __future__ import annotations

import math

import pytest

from pen_common.core.params import ConfigError, load_config
from pen_common.core.stability import mode_limit, step_bound
from pen_hand import cli


def _bound(cfg):
    return step_bound(cfg.world, cfg.sim)


def _euler_grows(k: float, c: float, m: float, dt: float, steps: int = 20000) -> bool:
    """Semi-implicit Euler of m x'' + c x' + k x = 0 from x = 1, v = 1: does it blow up?"""
    x, v = 1.0, 1.0
    for _ in range(steps):
        v += dt * (-k * x - c * v) / m
        x += dt * v
        if abs(x) > 1e6:
            return True
    return False


@pytest.mark.parametrize(
    "k, c, m", [(2683.0, 0.0, 3.5e-3), (0.0, 25.0, 3.5e-3), (2163.0, 13.2, 3.5e-3), (729, 20.4, 0.0163)]
)
def test_the_bound_is_where_semi_implicit_euler_turns_unstable(k, c, m):
    dt = mode_limit(k, c, m)
    assert not _euler_grows(k, c, m, 0.98 * dt)
    assert _euler_grows(k, c, m, 1.02 * dt)


def test_the_undamped_and_the_pure_damper_limits_are_the_textbook_ones():
    assert mode_limit(4.0, 0.0, 1.0) == pytest.approx(1.0)  # 2/ω
    assert mode_limit(0.0, 4.0, 1.0) == pytest.approx(0.5)  # 2m/c
    assert mode_limit(0.0, 0.0, 1.0) == math.inf


def test_the_default_step_is_well_inside_the_bound():
    cfg = load_config()
    bound, mode = _bound(cfg)
    assert mode == "contact" and 1e-4 < bound < 1e-3  # 1.94e-4 s at the default ε = 0.2
    assert cfg.get("timing.physics_step") * 5 < bound
    assert _bound(load_config(overrides={"contact.restitution": 0.05}))[0] > 2.5e-5  # the calibration's box


@pytest.mark.parametrize(
    "overrides, mode",
    [
        (["timing.physics_step=1e-3"], "contact mode"),
        (["pen.mass=1e-9"], "adhesion spring mode"),
        (["contact.approach_speed_floor=1e-5"], "contact mode"),
    ],
)
def test_an_impossible_step_is_refused_with_the_bound(overrides, mode, capsys):
    with pytest.raises(ConfigError, match=rf"'timing.physics_step' = .*stability bound .* s .*{mode}"):
        load_config(overrides=overrides)
    sets = [a for o in overrides for a in ("--set", o)]
    for argv in (["run", "--in-process", *sets], ["run", *sets], ["drop", *sets]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "stability bound" in err, err


def test_a_step_just_inside_the_bound_keeps_the_default_grasp():
    """The measurement behind the bound: the largest step within it that divides the sensor period
    (1.5625e-4 s against 1.94e-4 s at the default) still keeps the oscillating pen."""
    from pen_hand.core import inprocess

    cfg = load_config()
    bound, _ = _bound(cfg)
    period_ns = round(cfg.get("timing.sensor_period") * 1e9)
    n = math.ceil(period_ns / (bound * 1e9))
    while period_ns % n:  # a whole number of nanoseconds that divides the period (1.5625e-4 s at the default)
        n += 1
    step = period_ns // n * 1e-9
    s = inprocess.run(cfg.with_overrides({"timing.physics_step": step}), duration=1.0, record_rate_hz=None).summary()
    assert not s["pen_lost"] and s["fault"] is None


def test_a_numerical_runaway_is_named_as_such(monkeypatch):
    import pen_common.core.params as params
    from pen_hand.core import inprocess

    monkeypatch.setattr(params, "step_bound", lambda *a: (math.inf, "none"))  # as if the check were not there
    s = inprocess.run(load_config(overrides={"pen.mass": 1e-9}), duration=0.2, record_rate_hz=None).summary()
    assert s["pen_lost"] and "ran away numerically" in s["lost_reason"], s["lost_reason"]
    physical = inprocess.run(
        load_config(overrides={"manipulation.stiffness": 10.0, "manipulation.damping": 0.0}),
        duration=1.0,
        record_rate_hz=None,
    ).summary()
    assert physical["pen_lost"] and "numerically" not in physical["lost_reason"]
