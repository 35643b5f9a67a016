"""Claim (e), period doubling, read two ways: at the single point 58 rad/s and over the band 45-58 rad/s.

Section 6.3 shows period doubling at 58 rad/s (Figure 6.6); section 7.1 says
"at 45 to 58 rad/s, the phenomenon of period doubling can be observed".
:func:`.claims.score_claims` scores the single point (the reading every
calibration counts); :func:`doubling_readings` adds the band, each point by the
same test (:func:`.claims.doubling_at`), the score the fraction of credit over
the band's points.  Both readings name the observation window their period
classes come from; the report counts the stricter (the lower) of the two.
"""

from __future__ import annotations

import math

from pen_lab.core.experiments.claims import DOUBLING_OMEGA, ClaimScore, doubling_at

__all__ = ["BAND_DOUBLING", "score_doubling_band", "doubling_readings", "strict_total"]

#: section 7.1's band of period doubling [rad/s]
BAND_DOUBLING = (45.0, 58.0)


def score_doubling_band(rows, window: str) -> ClaimScore:
    """(e) over :data:`BAND_DOUBLING`: the mean of :func:`.claims.doubling_at` over the band's rows
    (NaN when none was run); ``window`` says where the period classes were read."""
    pts = sorted(
        (r for r in rows if BAND_DOUBLING[0] <= float(r["omega"]) <= BAND_DOUBLING[1]), key=lambda r: r["omega"]
    )
    if not pts:
        return ClaimScore("e", math.nan, f"no frequency in {BAND_DOUBLING[0]:g}-{BAND_DOUBLING[1]:g} rad/s")
    scores = [(float(r["omega"]), doubling_at(r)[0]) for r in pts]
    full = [w for w, s in scores if s >= 1.0]
    half = [w for w, s in scores if 0.0 < s < 1.0]
    detail = (
        f"{len(full)} of {len(pts)} frequencies in {BAND_DOUBLING[0]:g}-{BAND_DOUBLING[1]:g} rad/s period 2"
        f"{' (' + ', '.join(f'{w:g}' for w in full) + ')' if full else ''}, {len(half)} partly; window: {window}"
    )
    return ClaimScore("e", sum(s for _, s in scores) / len(scores), detail)


def doubling_readings(rows, window: str) -> dict:
    """Both readings of (e) from the same rows: ``point`` (58 rad/s), ``band`` (45-58) and
    ``counted`` (the name of the lower one; the point on a tie), each score with its detail and window."""
    r58 = next((r for r in rows if float(r["omega"]) == DOUBLING_OMEGA), None)
    if r58 is None:
        point = ClaimScore("e", math.nan, f"{DOUBLING_OMEGA:g} rad/s not run")
    else:
        s, detail = doubling_at(r58)
        point = ClaimScore("e", s, f"{detail}; window: {window}")
    band = score_doubling_band(rows, window)
    ps = point.score if math.isfinite(point.score) else 0.0
    bs = band.score if math.isfinite(band.score) else 0.0
    counted = "band" if bs < ps else "point"
    return {
        "window": window,
        "point": {"score": point.score, "verdict": point.verdict, "detail": point.detail},
        "band": {"score": band.score, "verdict": band.verdict, "detail": band.detail},
        "counted": counted,
        "counted_score": min(ps, bs),
    }


def strict_total(total_point: float, readings: dict) -> float:
    """The claims' total with (e) counted by its stricter reading (``total_point`` counts the point)."""
    point = readings["point"]["score"]
    return total_point - (point if math.isfinite(point) else 0.0) + readings["counted_score"]


def markdown_lines(summary: dict) -> list[str]:
    """The report's total with (e) read both ways (``summary`` holds ``claim_e_readings`` and ``total_strict``)."""
    er = summary["claim_e_readings"]
    steady = er["steady"]
    L = [
        f"\nTotal: **{summary['total_strict']:.2f} / 6**, (e) counted by its stricter reading "
        f"(the {steady['counted']}); with (e) at 58 rad/s alone {summary['total']:.2f} / 6 "
        f"(imposed wrist: {summary['total_imposed_wrist']:.2f} / 6).\n",
        "Claim (e) read two ways (section 6.3 shows 58 rad/s; section 7.1 says 45 to 58 rad/s):\n",
        "| window | at 58 rad/s | over 45-58 rad/s |",
        "| --- | --- | --- |",
    ]
    for reading in (er["study"], steady):
        p, b = reading["point"], reading["band"]
        L.append(
            f"| {reading['window']} | {p['verdict']} ({p['score']:.2f}): {p['detail'].split('; window')[0]} | "
            f"{b['verdict']} ({b['score']:.2f}): {b['detail'].split('; window')[0]} |"
        )
    L.append("")
    return L
