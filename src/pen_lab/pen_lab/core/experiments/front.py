"""The multi-objective calibration: every claim its own objective, a Pareto front.

Why this file is over 300 lines: the search and the robustness stage share the search folder's records and checks; the rest is split out.

Why several objectives.  The single score of :mod:`.calibrate` (claims (a)-(f)
summed) hides trade-offs: a set that reproduces (b) and (e) but not (c) ties
with one that reproduces (c) and (d).  Here each claim's score is its own
objective, and a seventh is the number of *fitted* parameters (fewer is
better: a set that reaches the same scores with more parameters at their
documented physical values is the better explanation).  The sets that no other
set beats on every objective at once are the Pareto front
(:func:`pareto_front`).

The search space (:data:`FRONT_SPACE`) holds the parameters the study leaves
open (μ_s, ε, K_s, η, γ), the grasp loop's gains, the manipulation gains and
the wrist base inertia, each within a documented physical range and with its
*nominal* value (the study's number where it gives one, else the documented
assumption of docs/model.md), and the controller (``study`` or
``predictive``).  Candidate ``i`` of seed ``s`` is drawn from its own random
stream ``default_rng([s, i])``: the first 5 000 candidates of ``--n 100000``
are the 5 000 of ``--n 5000``, so a search grows by rerunning it with a larger
``n`` and never recomputes a finished set (results are appended to
``OUT/results.jsonl`` as they complete).  How many parameters a candidate
fits is drawn uniformly from 1..10 and which ones uniformly, so that sets with
few fitted parameters are as well explored as sets with many (0 is redrawn:
the all-nominal set of each controller is the *predicted* set, evaluated once
by :func:`run_robust`).

Robustness (:func:`robustness`, stage ``robust``) is too costly for every set;
it is measured for the front's best sets: the fraction of ±10 % single-parameter
changes under which each reproduced claim stays reproduced, whether the pen
held in the 5 s runs is still held over 15 s, and the delay margin of the
timing issue (:func:`.delays.critical_delay`).

The pieces: the box and its candidates in :mod:`.front_space`, one set run and
scored in :mod:`.front_evaluate`, the front and the rule in :mod:`.front_rank`;
this module runs the search and the robustness stage and re-exports the rest
(``from pen_lab.core.experiments.front import ...`` keeps working).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from pen_lab.core.executor import Backend
from pen_lab.core.experiments.box import SearchDim
from pen_lab.core.experiments.claims import BAND_OSCILLATES, REPRODUCED, SCORE_OMEGAS
from pen_lab.core.experiments.defaults import (
    AMPLITUDE,
    DURATION,
    ROBUST_DELAY_DURATION,
    ROBUST_DELAY_MAX_MS,
    ROBUST_DELAY_OMEGA,
    ROBUST_DURATION,
    ROBUST_PERTURBATION,
)
from pen_lab.core.experiments.delays import critical_delay
from pen_lab.core.experiments.front_evaluate import (
    _search_task,
    append_results,
    evaluate_set,
    evaluation_order,
    read_jsonl,
)
from pen_lab.core.experiments.front_rank import (
    choose_default,
    claim_pairs,
    claim_score,
    objectives_of,
    pareto_front,
    rank_robust,
    rule_key,
)
from pen_lab.core.experiments.front_readings import BLEND_WEIGHT, LITERAL, READINGS, SEARCH_READINGS, check_readings
from pen_lab.core.experiments.front_space import (
    CLAIM_KEYS,
    CONTROLLER_SHARE,
    FRONT_SPACE,
    ROUND1_VALUES,
    Candidate,
    candidates,
    collocated_wrist_candidate,
    configured_candidate,
    draw_candidate,
    nominal_candidate,
    predicted_candidates,
    refine_candidates,
    round1_candidate,
    study_literal_candidate,
    study_mm_candidate,
)
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_point import simulate_point
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec, config_identity

__all__ = [
    "FRONT_SPACE",
    "CONTROLLER_SHARE",
    "CLAIM_KEYS",
    "ROBUST_PERTURBATION",
    "ROBUST_DURATION",
    "ROBUST_DELAY_OMEGA",
    "Candidate",
    "draw_candidate",
    "candidates",
    "refine_candidates",
    "nominal_candidate",
    "study_literal_candidate",
    "study_mm_candidate",
    "evaluation_order",
    "evaluate_set",
    "run_front_search",
    "append_results",
    "read_jsonl",
    "claim_score",
    "objectives_of",
    "pareto_front",
    "claim_pairs",
    "robustness",
    "predicted_candidates",
    "configured_candidate",
    "round1_candidate",
    "collocated_wrist_candidate",
    "ROUND1_VALUES",
    "rule_key",
    "rank_robust",
    "run_robust",
    "choose_default",
]


def _check_search_args(n, seed, duration) -> None:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepError(f"n = {n!r}: allowed: an integer >= 1 (candidates in the search)")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"seed = {seed!r}: allowed: an integer >= 0")
    if not (isinstance(duration, (int, float)) and duration > 0):
        raise SweepError(f"duration = {duration!r}: allowed: > 0 s")


#: what must match for a rerun into the same folder to extend its search
_SEARCH_IDENTITY = ("kind", "omegas", "duration", "space", "controller_share", "reject_on_loss", "readings")


def run_front_search(
    base_cfg,
    out: str | Path,
    *,
    n: int,
    seed: int = 0,
    refine: bool = False,
    top: int = 20,
    width: float = 0.15,
    jobs: int | Backend = 1,
    omegas=SCORE_OMEGAS,
    duration: float = DURATION,
    reject_on_loss: bool = True,
    progress: bool = False,
    readings=SEARCH_READINGS,
    kinds=tuple(CONTROLLER_SHARE),
) -> list[dict]:
    """Evaluate candidates 0..n-1 of a stage not yet in ``OUT/results.jsonl``; all results returned.

    The stage is the random search of ``seed`` over ``readings`` (:func:`draw_candidate`), or
    with ``refine`` the children of the front's ``top`` best sets and of the
    set ``base_cfg`` holds (:func:`refine_candidates`; the parents are
    recorded in ``OUT/search.json`` the first time, so a rerun of the same
    seed refines the same parents).  ``OUT/search.json`` records the box,
    frequencies, duration, rejection rule and readings (a folder from before
    the readings searched ``literal`` alone); a rerun into the same folder
    with a different one of them is refused (its results would not be
    comparable).  ``jobs`` is anything :func:`pen_lab.core.executor.executor`
    takes (an int or a Backend).  ``kinds``: the controllers whose candidates
    run; the others are drawn (candidate i stays the same set) but skipped, so
    a search of the study controller's readings does not pay for the
    predictive sets (a rerun with both kinds fills them in).
    """
    _check_search_args(n, seed, duration)
    kinds = tuple(str(k) for k in kinds)
    if not kinds or any(k not in CONTROLLER_SHARE for k in kinds):
        raise SweepError(f"kinds = {list(kinds)!r}: allowed: one or more of {', '.join(CONTROLLER_SHARE)}")
    readings = check_readings(readings)
    if not (isinstance(width, (int, float)) and width > 0):
        raise SweepError(f"width = {width!r}: allowed: > 0 (decades, or a fraction of the range)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res_path = out / "results.jsonl"
    meta = {
        "kind": "front",
        "omegas": [float(w) for w in omegas],
        "duration": float(duration),
        "space": [d.to_dict() for d in FRONT_SPACE],
        "controller_share": CONTROLLER_SHARE,
        "reject_on_loss": bool(reject_on_loss),
        "readings": list(readings),
        "base_config": base_cfg.source,
        "config_sha256": config_identity(base_cfg)[0],
        "stages": [],
    }
    meta_path = out / "search.json"
    if meta_path.exists():
        have = json.loads(meta_path.read_text())
        have.setdefault("readings", [LITERAL])  # searched before the readings: eq 5.10 as written
        diff = [k for k in _SEARCH_IDENTITY if have.get(k) != meta[k]]
        if have.get("config_sha256", meta["config_sha256"]) != meta["config_sha256"]:
            # results of two configurations were ranked together (a folder of an older version has no hash)
            diff.append("configuration (--config/--set)")
        if diff:
            raise SweepError(
                f"calibration folder '{out}' holds a search with another {', '.join(diff)}; use another --out"
            )
        if have.get("robust"):
            meta["robust"] = have["robust"]  # the robust stages run on this folder (run_robust)
        meta["stages"] = have.get("stages") or (
            [{"stage": "random", "seed": have["seed"], "n": have.get("n_requested", 0)}] if "seed" in have else []
        )
    name = "refine" if refine else "random"
    stage = next((st for st in meta["stages"] if st["stage"] == name and st["seed"] == seed), None)
    if stage is None:
        stage = {"stage": name, "seed": seed, "n": 0}
        if refine:
            results = read_jsonl(res_path)
            if not results:
                raise SweepError(f"stage refine needs results in '{res_path}'; run the random stage first")
            parents = [Candidate.from_dict(r) for r in pareto_front(results)[:top]]
            parents.append(round1_candidate())
            stage |= {"top": top, "width": width, "parents": [c.to_dict() for c in parents]}
        meta["stages"].append(stage)
    stage["n"] = max(int(n), int(stage.get("n", 0)))
    if not refine and set(kinds) != set(CONTROLLER_SHARE):
        stage["kinds"] = list(kinds)  # the last call's: a search of one controller says so
    else:
        stage.pop("kinds", None)
    meta_path.write_text(json.dumps(json_safe(meta), indent=1))
    if refine:
        parents = [Candidate.from_dict(c) for c in stage["parents"]]
        cands = refine_candidates(parents, n, seed, float(stage["width"]))
    else:
        cands = candidates(n, seed, readings)
    done = {r["id"] for r in read_jsonl(res_path) if "id" in r}
    todo = [c for c in cands if c.id not in done and c.kind in kinds]
    append_results(
        res_path,
        _search_task,
        [(base_cfg, c.to_dict(), omegas, duration, reject_on_loss) for c in todo],
        jobs=jobs,
        total=n,
        desc=f"calibrate front ({name})",
        progress=progress,
        postfix=lambda r: f"{r.get('total', -1):.2f}/6, {r.get('kind')}",
    )
    return read_jsonl(res_path)


# ---------------------------------------------------------------- robustness


def _perturbed(cand: Candidate, dim: SearchDim, factor: float) -> Candidate:
    values = dict(cand.values)
    values[dim.name] = cand.value(dim) * factor
    if dim.name == BLEND_WEIGHT.name:  # a weight: 1.1 of w = 1 is not a blend
        values[dim.name] = min(max(values[dim.name], BLEND_WEIGHT.lo), BLEND_WEIGHT.hi)
    return Candidate(f"{cand.id}:{dim.name}x{factor:g}", cand.kind, values, cand.reading)


def robustness(base_cfg, cand: Candidate, scores: dict | None = None) -> dict:
    """The robustness measures of one set (a worker task; tens of closed-loop runs).

    * ``perturbation_kept``: over every used, non-zero parameter changed by
      ±:data:`ROBUST_PERTURBATION` one at a time, the fraction of (change,
      claim) pairs in which a claim the set reproduces stays reproduced
      (1: no claim is lost by any 10 % change; NaN counts as 0 when the set
      reproduces none);
    * ``long_run_kept``: of the frequencies of band (a) where the 5 s run
      holds the pen, the fraction where a :data:`ROBUST_DURATION` s run still holds it;
    * ``delay_margin_ms``: :func:`.delays.critical_delay` at
      :data:`ROBUST_DELAY_OMEGA` (total sensory + motor delay kept, ms).
    """
    t0 = time.perf_counter()
    if scores is None:
        scores = evaluate_set(base_cfg, cand, reject_on_loss=False).get("scores", {})
    reproduced = [k for k in CLAIM_KEYS if claim_score(scores, k) >= REPRODUCED]
    kept = tried = 0
    worst: dict = {}
    for d in cand.dims():
        if cand.value(d) == 0.0:
            continue
        for factor in (1.0 - ROBUST_PERTURBATION, 1.0 + ROBUST_PERTURBATION):
            r = evaluate_set(base_cfg, _perturbed(cand, d, factor), reject_on_loss=False)
            sc = r.get("scores", {})
            for k in reproduced:
                tried += 1
                if claim_score(sc, k) >= REPRODUCED:
                    kept += 1
                else:
                    worst.setdefault(k, []).append(f"{d.symbol} x{factor:g}")
    cfg = base_cfg.with_overrides(cand.overrides())
    lo, hi = BAND_OSCILLATES
    band = [w for w in SCORE_OMEGAS if lo <= w <= hi]
    spec5 = SweepSpec(omegas=tuple(band), amplitude=AMPLITUDE, duration=DURATION)
    spec15 = SweepSpec(omegas=tuple(band), amplitude=AMPLITUDE, duration=ROBUST_DURATION)
    held5 = [w for w in band if not simulate_point(cfg, spec5, w)["pen_lost"]]
    held15 = [w for w in held5 if not simulate_point(cfg, spec15, w)["pen_lost"]]
    scan = critical_delay(
        cfg.with_overrides({"pen_controller.reference.frequency": ROBUST_DELAY_OMEGA}),
        max_ms=ROBUST_DELAY_MAX_MS,
        duration=ROBUST_DELAY_DURATION,
        jobs=1,
    )
    return {
        "reproduced": reproduced,
        "perturbation_kept": (kept / tried) if tried else 0.0,
        "perturbation_lost": worst,
        "long_run_kept": (len(held15) / len(held5)) if held5 else 0.0,
        "long_run_lost_at": [w for w in held5 if w not in held15],
        "delay_margin_ms": scan.critical_ms,
        "wall_s": time.perf_counter() - t0,
    }


def _robust_task(base_cfg, cand_dict: dict) -> dict:
    """A set evaluated in full (no rejection: the search may have stopped it early) and its robustness."""
    cand = Candidate.from_dict(cand_dict)
    full = evaluate_set(base_cfg, cand, reject_on_loss=False)
    if "error" in full:
        return full
    return full | {"robust": robustness(base_cfg, cand, full["scores"])}


def run_robust(
    base_cfg,
    out: str | Path,
    *,
    top: int = 30,
    jobs: int | Backend = 1,
    progress: bool = False,
    only: set[str] | None = None,
    per_reading: bool = False,
) -> list[dict]:
    """Evaluate in full and measure :func:`robustness` for the ``top`` best sets of the front.

    With ``per_reading``, the ``top`` best of each reading's own front instead
    (the study controller's sets of each reading of eq 5.10, taken in turn:
    every reading's best first), so that each reading's robustness is measured.

    The front is that of the search's results (``OUT/results.jsonl``; with
    ``only``, of those ids alone: the admissible sets, :mod:`.front_check`); its
    sets are taken best total first, then fewer fitted parameters.  The
    predicted sets (:func:`predicted_candidates`, with each reading the search drew) are always
    measured too.
    Results go to ``OUT/robust.jsonl`` (sets already there are skipped) and
    are returned, for the picked sets only.
    """
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise SweepError(f"top = {top!r}: allowed: an integer >= 1")
    out = Path(out)
    results = read_jsonl(out / "results.jsonl")
    if not results:
        raise SweepError(f"stage robust needs results in '{out / 'results.jsonl'}'; run the search first")
    if only is not None:
        results = [r for r in results if r.get("id") in only]
    if per_reading:
        groups: dict[str, list[dict]] = {}
        for r in results:
            if r.get("kind") == "study" and "scores" in r:
                groups.setdefault(r.get("reading") or LITERAL, []).append(r)
        fronts = [pareto_front(rs)[:top] for rs in groups.values()]
        picked = [Candidate.from_dict(f[i]) for i in range(top) for f in fronts if i < len(f)]
    else:
        picked = [Candidate.from_dict(r) for r in pareto_front(results)[:top]]
    drawn = {r.get("reading") or LITERAL for r in results if r.get("kind") == "study"}
    readings = [r for r in READINGS if r in drawn]
    picked += predicted_candidates(readings)
    picked += [round1_candidate(), collocated_wrist_candidate()]
    configured = configured_candidate(base_cfg, "configured")
    if all((configured.values, configured.kind, configured.reading) != (c.values, c.kind, c.reading) for c in picked):
        picked.append(configured)  # a configuration that is none of them (a user's own set) is measured too
    meta_path = out / "search.json"
    if meta_path.exists():  # the stages the folder went through, for the commands its export records
        meta = json.loads(meta_path.read_text())
        call = {"top": top, "per_reading": bool(per_reading), "admissible": only is not None}
        if call not in meta.setdefault("robust", []):
            meta["robust"].append(call)
            meta_path.write_text(json.dumps(json_safe(meta), indent=1))
    path = out / "robust.jsonl"
    done = {r["id"] for r in read_jsonl(path)}
    todo = [c for c in picked if c.id not in done]
    tasks = [(base_cfg, c.to_dict()) for c in todo]
    append_results(path, _robust_task, tasks, jobs=jobs, total=len(picked), desc="robustness", progress=progress)
    have = {r["id"]: r for r in read_jsonl(path)}
    return [have[c.id] for c in picked if c.id in have]
