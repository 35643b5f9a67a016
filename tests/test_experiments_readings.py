"""The readings of the sweep (experiments/sweep_continuous.py) and of claim (e) (experiments/doubling_band.py)."""

import math

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments.claims import score_claims, total
from pen_lab.core.experiments.doubling_band import doubling_readings, score_doubling_band, strict_total
from pen_lab.core.experiments.sweep_continuous import FrequencySchedule, run_direction


def row(w, period=None, lost=False, ratio=0.0):
    return {
        "omega": w,
        "q_max": 0.3,
        "theta_max": 0.4,
        "pen_lost": lost,
        "period": {"label": f"period-{period}" if period else "aperiodic", "period": period},
        "period_drift": None,
        "subharmonic_ratio": ratio,
    }


def test_claim_e_is_scored_at_58_and_over_45_58_and_the_stricter_is_counted():
    # period 2 at 58 only: the point reproduces, the band does not
    rows = [row(w) for w in (44.0, 46.0, 50.0, 52.0, 55.0)] + [row(58.0, period=2)]
    assert score_claims(rows)["e"].score == 1.0
    band = score_doubling_band(rows, "test window")
    assert band.score == pytest.approx(1 / 5) and "test window" in band.detail and "1 of 5" in band.detail
    r = doubling_readings(rows, "test window")
    assert r["counted"] == "band" and r["counted_score"] == pytest.approx(0.2)
    assert "window: test window" in r["point"]["detail"]
    assert strict_total(3.0, r) == pytest.approx(2.2)
    # doubling over the whole band: both readings agree, the point is counted
    rows = [row(w, period=2) for w in (46.0, 50.0, 58.0)]
    r = doubling_readings(rows, "w")
    assert (
        r["counted"] == "point"
        and r["band"]["score"] == 1.0
        and strict_total(total(score_claims(rows)), r) == (total(score_claims(rows)))
    )
    # a lost point scores nothing in the band; a band never run is NaN
    assert score_doubling_band([row(46.0, lost=True), row(58.0, period=2)], "w").score == pytest.approx(0.5)
    assert math.isnan(score_doubling_band([row(20.0)], "w").score)


def test_the_continuous_schedule_keeps_the_phase_continuous():
    s = FrequencySchedule((10.0, 20.0, 5.0), 0.5)
    assert s.duration == 1.5
    eps = 1e-9
    for k in (1, 2):
        before, _ = s.phase(k * 0.5 - eps)
        after, w = s.phase(k * 0.5 + eps)
        assert after == pytest.approx(before, abs=1e-6) and w == s.omegas[k]
    with pytest.raises(ValueError, match="dwell"):
        FrequencySchedule((10.0,), 0.0)


def test_a_continuous_sweep_reads_each_dwell_and_keeps_a_lost_pen_lost():
    cfg = load_config()
    up = run_direction(cfg, (19.0, 4.0), 0.3, "study", "up")
    assert [r["omega"] for r in up["rows"]] == [4.0, 19.0]  # sorted by the direction
    assert up["t_lost"] is None and all(not r["pen_lost"] and r["q_max"] > 0 for r in up["rows"])
    down = run_direction(cfg, (19.0, 4.0), 0.3, "steady", "down")
    assert [r["omega"] for r in down["rows"]] == [19.0, 4.0]
    # a grasp that loses the pen in the first dwell has it lost in every later one
    lossy = cfg.with_overrides({"manipulation.stiffness": 10.0, "manipulation.damping": 0.0})
    res = run_direction(lossy, (4.0, 19.0), 0.3, "study", "up")
    assert res["omega_lost"] == 4.0 and all(r["pen_lost"] for r in res["rows"])
    assert [r["lost_here"] for r in res["rows"]] == [True, False]


def test_the_report_shows_both_readings_of_e_in_both_windows_and_totals_the_stricter():
    from types import SimpleNamespace

    from pen_lab.core.experiments.doubling_band import markdown_lines
    from pen_lab.core.experiments.report import claim_e_readings
    from pen_lab.core.experiments.sweep import SweepSpec

    sweep_rows = [row(w) for w in (46.0, 50.0)] + [row(58.0, period=2)]
    bif_rows = [row(w, period=2) for w in (46.0, 50.0, 58.0)]
    sw = SimpleNamespace(spec=SweepSpec(omegas=(46.0, 50.0, 58.0), duration=5.0), rows=sweep_rows)
    bif = SimpleNamespace(spec=SweepSpec(omegas=(46.0,), duration=None, settle=3.0, periods=30), rows=bif_rows)
    out = claim_e_readings(sw, bif, 4.0)
    er = out["claim_e_readings"]
    assert er["study"]["band"]["score"] == pytest.approx(1 / 3) and er["study"]["counted"] == "band"
    assert "5 s runs" in er["study"]["window"] and "30 forcing periods" in er["steady"]["window"]
    assert er["steady"]["counted"] == "point" and out["total_strict"] == pytest.approx(4.0)
    text = "\n".join(markdown_lines({**out, "total": 4.0, "total_imposed_wrist": 1.0}))
    assert "over 45-58 rad/s" in text and "4.00 / 6" in text and "30 forcing periods" in text
