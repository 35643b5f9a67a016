"""The structural readings of eq 5.10 in the front search: drawn per candidate, counted as fitted, summarised."""

from __future__ import annotations

import json

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments import front as F
from pen_lab.core.experiments.claims import CLAIMS
from pen_lab.core.experiments.front_reading_summary import by_reading, peak_omega
from pen_lab.core.experiments.front_readings import BLEND_WEIGHT, READINGS, SEARCH_READINGS
from pen_lab.core.experiments.sweep_spec import SweepError


def test_a_candidate_round_trips_with_its_reading_and_old_results_read_as_literal():
    for c in F.candidates(60, 21):
        back = F.Candidate.from_dict(json.loads(json.dumps(c.to_dict())))
        assert back == c and back.n_fitted == c.n_fitted
    old = {"id": "s13-000001", "kind": "study", "values": {"mu_static": 0.9}}  # a result from before the readings
    c = F.Candidate.from_dict(old)
    assert c.reading == "literal" and c.n_fitted == 1
    with pytest.raises(SweepError, match="reading = 'upside-down'"):
        F.Candidate.from_dict(old | {"reading": "upside-down"})


def test_a_non_literal_reading_counts_as_one_fitted_parameter_and_the_blend_weight_as_another():
    vals = {"mu_static": 0.9}
    assert F.Candidate("x", "study", vals).n_fitted == 1
    assert F.Candidate("x", "study", vals, "collocated").n_fitted == 2
    assert F.Candidate("x", "study", vals | {"blend_weight": 0.3}, "blend").n_fitted == 3
    assert F.collocated_wrist_candidate().n_fitted == 4  # K, D, the default's μ_s, the structure


def test_the_seeded_draw_is_reproducible_and_keeps_the_sets_of_the_literal_search():
    a, b = F.candidates(400, 21), F.candidates(400, 21)
    assert [c.to_dict() for c in a] == [c.to_dict() for c in b]
    assert [c.to_dict() for c in F.candidates(50, 21)] == [c.to_dict() for c in a[:50]]  # a prefix is a search
    literal = F.candidates(400, 21, ("literal",))
    for lit, c in zip(literal, a):  # the readings are drawn after the existing dimensions
        assert lit.reading == "literal" and (lit.kind, lit.id) == (c.kind, c.id)
        assert lit.values == {k: v for k, v in c.values.items() if k != BLEND_WEIGHT.name}
    study = [c for c in a if c.kind == "study"]
    assert {c.reading for c in study} == set(SEARCH_READINGS)
    assert all(c.reading == "literal" for c in a if c.kind == "predictive")  # no readings: its own loop
    assert all((BLEND_WEIGHT.name in c.values) == (c.reading == "blend") for c in a)
    with pytest.raises(SweepError, match="reading = 'pen'"):
        F.candidates(3, 21, ("literal", "pen"))


@pytest.mark.parametrize("reading", [r for r in READINGS if r != "servo"])  # servo: tests/test_front_servo.py
def test_a_readings_overrides_set_the_controller_parameters_it_names(reading):
    values = {"manipulation_stiffness": 0.028} | ({"blend_weight": 0.25} if "blend" in reading else {})
    cfg = load_config().with_overrides(F.Candidate("x", "study", values, reading).overrides())
    m = cfg.controller.manipulation
    want = READINGS[reading]
    assert (m.feedback, m.rate_reference, m.rate, m.gain_units) == (
        want["feedback"],
        want["rate_reference"],
        want["rate"],
        "N_m_per_rad",
    )
    assert m.stiffness == pytest.approx(0.028)
    if "blend" in reading:
        assert m.blend_weight == pytest.approx(0.25)
    back = F.configured_candidate(cfg)  # a configuration's reading is read back
    assert back.reading == reading


def test_the_collocated_wrist_set_is_the_wrist_servo_of_the_committed_hand():
    from pen_lab.core.experiments.wrist_servo import servo_overrides

    cfg = load_config()
    want = servo_overrides(cfg, 29.0, 0.4)
    got = cfg.with_overrides(F.collocated_wrist_candidate().overrides()).controller.manipulation
    assert got.stiffness == pytest.approx(want["pen_controller.manipulation.stiffness"], rel=1e-9)
    assert got.damping == pytest.approx(want["pen_controller.manipulation.damping"], rel=1e-9)
    assert (got.feedback, got.rate_reference) == ("wrist", False)
    k, d = (dim for dim in F.FRONT_SPACE if dim.name in ("manipulation_stiffness", "manipulation_damping"))
    assert k.lo <= got.stiffness <= k.hi and d.lo <= got.damping <= d.hi  # inside the searched box


def test_the_predicted_sets_carry_each_reading_searched_and_the_study_gains_in_either_unit():
    cfg = load_config()
    ids = [c.id for c in F.predicted_candidates(("literal", "collocated", "blend"))]
    assert ids == [
        "nominal-study",
        "nominal-predictive",
        "study-literal",
        "study-mm",
        "nominal-study-collocated",
        "nominal-study-blend",
    ]
    assert [c.id for c in F.predicted_candidates()] == ids[:4]  # a literal search: no structure to choose
    for c in F.predicted_candidates(("collocated", "blend")):
        if c.id.startswith("nominal-study-"):
            assert c.values == {} and c.n_fitted == 1  # only the structure chosen
            m = cfg.with_overrides(c.overrides()).controller.manipulation
            assert m.feedback == READINGS[c.reading]["feedback"]
            assert c.reading != "blend" or m.blend_weight == BLEND_WEIGHT.nominal  # w at its nominal, the midpoint
    mm = cfg.with_overrides(F.study_mm_candidate().overrides())
    m = mm.controller.manipulation
    assert (m.stiffness * (1e-3 if m.gain_units == "N_mm_per_rad" else 1.0), m.damping) == (0.01, 0.0)
    # K_T = 10 N·mm/rad over the wrist and the pen's inertia (I_b + I_z,p) is eq 6.6's resonance, 20.1 rad/s
    omega = (0.01 / (cfg.world.base.inertia + cfg.world.pen.inertia)) ** 0.5
    assert 18.3 < omega < 22.7 and omega == pytest.approx(20.1, abs=0.1)


def test_the_readings_section_tables_the_predicted_sets_each_readings_best_and_the_pick():
    from pen_lab.core.experiments.report_front import render_readings_predicted

    sc = {k: 0.0 for k in CLAIMS}
    rob = {"perturbation_kept": 0.5, "long_run_kept": 1.0, "delay_margin_ms": 30.0}
    named = [
        {"id": "nominal-study", "scores": sc | {"a": 1.0}, "n_fitted": 0, "robust": rob},
        {"id": "study-mm", "scores": sc, "n_fitted": 2, "robust": rob | {"delay_margin_ms": None}},
        {"id": "nominal-study-collocated", "scores": sc | {"e": 0.3}, "n_fitted": 1, "robust": rob},
        {"id": "configured", "scores": sc | {"d": 1.0}, "n_fitted": 2, "robust": rob},
    ]
    best = {"id": "s1-000002", "scores": sc | {"b": 1.0}, "n_fitted": 5}
    front = {
        "predicted": named,
        "robust": named + [best | {"robust": rob | {"perturbation_kept": 0.25}}],
        "by_reading": {"collocated": {"best": best}},
        "chosen": {"id": "s1-000003", "scores": sc | {"c": 1.0}, "n_fitted": 3, "robust": rob},
    }
    lines = render_readings_predicted(front)
    head = lines[1]
    order = ["predicted, literal", "predicted, collocated", "in N·mm/rad", "best of collocated (`s1-000002`)"]
    order += ["the rule's pick here (`s1-000003`)", "the configured default"]
    assert [head.index(h) for h in order] == sorted(head.index(h) for h in order)
    cells = {ln.split(" |")[0]: [c.strip() for c in ln.strip("|").split("|")[1:]] for ln in lines[3:] if ln}
    assert cells["| (e) period doubling at 58 rad/s"][1] == "0.30 ~"  # the collocated prediction, partly
    assert cells["| claims kept under ±10 % changes"][3] == "25%"  # the best set's robustness, from the robust stage
    assert cells["| delay margin at 19 rad/s"][2] == "lost without delay"
    assert cells["| fitted parameters"] == ["0", "1", "2", "5", "3", "2"]
    assert render_readings_predicted({}) == []


def _res(id_, reading, kind="study", rejected_at=None, peak=20.0, **scores):
    sc = {k: 0.0 for k in CLAIMS} | scores
    rows = [{"omega": w, "q_max": 1.0 - abs(w - peak) / 100, "pen_lost": False} for w in (4.0, 12.0, 20.0, 50.0)]
    return {
        "id": id_,
        "kind": kind,
        "reading": reading,
        "values": {},
        "n_fitted": 1,
        "scores": sc,
        "total": sum(sc.values()),
        "rejected_at": rejected_at,
        "rows": rows,
        "wall_s": 1.0,
    }


def test_the_per_reading_summary_counts_pairs_and_peaks_per_reading():
    rs = [
        _res("l1", "literal", rejected_at=8.0, a=0.5),
        {"id": "l0", "kind": "study", "values": {}, "n_fitted": 0, "scores": {"a": 1.0}, "total": 1.0, "rows": []},
        _res("c1", "collocated", a=1.0, b=1.0, c=1.0),
        _res("c2", "collocated", d=1.0, peak=12.0),
        _res("c3", "collocated", a=1.0, d=0.3, peak=4.0),
        _res("p1", "literal", kind="predictive", a=1.0, b=1.0),  # the predictive controller: not a reading
    ]
    s = by_reading(rs)
    assert list(s) == ["literal", "collocated"]
    lit, col = s["literal"], s["collocated"]
    assert lit["evaluated"] == 2 and lit["held_through_band_a"] == 1  # a result without a reading is literal
    assert lit["best"]["id"] == "l0" and lit["best_together"] == 1
    assert col["evaluated"] == 3 and col["held_through_band_a"] == 3
    assert col["best_together"] == 3 and col["best"]["id"] == "c1" and col["best"]["reproduced"] == 3
    assert col["best"]["scores"] == {"a": 1.0, "b": 1.0, "c": 1.0, "d": 0.0, "e": 0.0, "f": 0.0}
    assert set(col["exclusive_pairs"]) == {"ad", "bd", "cd"}  # (d) is never reproduced with another
    assert "ad" not in col["exclusive_pairs_partly"] and "bd" in col["exclusive_pairs_partly"]  # c3 has (a)+~(d)
    assert col["held_peak_in_band"] == 1 and col["held_peak_range"] == [4.0, 20.0]
    assert peak_omega({"rows": [{"omega": 30.0, "q_max": 9.0, "pen_lost": True}]}) is None  # a lost pen's q_max


def test_the_export_and_the_report_show_the_readings(tmp_path):
    from pen_lab.core.experiments.front_summary import export_front
    from pen_lab.core.experiments.report_front import render_front

    out = tmp_path / "search"
    out.mkdir()
    rs = [_res("s1-000000", "collocated", a=1.0, b=1.0), _res("s1-000001", "literal", rejected_at=8.0, a=0.5)]
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rs))
    meta = {"kind": "front", "readings": list(SEARCH_READINGS), "stages": [{"stage": "random", "seed": 1, "n": 2}]}
    (out / "search.json").write_text(json.dumps(meta))
    s = export_front(out, tmp_path / "dest")
    assert s["readings"] == list(SEARCH_READINGS) and s["evaluated"] == 2  # the summary's old keys stay
    assert s["command"].startswith("pen-hand calibrate --out") and "--seed 1" in s["command"]
    assert s["by_reading"]["collocated"]["best"]["id"] == "s1-000000"
    md = render_front(json.loads((tmp_path / "dest" / "front_summary.json").read_text()), {})
    assert "Per reading of eq 5.10" in md and "best of the search, collocated" in md
    assert "collocated" in (tmp_path / "dest" / "front.csv").read_text().splitlines()[1]
    from pen_lab.core.experiments.report_front import render_readings_search

    section = render_readings_search(json.loads((tmp_path / "dest" / "front_summary.json").read_text()))
    assert section.startswith("## The readings of eq 5.10, searched") and "| collocated (wrist servo" in section
    servo = render_readings_search(json.loads((tmp_path / "dest" / "front_summary.json").read_text()), "front_servo")
    assert servo.startswith("## The collocated servo searched by bandwidth and damping ratio")
    assert "(front_servo/front.png)" in servo


def test_a_search_folder_from_before_the_readings_extends_only_as_the_literal_search(tmp_path):
    """A folder whose search.json has no readings searched eq 5.10 as written: more readings would mix searches."""
    cfg = load_config()
    out = tmp_path / "old"
    out.mkdir()
    F.run_front_search(cfg, out, n=1, seed=4, jobs=1, omegas=(4.0,), duration=0.05, readings=("literal",))
    meta = json.loads((out / "search.json").read_text())
    del meta["readings"]
    (out / "search.json").write_text(json.dumps(meta))
    with pytest.raises(SweepError, match="another readings"):
        F.run_front_search(cfg, out, n=1, seed=4, jobs=1, omegas=(4.0,), duration=0.05)
    F.run_front_search(cfg, out, n=1, seed=4, jobs=1, omegas=(4.0,), duration=0.05, readings=("literal",))


def test_the_command_line_offers_the_readings_defined():
    """defaults.py names the readings for ``pen-hand calibrate --help`` without importing numpy."""
    from pen_lab.core.experiments.front_readings import READING_NAMES

    assert tuple(READINGS) == READING_NAMES and set(SEARCH_READINGS) <= set(READINGS)


def test_a_search_of_one_controller_skips_the_others_sets_and_says_so(tmp_path):
    from pen_lab.core.experiments.front_summary import search_commands

    cfg = load_config()
    out = tmp_path / "s"
    drawn = F.candidates(8, 21)
    rs = F.run_front_search(cfg, out, n=8, seed=21, jobs=1, omegas=(4.0,), duration=0.05, kinds=("study",))
    assert sorted(r["id"] for r in rs) == sorted(c.id for c in drawn if c.kind == "study")
    meta = json.loads((out / "search.json").read_text())
    assert meta["stages"][0]["kinds"] == ["study"] and meta["readings"] == list(SEARCH_READINGS)
    cmds = search_commands(out, tmp_path / "dest", meta)
    assert cmds[0].endswith("--stage front --n 8 --seed 21 --jobs 2 --kinds study") and "--export" in cmds[-1]
    with pytest.raises(SweepError, match="kinds"):
        F.run_front_search(cfg, out, n=8, seed=21, kinds=("pid",))
