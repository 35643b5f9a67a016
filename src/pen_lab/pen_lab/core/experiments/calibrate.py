"""Round 1's single-score calibration: a preset of the Pareto front's machinery (:mod:`.front`).

Why this file is over 300 lines: round 1's whole search (draw, score, rank, validate) kept in one preset so that its committed results rerun.

Kept because docs/report/calibration (the committed round-1 search, which the
report quotes and :data:`.front.ROUND1_VALUES` fixes) is reproduced by it; it
searches a box of the front's own :class:`.box.SearchDim` (:data:`SPACE`: seven of
:data:`.front.FRONT_SPACE`'s dimensions, study controller) and runs through the
front's :func:`.front.append_results` and :func:`.front.read_jsonl`.  What it
adds is the single score: candidates ranked by the sum of claims (a)-(f).

The study leaves μ_s, ε (hence β, eq 2.2), K_s, η, γ (eq 2.3) open, and its
K_T = 10, D_T = 0 (eq 5.10) cannot be read in SI for this hand (docs/model.md,
"A-KT").  Each candidate parameter set runs the closed loop in-process at the
frequencies :data:`claims.SCORE_OMEGAS` (A = 0.7 rad, 5 s each, as Figure 6.3:
:data:`.defaults.AMPLITUDE`, :data:`.defaults.DURATION`) and is scored by
:func:`claims.score_claims` (claims (a)-(f), 0..6).

Stages (each a deterministic list of candidates from a seed, so a rerun with
the same arguments evaluates the same sets and skips those already in the
results file):

``random``
    log-uniform / uniform samples of the box :data:`SPACE`;
``refine``
    log-normal perturbations around the best sets found so far;
``validate``
    the best sets re-run on the full grid of Figure 6.3 (1..60 rad/s, step 1);
    the best of them is the result.

Results are one JSON line per candidate in ``OUT/results.jsonl``; the best
set is written to ``OUT/best.json`` and ``OUT/best_overrides.txt``.  What makes
a set admissible beyond its score is in :mod:`.admissibility`.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pen_lab.core.executor import Backend
from pen_lab.core.experiments.admissibility import (
    admissible,
    drop_rest_time,
    estimator_follows,
    held_with_delay,
)
from pen_lab.core.experiments.box import SearchDim
from pen_lab.core.experiments.claims import SCORE_OMEGAS, score_claims, total
from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION
from pen_lab.core.experiments.front import FRONT_SPACE, append_results, read_jsonl
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_point import simulate_point
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec, config_identity, omega_grid

__all__ = [
    "SPACE",
    "key_of",
    "space_record",
    "candidates_random",
    "candidates_refine",
    "evaluate_candidate",
    "rescore",
    "rank",
    "run_search",
    "validate_top",
    "write_best",
]


#: round 1's open parameters, in its draw order: the front's box for them (one box,
#: :data:`.front.FRONT_SPACE`), except that round 1 drew η = 0 with probability 0.2
ROUND1_DIMS = (
    "manipulation_stiffness",
    "manipulation_damping",
    "mu_static",
    "restitution",
    "stick_stiffness",
    "stick_damping",
    "smoothing",
)
_ROUND1_ZERO_P = {"stick_damping": 0.2}

#: the open parameters and the box searched: the front's dimensions, round 1's draw order and zero chance
SPACE: tuple[SearchDim, ...] = tuple(
    replace(d, zero_p=_ROUND1_ZERO_P.get(d.name, d.zero_p))
    for name in ROUND1_DIMS
    for d in FRONT_SPACE
    if d.name == name
)


def key_of(d: SearchDim) -> str:
    """The configuration key a dimension's value goes to in round 1 (the study controller's)."""
    return d.keys["study"]


def space_record(d: SearchDim) -> dict:
    """Round 1's record of a dimension in ``search.json`` and ``summary.json`` (as its results files hold it)."""
    return {"key": key_of(d), "lo": d.lo, "hi": d.hi, "scale": d.scale, "zero_p": d.zero_p, "symbol": d.symbol}


def candidates_random(n: int, seed: int) -> list[tuple[str, dict]]:
    """``n`` samples of :data:`SPACE` from ``seed`` (ids ``rand<seed>-<i>``)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        out.append((f"rand{seed}-{i:04d}", {key_of(d): d.draw(rng) for d in SPACE}))
    return out


def candidates_refine(best: list[dict], n: int, seed: int, width: float = 0.25) -> list[tuple[str, dict]]:
    """``n`` perturbations spread over the given best parameter sets."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        base = best[i % len(best)]
        out.append((f"ref{seed}-{i:04d}", {key_of(d): d.perturb(float(base[key_of(d)]), rng, width) for d in SPACE}))
    return out


def evaluate_candidate(
    base_cfg, params: dict, omegas=SCORE_OMEGAS, duration: float = DURATION, amplitude: float = AMPLITUDE
) -> dict:
    """Run one parameter set at ``omegas`` and score the claims (a worker task)."""
    t0 = time.perf_counter()
    try:
        cfg = base_cfg.with_overrides(params)
    except ValueError as exc:  # e.g. mu_static < mu_dynamic
        return {"params": params, "total": -1.0, "error": str(exc), "wall_s": 0.0}
    spec = SweepSpec(omegas=tuple(omegas), amplitude=amplitude, duration=duration)
    rows = [simulate_point(cfg, spec, w) for w in omegas]
    sc = score_claims(rows)
    compact = [
        {
            k: r.get(k)
            for k in (
                "omega",
                "q_max",
                "theta_max",
                "pen_lost",
                "t_lost",
                "squareness",
                "mean_penetration",
                "omega_r",
                "pen_offset_max",
            )
        }
        | {"period": (r.get("period") or {}).get("label")}
        for r in rows
    ]
    return {
        "params": params,
        "total": total(sc),
        "scores": {k: v.score for k, v in sc.items()},
        "details": {k: v.detail for k, v in sc.items()},
        "rows": compact,
        "wall_s": time.perf_counter() - t0,
    }


def _task(base_cfg, cid, params, omegas, duration, drop=False):
    """One candidate's result with its id (and, with ``drop``, the admissibility checks): a worker task."""
    res = evaluate_candidate(base_cfg, params, omegas, duration)
    res["id"] = cid
    if drop and "error" not in res:
        res["drop_rest_s"] = drop_rest_time(base_cfg, params)
        res["held_with_delay"] = held_with_delay(base_cfg, params)
        res["estimator_follows"] = estimator_follows(base_cfg, params)
    return res


def _validate_task(base_cfg, cid, params, grid, grid_total) -> dict:
    """One validated set (on the full grid, with the admissibility checks) and its score on the scoring grid."""
    return _task(base_cfg, cid, params, grid, DURATION, True) | {"grid_total": grid_total}


def rescore(result: dict) -> dict:
    """The result with its claims re-scored from its stored rows by the current
    :func:`claims.score_claims` (so a results file stays comparable when the
    scoring is refined)."""
    if "rows" not in result:
        return result
    sc = score_claims(result["rows"])
    return dict(
        result,
        total=total(sc),
        scores={k: v.score for k, v in sc.items()},
        details={k: v.detail for k, v in sc.items()},
    )


def rank(results: list[dict], require_admissible: bool = False) -> list[dict]:
    """Best first by total score (re-scored), then by id for determinism; with
    ``require_admissible``, sets that fail :func:`admissible` come after all that pass."""

    def key(r):
        return (bool(require_admissible and not admissible(r)), -r.get("total", -1.0), r.get("id", ""))

    return sorted([rescore(r) for r in results if "error" not in r], key=key)


def run_search(
    base_cfg,
    out: str | Path,
    stage: str = "random",
    n: int = 100,
    seed: int = 0,
    jobs: int | Backend = 1,
    top: int = 5,
    width: float = 0.25,
    omegas=SCORE_OMEGAS,
    duration: float = DURATION,
    progress: bool = False,
    from_admissible: bool = False,
) -> list[dict]:
    """Evaluate one stage's candidates (skipping those already done); returns all results ranked."""
    if stage not in ("random", "refine"):
        raise SweepError(f"stage = {stage!r}: allowed: random or refine")
    if not (isinstance(n, int) and n >= 1):
        raise SweepError(f"n = {n!r}: allowed: an integer >= 1")
    if not isinstance(jobs, Backend) and not (isinstance(jobs, int) and jobs >= 1):
        raise SweepError(f"jobs = {jobs!r}: allowed: an integer >= 1 or a Backend")
    if not (duration > 0):
        raise SweepError(f"duration = {duration!r}: allowed: > 0 s")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res_path = out / "results.jsonl"
    meta_path = out / "search.json"
    meta = {
        "omegas": list(omegas),
        "duration": duration,
        "space": [space_record(d) for d in SPACE],
        "base_config": base_cfg.source,
        "config_sha256": config_identity(base_cfg)[0],
    }
    if meta_path.exists():
        have = json.loads(meta_path.read_text())
        if (
            have.get("omegas") != meta["omegas"]
            or have.get("duration") != meta["duration"]
            or have.get("space") != meta["space"]
            # results of two configurations were ranked together (a folder of an older version has no hash)
            or have.get("config_sha256", meta["config_sha256"]) != meta["config_sha256"]
        ):
            raise SweepError(
                f"calibration folder '{out}' holds a search with other frequencies, duration, "
                f"parameter box or configuration (--config/--set); use another out"
            )
    else:
        meta_path.write_text(json.dumps(meta, indent=1))
    done = {r["id"] for r in read_jsonl(res_path) if "id" in r}
    if stage == "random":
        cands = candidates_random(n, seed)
    else:
        if from_admissible:
            # around the admissible sets of the validation stage
            val = [r for r in rank(read_jsonl(out / "validated.jsonl"), require_admissible=True) if admissible(r)]
            best = [r["params"] for r in val[:top]]
        else:
            best = [r["params"] for r in rank(read_jsonl(res_path))[:top]]
        if not best:
            raise SweepError(f"stage refine needs results in '{res_path}'; run stage random first")
        cands = candidates_refine(best, n, seed, width)
    todo = [(cid, p) for cid, p in cands if cid not in done]
    # results are appended as they complete (in candidate order when jobs == 1)
    append_results(
        res_path,
        _task,
        [(base_cfg, cid, p, omegas, duration) for cid, p in todo],
        jobs=jobs,
        total=len(cands),
        desc=f"calibrate {stage}",
        progress=progress,
        postfix=lambda r: f"score {r.get('total', -1):.2f}",
    )
    ranked = rank(read_jsonl(res_path))
    if ranked:
        write_best(ranked[0], out)
    return ranked


def validate_top(
    base_cfg, out: str | Path, top: int = 5, jobs: int | Backend = 1, progress: bool = False
) -> list[dict]:
    """Re-evaluate the ``top`` best sets of the search on the full grid of
    Figure 6.3 (ω = 1..60 rad/s, step 1, 5 s), where the claims' bands are
    sampled at every rad/s: the scoring grid is coarse, and a set can be lucky
    on it.  Each is also run through the section 4.3 drop.  Results go to
    ``OUT/validated.jsonl`` (skipping sets already there); the best validated
    set that is :func:`admissible` to ``OUT/best.json``."""
    out = Path(out)
    if not (isinstance(top, int) and top >= 1):
        raise SweepError(f"top = {top!r}: allowed: an integer >= 1")
    ranked = rank(read_jsonl(out / "results.jsonl"))
    if not ranked:
        raise SweepError(f"stage validate needs results in '{out / 'results.jsonl'}'")
    path = out / "validated.jsonl"
    done = {r["id"] for r in read_jsonl(path)}
    todo = [(r["id"], r["params"]) for r in ranked[:top] if r["id"] not in done]
    grid = omega_grid()  # the full grid of Figure 6.3
    grid_total: dict = {}
    for r in ranked:
        grid_total.setdefault(r["id"], r["total"])  # the best-ranked result of an id, as ever
    # results are appended as they complete (in rank order when jobs == 1)
    append_results(
        path,
        _validate_task,
        [(base_cfg, cid, p, grid, grid_total[cid]) for cid, p in todo],
        jobs=jobs,
        total=len(todo),
        desc="calibrate validate",
        progress=progress,
    )
    # sets validated before a check was added get it now (cheap: drop runs only)
    stored = read_jsonl(path)
    if any("estimator_follows" not in r for r in stored):
        for r in stored:
            if "estimator_follows" not in r and "error" not in r:
                r["estimator_follows"] = estimator_follows(base_cfg, r["params"])
        path.write_text("".join(json.dumps(json_safe(r)) + "\n" for r in stored))
    val = rank(stored, require_admissible=True)
    if val:
        write_best(val[0], out)
    return val


def write_best(best: dict, out: Path) -> None:
    """``out/best.json`` and ``out/best_overrides.txt`` (one ``key=value`` a line, for ``--set``)."""
    (out / "best.json").write_text(json.dumps(best, indent=1))
    lines = [f"{k}={v:.6g}" for k, v in best["params"].items()]
    (out / "best_overrides.txt").write_text("\n".join(lines) + "\n")
