"""Time that is known (issue 9): latency channels with jitter, stamps that say what a sample
stands for, command ages, and the same draws wherever the core runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pen_common.core.latency import LatencyLine, Playout
from pen_common.core.params import ConfigError, load_config
from pen_common.core.records import Command
from pen_common.core.sections import Latency
from pen_hand.core.inprocess import run

CFG = load_config()


def line(samples=0, jitter="none", jmax=0, hist=(1.0,), seed=1, initial=None):
    return LatencyLine(Latency(samples, jitter, jmax, tuple(hist), seed), initial=initial)


def test_fixed_delay_delivers_the_item_sent_d_ticks_ago_first_item_primed():
    ch = line(samples=3)
    got = [ch.send(k)[0] for k in range(10)]
    assert got == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]
    assert ch.held == 3 and ch.overtaken == 0


def test_motor_channel_starts_from_its_initial_item():
    ch = line(samples=2, initial="zero")
    assert [ch.send(k)[0] for k in range(5)] == ["zero", "zero", 0, 1, 2]


def test_no_delay_is_the_identity():
    ch = line()
    assert [ch.send(k) for k in range(4)] == [(k, True) for k in range(4)]


@pytest.mark.parametrize("playout", ["newest", "adaptive"])
@pytest.mark.parametrize("initial", [None, "zero"])
def test_the_no_delay_shortcut_delivers_what_the_general_path_does(playout, initial):
    # the shortcut skips the playout's bookkeeping (issue 10's plant speed); it must not change
    # what is delivered, when, or the counters
    spec = Latency(0, "none", 0, (1.0,), 1)
    fast = LatencyLine(spec, initial=initial, playout=playout, window=5, quantile=0.9)
    general = LatencyLine(spec, initial=initial, playout=playout, window=5, quantile=0.9)
    general.immediate = False
    assert fast.immediate
    for k in range(30):
        assert fast.send(k) == general.send(k)
    assert (fast.held, fast.overtaken) == (general.held, general.overtaken) == (0, 0)
    # a playout floor or a delay takes the general path
    assert not LatencyLine(spec, playout="adaptive", minimum=3).immediate
    assert not line(samples=1).immediate


def test_uniform_jitter_is_in_order_newest_wins_and_seeded():
    a = [line(samples=2, jitter="uniform", jmax=3, seed=7).send(k)[0] for k in range(1)]
    ch = line(samples=2, jitter="uniform", jmax=3, seed=7)
    got = [ch.send(k)[0] for k in range(400)]
    ages = [k - g for k, g in enumerate(got)]
    assert all(b >= a for a, b in zip(got, got[1:]))  # never goes back in time
    assert min(ages[10:]) >= 2 and max(ages) <= 2 + 3  # fixed part .. fixed + jitter
    assert len(set(ages[10:])) > 2  # it does jitter
    again = line(samples=2, jitter="uniform", jmax=3, seed=7)
    assert [again.send(k)[0] for k in range(400)] == got  # the seed decides everything
    other = line(samples=2, jitter="uniform", jmax=3, seed=8)
    assert [other.send(k)[0] for k in range(400)] != got
    assert ch.held > 0 and a == [0]


def test_histogram_jitter_draws_extra_delays_with_the_given_weights():
    ch = line(samples=1, jitter="histogram", hist=(0.0, 1.0))  # always exactly 1 extra: fixed 2
    assert [ch.send(k)[0] for k in range(6)] == [0, 0, 0, 1, 2, 3]
    assert line(jitter="histogram", hist=(1.0, 0.0, 3.0)).max_delay == 2


def test_bad_jitter_settings_are_refused_before_anything_runs():
    with pytest.raises(ConfigError, match="delay_jitter"):
        load_config(overrides={"pen_sensors.delay_jitter": "gaussian"})
    with pytest.raises(ConfigError, match="command_delay_histogram"):
        load_config(overrides={"pen_sim.hand.command_delay_histogram": [0.0, 0.0]})
    with pytest.raises(ConfigError, match="command_delay_histogram"):
        load_config(overrides={"pen_sim.hand.command_delay_histogram": [1.0, -1.0]})


def test_perception_is_stamped_when_sensed_and_commands_with_their_tick():
    d = 3
    tr = run(CFG.with_overrides({"pen_sensors.delay_samples": d}), duration=0.3, record_rate_hz=None)
    t_ns = tr.truth["t_ns"]
    assert np.array_equal(tr.perception["t_ns"][d:], t_ns[:-d])  # the time each stands for
    assert np.array_equal(tr.estimate["t_ns"], tr.perception["t_ns"])
    assert np.array_equal(tr.command["t_ns"], t_ns)  # the tick each answers


def test_command_ages_are_measured_by_the_hand():
    d = 4
    s = run(CFG.with_overrides({"pen_sim.hand.command_delay_samples": d}), duration=0.5, record_rate_hz=None).summary()
    period_ms = CFG.world.timing.sensor_period * 1e3
    # after the first d periods (the zero command, stamped 0), every applied command is d periods old
    assert s["command_age_ms_p50"] == pytest.approx(d * period_ms)
    assert s["command_age_ms_max"] == pytest.approx(d * period_ms)
    assert s["commands_held"] == d
    s0 = run(CFG, duration=0.5, record_rate_hz=None).summary()
    assert (s0["command_age_ms_max"], s0["commands_held"]) == (0.0, 0)


def test_jittered_run_is_reproducible_and_differs_from_the_fixed_one():
    over = {
        "pen_sensors.delay_samples": 1,
        "pen_sensors.delay_jitter": "uniform",
        "pen_sensors.delay_jitter_max_samples": 2,
        "pen_sim.hand.command_delay_samples": 1,
        "pen_sim.hand.command_delay_jitter": "uniform",
        "pen_sim.hand.command_delay_jitter_max_samples": 2,
    }
    cfg = CFG.with_overrides(over)
    a = run(cfg, duration=0.5, record_rate_hz=None)
    b = run(cfg, duration=0.5, record_rate_hz=None)
    assert np.array_equal(a.truth["pen_angle"], b.truth["pen_angle"])
    fixed = run(
        CFG.with_overrides({k: v for k, v in over.items() if k.endswith("samples") and "max" not in k}),
        duration=0.5,
        record_rate_hz=None,
    )
    assert not np.array_equal(a.truth["pen_angle"], fixed.truth["pen_angle"])
    ages = a.summary()
    assert 10.0 <= ages["command_age_ms_p50"] <= 30.0 and ages["command_age_ms_max"] <= 30.0 + 1e-9


def test_estimator_holds_its_belief_on_a_repeated_sample():
    from pen_estimator_node.core.estimator import PoseEstimator
    from pen_sim_node.core.plant import Plant
    from pen_sim_node.core.sensors import SensorLayer

    plant, sensors, est = Plant(CFG), SensorLayer(CFG), PoseEstimator(CFG)
    p = sensors.sample(plant.truth())
    e1 = est.update(p)
    plant.step_sample(Command(0.0, -0.07, -0.07))
    p2 = sensors.sample(plant.truth())
    e2 = est.update(p2)
    assert est.update(p2) is e2 and est.stale == 1  # the same sample: no new information
    assert est.update(p) is e2 and est.stale == 2  # an older one: held too
    assert e1.t_ns < e2.t_ns and math.isfinite(e2.angle)


def test_a_stamped_command_round_trips_and_bad_ones_are_refused():
    from sensor_msgs.msg import JointState

    from pen_common.ros.command_msgs import CommandMessages, command_from_stamped

    unstamped, stamped = CommandMessages().fill(Command(1e-3, -0.1, -0.2, 1_230_000_000))
    assert list(unstamped.data) == [1e-3, -0.1, -0.2]
    assert command_from_stamped(stamped) == Command(1e-3, -0.1, -0.2, 1_230_000_000)
    for name, effort, why in (
        (["wrist_joint"], [0.0], "joints"),
        ([], [0.0, 0.0], "3 efforts"),
        ([], [0.0, float("nan"), 0.0], "non-finite"),
    ):
        bad = JointState(name=name, effort=effort)
        with pytest.raises(ValueError, match=why):
            command_from_stamped(bad)


def test_of_two_commands_for_one_tick_the_later_arrival_is_applied():
    # the real-time controller may send two for one tick: its control clock's, then its answer to a
    # sample that came late (fresher data); the hand applies the later one and counts the other
    for mode in ("newest", "adaptive"):
        p = Playout(mode, window=10)
        p.offer("bridged", 5, 5)
        p.offer("answer", 5, 5)
        assert p.take(5) == ("answer", True)
        assert p.overtaken == 1
