"""The focused (ω_w, ζ, μ_s) grid of the collocated servo: its sets and its summary (no simulation)."""

from __future__ import annotations

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments.front_space import COLLOCATED_WRIST_VALUES, collocated_wrist_candidate
from pen_lab.core.experiments.servo_grid import MU_S, OMEGA_W, ZETA, grid_candidate, grid_candidates, grid_summary
from pen_lab.core.experiments.sweep_spec import SweepError


def test_the_grid_s_centre_is_the_hand_placed_servo():
    mu0 = COLLOCATED_WRIST_VALUES["mu_static"]
    got = load_config().with_overrides(grid_candidate(29.0, 0.4, mu0).overrides())
    want = load_config().with_overrides(collocated_wrist_candidate().overrides())
    assert got.controller.manipulation.feedback == want.controller.manipulation.feedback == "wrist"
    assert got.controller.manipulation.stiffness == pytest.approx(want.controller.manipulation.stiffness, rel=1e-6)
    assert got.controller.manipulation.damping == pytest.approx(want.controller.manipulation.damping, rel=1e-6)
    assert got.sim.friction.mu_static == want.sim.friction.mu_static
    assert len(grid_candidates()) == len(OMEGA_W) * len(ZETA) * len(MU_S) <= 300


def test_a_bad_grid_value_is_refused_by_name():
    with pytest.raises(SweepError, match="zeta = 0.0"):
        grid_candidate(29.0, 0.0, 1.2)


def test_the_summary_counts_the_sets_where_c_and_d_hold_together():
    def result(w, z, c, d, rejected=None):
        cand = grid_candidate(w, z, 1.2)
        scores = {k: 0.0 for k in "abef"} | {"c": c, "d": d}
        return cand.to_dict() | {"scores": scores, "total": c + d, "rejected_at": rejected, "rows": []}

    s = grid_summary([result(28, 0.4, 0.8, 0.8), result(29, 0.4, 1.0, 0.6), result(30, 0.3, float("nan"), 1.0, 22.0)])
    assert s["sets"] == 3 and s["both_cd"] == 1
    assert s["by_mu_s"]["1.2"] == {"sets": 3, "both_cd": 1, "held_4_25": 2, "omega_w": [28.0], "zeta": [0.4]}
