"""`pen-hand report --quick` end to end: every figure and the claims table are written
(3 frequencies, 1 s runs: checks the pipeline, not the study)."""

import json

import pytest

from pen_hand.cli import main

FIGURES = (
    "fig_4_3_estimator_accel.png",
    "fig_4_4_estimator_position.png",
    "fig_5_1_controller_action.png",
    "fig_6_3_frequency_response.png",
    "fig_6_4_portraits_low.png",
    "fig_6_5_portraits_high.png",
    "fig_6_6_q_theta_58.png",
    "bifurcation.png",
    "resonance.png",
    "imposed_wrist_response.png",
)


@pytest.mark.slow
def test_quick_report_writes_every_figure_and_the_table(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--quick", "--jobs", "1", "--no-progress"]) == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 5000, name
    md = (out / "report.md").read_text()
    for key in "abcdef":
        assert f"| ({key}) " in md
    for name in FIGURES:
        assert f"({name})" in md, name
    summary = json.loads((out / "data" / "report.json").read_text())
    assert set(summary["claims"]) == set("abcdef")
    assert summary["quick"] is True
    # eq 6.6 band of the study, recomputed
    assert summary["resonance"]["study_band"][0] == pytest.approx(18.3, abs=0.05)
    # rerun resumes the sweeps (nothing recomputed but the figures)
    assert main(["report", "--out", str(out), "--quick", "--jobs", "1", "--no-progress"]) == 0
    assert "claims score" in capsys.readouterr().out
