"""Period classifier and Poincaré section (pen_lab.core.experiments.period) on signals of known period."""

import math

import numpy as np
import pytest

from pen_lab.core.experiments.period import classify_period, classify_signal, poincare_section, poincare_times

OMEGA = 20.0
T = 2 * math.pi / OMEGA


def logistic(r, n=200, x0=0.3, skip=500):
    x = x0
    for _ in range(skip):
        x = r * x * (1 - x)
    out = []
    for _ in range(n):
        x = r * x * (1 - x)
        out.append(x)
    return np.array(out)


def signal(kind, t):
    w = OMEGA
    if kind == 1:
        return 0.5 * np.sin(w * t) + 0.2 * np.sin(2 * w * t + 0.3)  # harmonics keep period 1
    if kind == 2:
        return 0.5 * np.sin(w * t) + 0.3 * np.sin(0.5 * w * t + 0.4)  # subharmonic: period doubling
    if kind == 3:
        return 0.5 * np.sin(w * t) + 0.3 * np.cos(w * t / 3.0)
    if kind == "quasi":
        return 0.5 * np.sin(w * t) + 0.3 * np.sin(math.sqrt(2) * w * t)  # incommensurate
    raise ValueError(kind)


@pytest.mark.parametrize("kind,period", [(1, 1), (2, 2), (3, 3)])
def test_continuous_signals_of_known_period(kind, period):
    t = np.arange(0.0, 40 * T, T / 200)
    res, times, samples = classify_signal(t, signal(kind, t), OMEGA, t_start=5 * T)
    assert res.period == period
    assert res.category == {1: "period-1", 2: "period-2", 3: "higher"}[period]
    assert res.label == f"period-{period}"
    # one sample per forcing period, all inside the window
    assert np.allclose(np.diff(times), T)
    assert times[0] >= 5 * T - 1e-9


def test_quasi_periodic_is_aperiodic():
    t = np.arange(0.0, 60 * T, T / 200)
    res, _, _ = classify_signal(t, signal("quasi", t), OMEGA, t_start=5 * T)
    assert res.category == "aperiodic"
    assert res.period is None
    assert min(res.mismatch) > 0.05


@pytest.mark.parametrize(
    "r,category,period",
    [(2.8, "period-1", 1), (3.2, "period-2", 2), (3.5, "higher", 4), (3.83, "higher", 3), (3.9, "aperiodic", None)],
)
def test_logistic_map(r, category, period):
    # the logistic map's own iterates are a Poincaré sequence of known period
    res = classify_period(logistic(r), tol=0.01, max_period=8)
    assert res.category == category
    assert res.period == period


def test_period_two_is_not_called_four():
    x = np.tile([0.1, 0.9], 20)
    assert classify_period(x).period == 2


def test_lost_and_undetermined():
    assert classify_period(np.zeros(50), lost=True).category == "lost"
    # too few returns to tell
    assert classify_period(np.array([0.1, 0.2, 0.1])).category == "undetermined"
    # too few samples to rule out every period up to max_period: not "aperiodic"
    rng = np.random.default_rng(0)
    assert classify_period(rng.random(6), max_period=8).category == "undetermined"


def test_small_jitter_is_tolerated_but_not_large():
    rng = np.random.default_rng(1)
    base = np.tile([0.2, -0.4], 20)
    assert classify_period(base + 0.01 * rng.standard_normal(40), scale=1.0, tol=0.05).period == 2
    assert classify_period(base + 0.2 * rng.standard_normal(40), scale=1.0, tol=0.05).category == "aperiodic"


def test_poincare_times_and_interpolation():
    ts = poincare_times(OMEGA, 1.0, 3.0)
    assert ts[0] >= 1.0 and ts[-1] <= 3.0
    assert np.allclose(ts / T, np.round(ts / T))
    t = np.linspace(0, 3, 30001)
    _, s = poincare_section(t, np.sin(OMEGA * t), OMEGA, 1.0)
    assert np.max(np.abs(s)) < 1e-3  # sin(ω t_n) = 0 at t_n = 2πn/ω
    with pytest.raises(ValueError, match="omega"):
        poincare_times(0.0, 0.0, 1.0)


# ---- period doubling seen properly (issue 13): a drift-tolerant test and the ω/2 spectrum


def test_drift_tolerant_test_sees_period_two_on_a_drifting_mean():
    """A period-2 orbit whose mean drifts (as the held pen at 50 rad/s): the plain test calls it
    aperiodic, the drift-tolerant one period 2, and a drifting period-1 stays period 1."""
    t = np.arange(0.0, 17 * T, T / 200)
    drift = 0.1 * t / T  # 0.1 rad per forcing period: returns at lag 2 off by 7 % of the range
    doubled = signal(2, t) + drift
    plain, _, _ = classify_signal(t, doubled, OMEGA, t_start=5 * T)
    tolerant, _, _ = classify_signal(t, doubled, OMEGA, t_start=5 * T, drift=True)
    assert plain.category == "aperiodic"
    assert tolerant.period == 2
    single, _, _ = classify_signal(t, signal(1, t) + drift, OMEGA, t_start=5 * T, drift=True)
    assert single.period == 1
    # drift tolerance is not blindness: chaos stays aperiodic, on a drift or not
    chaos = logistic(3.9, n=60)
    assert classify_period(chaos + 0.01 * np.arange(60), drift=True).category == "aperiodic"
    assert classify_period(logistic(3.2, n=60) + 0.01 * np.arange(60), drift=True).period == 2


def test_subharmonic_ratio_measures_the_half_frequency_amplitude():
    from pen_lab.core.experiments.period import subharmonic_ratio

    t = np.arange(0.0, 30 * T, T / 100)
    # 0.5 at ω and 0.3 at ω/2 (signal kind 2), plus a slow linear drift that must not count
    s = subharmonic_ratio(t, signal(2, t) + 0.01 * t, OMEGA, t_start=5 * T)
    assert s["ratio"] == pytest.approx(0.3 / 0.5, rel=0.02)
    assert s["amp_forcing"] == pytest.approx(0.5, rel=0.02)
    assert s["periods"] % 2 == 0 and s["periods"] >= 24
    assert subharmonic_ratio(t, signal(1, t), OMEGA, t_start=5 * T)["ratio"] < 0.01
    assert math.isnan(subharmonic_ratio(t[:50], signal(1, t[:50]), OMEGA, t_start=0.0)["ratio"])
