"""The front search's results per structural reading of eq 5.10 (:mod:`.front_readings`).

:func:`by_reading` answers, for each reading a search drew: how many sets
it evaluated and how many held the pen through band (a); the most claims
one set reproduces together and the best set by the stated rule (its
claim vector and total on the scoring grid); which claim pairs exclude
each other (never both reproduced, >= 0.75; never both at least partly,
>= 0.25); and where the held sets' q_max peaks (claim (b)'s band).
"""

from __future__ import annotations

import math

from pen_lab.core.experiments.claims import PARTLY, PEAK_BAND, REPRODUCED
from pen_lab.core.experiments.front_rank import claim_pairs, claim_score, rule_key
from pen_lab.core.experiments.front_readings import LITERAL, READINGS
from pen_lab.core.experiments.front_space import CLAIM_KEYS

__all__ = ["reading_of", "exclusive_pairs", "peak_omega", "by_reading"]


def reading_of(r: dict) -> str:
    """A result's reading (results from before the readings: ``literal``)."""
    return str(r.get("reading") or LITERAL)


def exclusive_pairs(pairs: dict) -> list[str]:
    """The claim pairs no set reaches together although each is reached by some set (:func:`.claim_pairs`)."""
    single, both = pairs["single"], pairs["pairs"]
    return [ab for ab, n in both.items() if n == 0 and single[ab[0]] > 0 and single[ab[1]] > 0]


def peak_omega(r: dict) -> float | None:
    """ω [rad/s] of the largest q_max among the frequencies where the pen stayed held (None: none held)."""
    best_w, best_q = None, -math.inf
    for row in r.get("rows") or []:
        q = row.get("q_max")
        if row.get("pen_lost") or row.get("fault") or q is None or not math.isfinite(float(q)):
            continue
        if float(q) > best_q:
            best_w, best_q = float(row["omega"]), float(q)
    return best_w


def _vector(r: dict) -> dict:
    return {k: round(claim_score(r.get("scores", {}), k), 3) for k in CLAIM_KEYS}


def _one(rs: list[dict]) -> dict:
    ok = [r for r in rs if "scores" in r]
    held = [r for r in ok if r.get("rejected_at") is None]
    pairs = claim_pairs(ok)
    pairs_partly = claim_pairs(ok, level=PARTLY)
    best = min(ok, key=rule_key) if ok else None
    peaks = [w for w in (peak_omega(r) for r in held) if w is not None]
    lo, hi = PEAK_BAND
    out = {
        "evaluated": len(ok),
        "errors": len(rs) - len(ok),
        "held_through_band_a": len(held),
        "best_together": pairs["best_together"],
        "best_together_partly": pairs_partly["best_together"],
        "single": pairs["single"],
        "exclusive_pairs": exclusive_pairs(pairs),
        "exclusive_pairs_partly": exclusive_pairs(pairs_partly),
        "best_total": max((float(r.get("total", 0.0)) for r in ok), default=0.0),
        "best": None,
        "held_peak_in_band": sum(lo <= w <= hi for w in peaks),
        "held_peak_range": [min(peaks), max(peaks)] if peaks else None,
        "wall_s_total": float(sum(float(r.get("wall_s") or 0.0) for r in rs)),
    }
    if best is not None:
        out["best"] = {
            "id": best["id"],
            "kind": best.get("kind"),
            "n_fitted": best.get("n_fitted"),
            "total": float(best.get("total", 0.0)),
            "reproduced": sum(v >= REPRODUCED for v in _vector(best).values()),
            "scores": _vector(best),
            "values": best.get("values"),
            "rejected_at": best.get("rejected_at"),
            "peak_omega": peak_omega(best),
        }
    return out


def by_reading(results: list[dict]) -> dict:
    """Per reading (in :data:`.READINGS` order; only the readings present): :func:`_one`'s summary.

    The predictive controller's sets have no reading and are left out (they
    are the ``by_kind`` counts of the whole search); so the literal reading
    here is the study controller's eq 5.10 as written.
    """
    study = [r for r in results if r.get("kind", "study") == "study"]
    return {
        name: _one([r for r in study if reading_of(r) == name])
        for name in READINGS
        if any(reading_of(r) == name for r in study)
    }
