"""Why the pen escapes under the collocated wrist servo (docs/model.md, "Why the pen escapes").

The hand-placed servo ``collocated-wrist`` (ω_w = 29 rad/s, ζ = 0.4, μ_s = 1.196) at one
frequency of each band, fresh 5 s runs in process: held at 25, lost at 32, held again at 52.
The lower fingertip is the pen's only anchor; from 28 rad/s its adhesion breaks and the
pen is free to slide along its axis for a large share of each period, at 32 and 52 alike.
What differs is the push along the axis while it is free, which falls with the pen's swing.
"""

from __future__ import annotations

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments.front_space import collocated_wrist_candidate
from pen_lab.core.experiments.grip_mechanism import grip_quantities, phase_fit


@pytest.fixture(scope="module")
def bands() -> dict:
    cfg = load_config().with_overrides(collocated_wrist_candidate().overrides())
    return {w: grip_quantities(cfg, w) for w in (25.0, 32.0, 52.0)}


def test_phase_fit_reads_amplitude_and_lag():
    import numpy as np

    t = np.linspace(0.0, 2.0, 4001)
    amp, phase = phase_fit(t, 0.3 * np.sin(20.0 * t - 1.0) + 0.05, 20.0)
    assert amp == pytest.approx(0.3, rel=1e-6) and phase == pytest.approx(-1.0, abs=1e-6)


def test_below_the_escape_band_the_lower_fingertip_holds_the_pen_by_adhesion(bands):
    r = bands[25.0]
    assert not r["pen_lost"]
    # the lower fingertip is in adhesion nearly all the time; the upper one never holds (it slides or is apart)
    assert r["tips"]["lower"]["stuck_fraction"] > 0.95
    assert r["tips"]["upper"]["stuck_fraction"] < 0.05
    assert r["free_fraction"] < 0.05


def test_in_the_escape_band_the_anchor_breaks_away_before_the_pen_is_lost(bands):
    r = bands[32.0]
    assert r["pen_lost"] and "from the wrist axis" in r["lost_reason"]  # it walks out along its axis
    low = r["tips"]["lower"]
    # the tangential force adhesion demands exceeds mu_s F_n: break-aways, the first one well before the loss
    assert low["breakaways"] > 0 and low["first_breakaway"] < r["t_lost"] - 0.5
    assert r["free_fraction"] > 0.3  # no fingertip in adhesion for a third of the window or more
    assert r["free_axial_load"] > 10.0 * bands[25.0]["free_axial_load"]


def test_in_the_recapture_band_the_pen_is_free_as_often_but_pushed_less_along_its_axis(bands):
    hi, mid = bands[52.0], bands[32.0]
    assert not hi["pen_lost"]
    # friction is exceeded here too: the anchor slides as large a share of the time as at 32 rad/s
    assert hi["tips"]["lower"]["breakaways"] > 0 and hi["free_fraction"] > 0.3
    # what differs: the pen barely swings, so gravity along it and its spin push it much less while it is free
    assert hi["q_amplitude"] < 0.5 * mid["q_amplitude"]
    assert hi["pen_rate_max"] < 0.5 * mid["pen_rate_max"]
    assert hi["free_axial_load"] < 0.5 * mid["free_axial_load"]
    # and not a smaller wrist acceleration: the wrist accelerates more at 52 than at 32 rad/s
    assert hi["theta_accel_amplitude"] > mid["theta_accel_amplitude"]
