"""The Pareto front of the calibration's results and the rule that picks one set from it.

Every claim's score is its own objective (maximised), and so is minus the
number of fitted parameters; :func:`pareto_front` keeps the results no other
beats on all at once, :func:`claim_pairs` counts which claims hold together,
and :func:`rule_key` / :func:`choose_default` state the choice of the default.
"""

from __future__ import annotations

import math

import numpy as np

from pen_lab.core.experiments.claims import PARTLY, REPRODUCED
from pen_lab.core.experiments.front_space import CLAIM_KEYS

__all__ = ["claim_score", "objectives_of", "pareto_front", "claim_pairs", "rule_key", "rank_robust", "choose_default"]


def claim_score(scores: dict, key: str) -> float:
    """One claim's score from a stored result: NaN (not run) and null (NaN in JSON) count 0."""
    v = scores.get(key)
    v = 0.0 if v is None else float(v)
    return v if math.isfinite(v) else 0.0


def objectives_of(result: dict, robust: bool = False) -> np.ndarray:
    """The objective vector of a result, every entry *maximised*.

    Claims (a)-(f) (NaN counts 0), then −n_fitted; with ``robust``, also the
    robustness measures of :func:`robustness` (claims kept under ±10 %, pen
    kept over 15 s, delay margin in ms).
    """
    sc = result.get("scores", {})
    v = [claim_score(sc, k) for k in CLAIM_KEYS]
    v.append(-float(result.get("n_fitted", 0)))
    if robust:
        rb = result.get("robust", {})
        v += [
            float(rb.get("perturbation_kept", 0.0)),
            float(rb.get("long_run_kept", 0.0)),
            float(rb.get("delay_margin_ms") or 0.0),
        ]
    return np.asarray(v, dtype=float)


def pareto_front(results: list[dict], robust: bool = False) -> list[dict]:
    """The non-dominated results (no other is at least as good on every objective and better on one).

    Duplicates in objective space are all kept (they tie); order: by total
    score, then fewer fitted parameters, then id.
    """
    ok = [r for r in results if "error" not in r and "scores" in r]
    if not ok:
        return []
    f = np.vstack([objectives_of(r, robust) for r in ok])
    keep = np.ones(len(ok), dtype=bool)
    for i in range(len(ok)):
        if not keep[i]:
            continue
        ge = np.all(f >= f[i], axis=1)
        gt = np.any(f > f[i], axis=1)
        if np.any(ge & gt):
            keep[i] = False
    front = [r for r, k in zip(ok, keep) if k]
    return sorted(front, key=lambda r: (-float(r.get("total", 0.0)), int(r.get("n_fitted", 0)), str(r.get("id"))))


def claim_pairs(results: list[dict], level: float = REPRODUCED) -> dict:
    """Which claims hold together: for each pair, how many sets reach ``level`` on both.

    Returns ``{"single": {claim: count}, "pairs": {"ab": count, ...},
    "best_together": max number of claims reproduced by one set, "sets": n}``;
    a pair with count 0 while both claims are reached separately is a pair
    that no evaluated set reconciles.
    """
    ok = [r for r in results if "scores" in r]
    hit = {k: np.array([claim_score(r["scores"], k) >= level for r in ok], dtype=bool) for k in CLAIM_KEYS}
    single = {k: int(v.sum()) for k, v in hit.items()}
    pairs = {}
    for i, a in enumerate(CLAIM_KEYS):
        for b in CLAIM_KEYS[i + 1 :]:
            pairs[a + b] = int((hit[a] & hit[b]).sum())
    n_rep = np.sum(np.vstack([hit[k] for k in CLAIM_KEYS]), axis=0) if ok else np.zeros(0)
    return {
        "level": level,
        "sets": len(ok),
        "single": single,
        "pairs": pairs,
        "best_together": int(n_rep.max()) if n_rep.size else 0,
        "histogram": {int(k): int((n_rep == k).sum()) for k in range(len(CLAIM_KEYS) + 1)},
    }


def rule_key(r: dict, scores: dict | None = None, score_total: float | None = None) -> tuple:
    """The stated rule's sort key (smaller first): the most claims *reproduced* (score >= 0.75), then
    the most *partly* (>= 0.25), then the largest ``perturbation_kept``, then ``long_run_kept``,
    then fewer fitted parameters, then the total score.  ``scores``/``score_total`` replace the
    result's own (the strict check's, :mod:`.front_check`)."""
    sc = r.get("scores", {}) if scores is None else scores
    rep = sum(claim_score(sc, k) >= REPRODUCED for k in CLAIM_KEYS)
    part = sum(claim_score(sc, k) >= PARTLY for k in CLAIM_KEYS)
    rb = r.get("robust") or {}
    return (
        -rep,
        -part,
        -float(rb.get("perturbation_kept", 0.0)),
        -float(rb.get("long_run_kept", 0.0)),
        int(r.get("n_fitted", 0)),
        -float(r.get("total", 0.0) if score_total is None else score_total),
        str(r["id"]),
    )


def rank_robust(robust_results: list[dict]) -> list[dict]:
    """The robust front (non-dominated on the claims, fitted count and robustness together),
    best first by :func:`rule_key`."""
    front = pareto_front([r for r in robust_results if "robust" in r], robust=True)
    return sorted(front, key=rule_key)


def choose_default(robust_results: list[dict]) -> dict | None:
    """The set the stated rule picks from the robust front on the scoring grid (:func:`rule_key`).

    Reproduced claims count first because they are what the study asserts;
    robustness next because a claim that a 10 % change undoes is not a
    property of the hand.  The committed default is this rule applied after
    the strict check (:func:`.front_check.choose_checked`)."""
    ranked = rank_robust(robust_results)
    return ranked[0] if ranked else None
