"""The multi-objective calibration: candidates, the Pareto front, the cheap rejection, the choice."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments import front as F
from pen_lab.core.experiments.claims import CLAIMS, SCORE_OMEGAS
from pen_lab.core.experiments.sweep_spec import SweepError


def _res(id_, n_fitted=0, **scores):
    sc = {k: 0.0 for k in CLAIMS} | scores
    return {"id": id_, "kind": "study", "values": {}, "n_fitted": n_fitted, "scores": sc, "total": sum(sc.values())}


def test_candidates_are_a_prefix_of_a_larger_search():
    """Candidate i depends on (seed, i) only: --n 100000 starts with the sets of --n 50."""
    small, large = F.candidates(50, 13), F.candidates(200, 13)
    assert [c.to_dict() for c in small] == [c.to_dict() for c in large[:50]]
    assert F.candidates(50, 14)[0].to_dict() != small[0].to_dict()


def test_candidates_cover_every_fitted_count_and_both_controllers():
    literal = F.candidates(1500, 1, ("literal",))
    assert {c.n_fitted for c in literal} == set(range(1, 10 + 1))  # 10 dimensions per controller; 0: predicted
    cs = F.candidates(1500, 1)
    counts = {c.n_fitted for c in cs}
    assert counts == set(range(1, 12 + 1))  # and a blend's weight, and the structure itself
    share = sum(c.kind == "predictive" for c in cs) / len(cs)
    assert abs(share - F.CONTROLLER_SHARE["predictive"]) < 0.05
    for c in cs[:200]:
        used = {d.name for d in c.dims()}
        assert set(c.values) <= used
        for d in c.dims():
            v = c.value(d)
            assert v == d.nominal if d.name not in c.values else (v == 0.0 or d.lo <= v <= d.hi)


def test_overrides_map_dimensions_to_each_controllers_keys():
    cfg = load_config()
    for kind in ("study", "predictive"):
        c = F.Candidate("x", kind, {d.name: d.hi for d in F.FRONT_SPACE if kind in d.keys})
        o = c.overrides()
        assert o["pen_controller.kind"] == kind
        cfg2 = cfg.with_overrides(o)  # every key exists and every range admits the box's ends
        if kind == "study":
            assert cfg2.controller.grasp.gain == pytest.approx(1e4)
            assert "pen_controller.predictive.grasp_gain" not in o
        else:
            assert cfg2.controller.predictive.squeeze_factor == pytest.approx(4.0)
            assert "pen_controller.grasp.penetration_ref" not in o
    nominal = F.nominal_candidate("study").overrides()
    assert nominal["pen_controller.grasp.gain"] == 2630.0  # study eq 5.7
    assert nominal["base.inertia"] == pytest.approx(1.7584e-5)  # study Table 1


def test_pareto_front_keeps_exactly_the_non_dominated():
    rs = [
        _res("ab", 3, a=1.0, b=1.0),
        _res("a-fewer", 1, a=1.0),  # fewer fitted: not dominated by "ab"
        _res("a-more", 4, a=1.0),  # dominated by "a-fewer" (same scores, more fitted) and by "ab"
        _res("cd", 5, c=1.0, d=0.5),
        _res("c", 5, c=1.0, d=0.25),  # dominated by "cd"
        _res("tie", 5, c=1.0, d=0.5),  # ties with "cd": both kept
        {"id": "broken", "error": "mu_static < mu_dynamic"},
    ]
    ids = [r["id"] for r in F.pareto_front(rs)]
    assert sorted(ids) == ["a-fewer", "ab", "cd", "tie"]
    assert ids[0] == "ab"  # best total first
    # brute force: nothing in the front is dominated, everything out of it is
    obj = {r["id"]: F.objectives_of(r) for r in rs if "scores" in r}
    for i, fi in obj.items():
        dominated = any(np.all(fj >= fi) and np.any(fj > fi) for j, fj in obj.items() if j != i)
        assert dominated == (i not in ids)


def test_claim_pairs_counts_sets_reaching_both():
    rs = [_res("1", a=1.0, b=0.8), _res("2", a=1.0, c=0.9), _res("3", b=0.2)]
    p = F.claim_pairs(rs)
    assert p["single"]["a"] == 2 and p["single"]["b"] == 1 and p["single"]["c"] == 1
    assert p["pairs"]["ab"] == 1 and p["pairs"]["ac"] == 1 and p["pairs"]["bc"] == 0
    assert p["best_together"] == 2
    assert sum(p["histogram"].values()) == 3


def test_choose_default_prefers_reproduced_claims_then_robustness():
    a = _res("many", 6, a=1.0, b=1.0, c=1.0) | {"robust": {"perturbation_kept": 0.5, "long_run_kept": 1.0}}
    b = _res("robust", 2, a=1.0, b=1.0) | {"robust": {"perturbation_kept": 1.0, "long_run_kept": 1.0}}
    assert F.choose_default([a, b])["id"] == "many"
    c = _res("many-robust", 6, a=1.0, b=1.0, c=1.0) | {"robust": {"perturbation_kept": 0.9, "long_run_kept": 1.0}}
    assert F.choose_default([a, b, c])["id"] == "many-robust"
    assert F.choose_default([]) is None


def test_evaluation_order_runs_band_a_first():
    order = F.evaluation_order(SCORE_OMEGAS)
    assert sorted(order) == sorted(SCORE_OMEGAS)
    band = [w for w in order if 4.0 <= w <= 25.0]
    assert order[: len(band)] == sorted(band)


def test_a_set_that_drops_the_pen_is_rejected_at_its_first_loss():
    """The study's K_T = 10 read in SI throws the pen out at once: rejected at 4 rad/s, one run paid."""
    cfg = load_config()
    r = F.evaluate_set(cfg, F.study_literal_candidate())
    assert r["rejected_at"] == 4.0
    assert [row["omega"] for row in r["rows"]] == [4.0]
    assert r["rows"][0]["pen_lost"]
    assert r["scores"]["a"] == 0.0 and math.isnan(r["scores"]["d"])  # (d) not run: NaN, the front counts 0
    assert F.objectives_of(r)[3] == 0.0


def test_search_is_resumable_and_refuses_another_box(tmp_path):
    cfg = load_config()
    omegas = (4.0, 58.0)
    out = tmp_path / "front"
    rs = F.run_front_search(cfg, out, n=3, seed=5, jobs=1, omegas=omegas, duration=0.3)
    assert len(rs) == 3
    first = (out / "results.jsonl").read_text()
    rs = F.run_front_search(cfg, out, n=4, seed=5, jobs=1, omegas=omegas, duration=0.3)
    assert len(rs) == 4 and (out / "results.jsonl").read_text().startswith(first)  # 3 kept, 1 added
    assert json.loads((out / "search.json").read_text())["stages"] == [{"stage": "random", "seed": 5, "n": 4}]
    with pytest.raises(SweepError, match="duration"):
        F.run_front_search(cfg, out, n=4, seed=5, jobs=1, omegas=omegas, duration=0.4)
    # a refine stage around the front (and the committed set) adds its children to the same results
    rs = F.run_front_search(cfg, out, n=2, seed=9, refine=True, top=3, jobs=1, omegas=omegas, duration=0.3)
    assert len(rs) == 6 and sum(r["id"].startswith("r9-") for r in rs) == 2
    stages = json.loads((out / "search.json").read_text())["stages"]
    assert stages[1]["stage"] == "refine" and stages[1]["parents"][-1]["id"] == "round1-default"
    with pytest.raises(SweepError, match="n = 0"):
        F.run_front_search(cfg, out, n=0, seed=5)


def test_configured_candidate_reads_the_committed_set():
    """The committed default as a candidate: its two fitted values (D_T, μ_s), the rest nominal."""
    cfg = load_config()
    c = F.configured_candidate(cfg)
    assert c.kind == "study"
    assert set(c.values) == {"manipulation_damping", "mu_static"}
    assert c.values["manipulation_damping"] == pytest.approx(cfg.controller.manipulation.damping)
    assert "grasp_gain" not in c.values  # the committed K_p,δ is the study's 2630 N/m: nominal
    back = cfg.with_overrides(c.overrides())
    assert back.controller.manipulation.stiffness == cfg.controller.manipulation.stiffness
    assert back.sim.friction.mu_static == cfg.sim.friction.mu_static
    assert F.round1_candidate().n_fitted == 7  # the round-1 set stays a fixed comparison


@pytest.mark.slow
def test_robustness_of_a_set_that_holds_nothing():
    """The study's literal gains lose the pen at once: nothing reproduced to keep, nothing held to keep
    over 15 s, no delay tolerated (lost without any)."""
    rb = F.robustness(load_config(), F.study_literal_candidate())
    assert rb["reproduced"] == [] and rb["perturbation_kept"] == 0.0
    assert rb["long_run_kept"] == 0.0 and rb["delay_margin_ms"] is None


def test_refine_children_are_deterministic_and_can_fit_fewer():
    parent = F.Candidate("p", "study", {d.name: d.nominal * 1.5 for d in F.FRONT_SPACE[:6]})
    kids = F.refine_candidates([parent], 400, seed=3, width=0.1)
    assert [k.to_dict() for k in kids] == [k.to_dict() for k in F.refine_candidates([parent], 400, seed=3, width=0.1)]
    counts = [k.n_fitted for k in kids]
    assert min(counts) < parent.n_fitted < max(counts)  # parameters dropped back to nominal, and added
    assert all(k.n_fitted >= 1 and k.kind == "study" for k in kids)
    for k in kids[:50]:
        for d in k.dims():
            if d.name in k.values and k.values[d.name] != 0.0:
                assert d.lo <= k.values[d.name] <= d.hi


def test_cli_refuses_bad_backend_and_empty_export(tmp_path, capsys):
    from pen_hand import cli

    assert cli.main(["calibrate", "--stage", "front", "--n", "1", "--workers", "0", "--out", str(tmp_path / "a")]) == 2
    assert "workers" in capsys.readouterr().err
    assert cli.main(["calibrate", "--stage", "front", "--n", "0", "--out", str(tmp_path / "b")]) == 2
    assert "n = 0" in capsys.readouterr().err
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "search.json").write_text('{"kind": "front"}')
    assert cli.main(["calibrate", "--out", str(tmp_path / "c"), "--export", str(tmp_path / "d")]) == 2
    assert "no results" in capsys.readouterr().err


def test_export_writes_the_front_its_pairs_and_the_chosen_set(tmp_path):
    """From a results folder to the committed summary: counts, the front, the claim pairs, the choice."""
    from pen_lab.core.experiments.front_summary import export_front

    out = tmp_path / "search"
    out.mkdir()
    rs = [
        _res("s1-000000", 2, a=1.0, d=1.0) | {"rejected_at": None, "wall_s": 1.0},
        _res("s1-000001", 1, a=1.0) | {"rejected_at": 8.0, "wall_s": 0.2},
        _res("s1-000002", 3, c=1.0, b=0.8) | {"rejected_at": None, "wall_s": 1.0},
    ]
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rs))
    rob = {"perturbation_kept": 1.0, "long_run_kept": 1.0, "delay_margin_ms": 10.0}
    robust = [rs[0] | {"robust": rob}, _res("nominal-study", 0, a=1.0) | {"robust": rob}]
    (out / "robust.jsonl").write_text("".join(json.dumps(r) + "\n" for r in robust))
    s = export_front(out, tmp_path / "dest")
    assert s["chosen"] is None and s["chosen_scoring_grid"]["id"] == "s1-000000"  # not strict-checked yet

    # the strict check: the better-scoring set is not admissible (say, its section 4.3 drop loses the pen)
    def strict(ok, **sc):
        return {"scores": sc, "total": sum(sc.values()), "admissibility": {"admissible": ok}}

    check = [
        {"id": "nominal-study", "strict": strict(False, a=1.0, b=1.0, c=1.0)},
        {"id": "s1-000000", "strict": strict(True, a=1.0, d=0.8)},
    ]
    (out / "check.jsonl").write_text("".join(json.dumps(r) + "\n" for r in check))
    s = export_front(out, tmp_path / "dest")
    assert s["chosen"]["id"] == "s1-000000" and s["chosen"]["strict"]["total"] == pytest.approx(1.8)
    assert [c["id"] for c in s["checked"]] == ["nominal-study", "s1-000000"]
    assert (tmp_path / "dest" / "check.jsonl").exists()
    assert s["evaluated"] == 3 and s["rejected"] == 1 and s["held_through_band_a"] == 2
    assert s["front_size"] == 3  # none dominates another (the one-claim set fits fewer parameters)
    assert s["claim_pairs"]["pairs"]["ad"] == 1 and "ad" not in s["exclusive_pairs"]
    assert "bd" in s["exclusive_pairs"] and "cd" in s["exclusive_pairs"]
    assert s["chosen"]["id"] == "s1-000000" and s["chosen"]["reproduced"] == 2
    assert [r["id"] for r in s["predicted"]] == ["nominal-study"]
    for name in ("front_summary.json", "front.csv", "results.jsonl.gz", "front.png", "overrides/s1-000000.txt"):
        assert (tmp_path / "dest" / name).exists(), name


def test_export_and_show_go_by_what_the_folder_holds_not_by_the_stage_s_default(tmp_path, capsys):
    """``--stage`` defaults to front: a random search's ``--export`` (an example of --help) was read as a front
    and ended in a KeyError traceback, as did ``--show`` of a front (found by a review)."""
    from pen_hand import cli

    single = tmp_path / "single"
    assert cli.main(["calibrate", "--stage", "random", "--n", "1", "--out", str(single), "--no-progress"]) == 0
    assert cli.main(["calibrate", "--out", str(single), "--export", str(tmp_path / "x")]) == 0
    assert (tmp_path / "x" / "summary.json").is_file() and (tmp_path / "x" / "top.csv").is_file()
    assert cli.main(["calibrate", "--out", str(single), "--show"]) == 0
    capsys.readouterr()
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "search.json").write_text('{"kind": "front"}')
    assert cli.main(["calibrate", "--out", str(tmp_path / "f"), "--show"]) == 2
    assert "no single ranking" in capsys.readouterr().err
    (tmp_path / "none").mkdir()
    assert cli.main(["calibrate", "--out", str(tmp_path / "none"), "--show"]) == 2
    assert "holds no search" in capsys.readouterr().err


def test_an_export_to_a_file_is_refused_naming_the_option(tmp_path, capsys):
    from pen_hand import cli

    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "search.json").write_text('{"kind": "front"}')
    (tmp_path / "afile").write_text("x")
    assert cli.main(["calibrate", "--out", str(tmp_path / "f"), "--export", str(tmp_path / "afile")]) == 2
    assert "--export" in capsys.readouterr().err


@pytest.mark.parametrize("stage", ["random", "front"])
def test_a_search_folder_takes_no_results_of_another_configuration(tmp_path, capsys, stage):
    """A rerun with another --set went into the same results.jsonl and was ranked with the first (a review)."""
    from pen_hand import cli

    out = str(tmp_path / "c")
    assert cli.main(["calibrate", "--out", out, "--stage", stage, "--n", "1", "--no-progress"]) == 0
    capsys.readouterr()
    again = ["calibrate", "--out", out, "--stage", stage, "--n", "2", "--no-progress"]
    assert cli.main([*again, "--set", "contact.restitution=0.5"]) == 2
    assert "configuration (--config/--set)" in capsys.readouterr().err
    assert cli.main(again) == 0  # the same configuration extends its search
