"""The study's claims about its frequency response (section 6), as numbers.

Each claim of issue 5 / study section 6 is scored in [0, 1] from a sweep's
rows (:func:`pen_lab.core.experiments.sweep.evaluate`), so that a calibration can
count how many of them a parameter set reproduces:

(a) the pen oscillates, q_max > θ_max, from about 4 to 25 rad/s (§6.2);
(b) q_max peaks near 19 rad/s, inside eq 6.6's band 18.3-22.7 rad/s (§6.1-6.2);
(c) the pen escapes above about 25 rad/s (§6.2, the black crosses);
    (b) and (c) are weighted by the fraction of 4-25 rad/s where the pen is held:
    a grasp that loses the pen everywhere has neither a resonance nor a threshold;
(d) it is held again from about 45 to 58 rad/s, with θ_max > q_max (§6.2);
(e) period doubling at 58 rad/s (§6.3, Figures 6.5-6.6): 1 for period 2 by the
    plain or the drift-tolerant Poincaré test (:mod:`.period`), 0.5 for an even
    period or a motion mostly at ω/2 (:data:`SUBHARMONIC_MIN`) that is not a
    clean period 2;
(f) square-shaped q–q̇ portraits from 4 to 20 rad/s (§6.3, Figure 6.4).

A claim counts as reproduced at score >= 0.75, partly at >= 0.25.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CLAIMS",
    "BAND_OSCILLATES",
    "BAND_ESCAPES",
    "BAND_HELD_AGAIN",
    "PEAK_BAND",
    "PORTRAIT_OMEGAS",
    "DOUBLING_OMEGA",
    "OSC_MARGIN",
    "SQUARE_MIN",
    "SUBHARMONIC_MIN",
    "SCORE_OMEGAS",
    "REPRODUCED",
    "PARTLY",
    "ClaimScore",
    "score_claims",
    "doubling_at",
    "total",
]

CLAIMS = {
    "a": "pen oscillates (q_max > θ_max) from about 4 to 25 rad/s",
    "b": "q_max peaks near 19 rad/s, inside eq 6.6's band (18.3-22.7 rad/s)",
    "c": "pen escapes the grasp above about 25 rad/s",
    "d": "held again from about 45 to 58 rad/s, with θ_max > q_max",
    "e": "period doubling at 58 rad/s",
    "f": "square-shaped q–q̇ portraits from 4 to 20 rad/s",
}
#: bands of the claims [rad/s]; the edges are "about", so a point or two inside is left out
BAND_OSCILLATES = (4.0, 25.0)
BAND_ESCAPES = (27.0, 44.0)
BAND_HELD_AGAIN = (46.0, 58.0)
PEAK_BAND = (17.0, 23.0)  # "near 19", eq 6.6's 18.3-22.7 widened by the 1 rad/s grid step
PORTRAIT_OMEGAS = (4.0, 12.0, 20.0)
DOUBLING_OMEGA = 58.0
#: the pen moves mostly at ω/2 when its ω/2 amplitude is at least this times its ω amplitude
SUBHARMONIC_MIN = 1.0
#: q_max must exceed θ_max by this factor to count as oscillating relative to the hand
OSC_MARGIN = 1.05
#: a q–q̇ loop is "square" above this squareness (an ellipse, i.e. a sinusoid, gives π/4 = 0.785)
SQUARE_MIN = 0.85
#: every frequency a calibration run needs to score all claims
SCORE_OMEGAS = (
    2.0,
    4.0,
    8.0,
    12.0,
    16.0,
    19.0,
    20.0,
    22.0,
    25.0,
    28.0,
    32.0,
    36.0,
    40.0,
    44.0,
    46.0,
    50.0,
    52.0,
    55.0,
    58.0,
)
REPRODUCED, PARTLY = 0.75, 0.25


def _held(r) -> bool:
    return not (r.get("pen_lost") or r.get("fault"))


def _val(r, key) -> float:
    v = r.get(key)
    return float("nan") if v is None else float(v)


@dataclass
class ClaimScore:
    """The score of one claim in [0, 1] (NaN: not tested) and what it was computed from."""

    key: str
    score: float
    detail: str

    @property
    def verdict(self) -> str:
        """``reproduced``, ``partly``, ``not`` or ``not tested``."""
        if not math.isfinite(self.score):
            return "not tested"
        return "reproduced" if self.score >= REPRODUCED else ("partly" if self.score >= PARTLY else "not")


def _period_of(per) -> tuple[str, int | None]:
    """(label, period) of a row's period entry: a :class:`.period.PeriodResult` dict, or its label alone."""
    if per is None:
        return "?", None
    if isinstance(per, str):  # compact rows hold the label only
        return per, (int(per.split("-")[1]) if per.startswith("period-") else None)
    return str(per.get("label", per.get("category", "?"))), per.get("period")


def doubling_at(r) -> tuple[float, str]:
    """Claim (e)'s test at one row: 1 for period 2 (plain or drift-tolerant Poincaré test), 0.5 for
    an even period or a motion mostly at ω/2 that is not a clean period 2, 0 otherwise or lost."""
    w = float(r["omega"])
    if not _held(r):
        return 0.0, f"pen lost at {w:g} rad/s"
    label, p = _period_of(r.get("period"))
    label_d, p_d = _period_of(r.get("period_drift"))
    ratio = _val(r, "subharmonic_ratio")
    if p == 2 or p_d == 2:
        s = 1.0
    elif (p is not None and p % 2 == 0) or (p_d is not None and p_d % 2 == 0) or ratio >= SUBHARMONIC_MIN:
        # mostly at ω/2 (or an even period) but not a clean period 2: partly
        s = 0.5
    else:
        s = 0.0
    return s, f"Poincaré section at {w:g} rad/s: {label} (drift-tolerant: {label_d}); ω/2 : ω amplitude {ratio:.2f}"


def score_claims(rows) -> dict[str, ClaimScore]:
    """Score claims (a)-(f) from sweep rows (dicts with omega, q_max, theta_max,
    pen_lost, period, squareness).  A claim whose frequencies are absent scores NaN."""
    by = {float(r["omega"]): r for r in rows}
    w_all = np.array(sorted(by))
    out: dict[str, ClaimScore] = {}

    def band(lo, hi):
        return [by[w] for w in w_all if lo <= w <= hi]

    # (a)
    pts = band(*BAND_OSCILLATES)
    if pts:
        ok = [r for r in pts if _held(r) and _val(r, "q_max") > OSC_MARGIN * _val(r, "theta_max")]
        out["a"] = ClaimScore(
            "a",
            len(ok) / len(pts),
            f"{len(ok)}/{len(pts)} frequencies in {BAND_OSCILLATES[0]:g}-{BAND_OSCILLATES[1]:g} "
            f"held with q_max > {OSC_MARGIN:g} θ_max",
        )
    else:
        out["a"] = ClaimScore("a", math.nan, "no frequency in the band")
    # the pen must be held through the oscillation band for a peak there (b) or an
    # escape above it (c) to mean what the study means: a pen lost at every frequency
    # has no resonance and does not "become unstable above 25 rad/s"
    osc = band(*BAND_OSCILLATES)
    held_frac = (sum(_held(r) for r in osc) / len(osc)) if osc else 0.0
    # (b)
    cand = [r for r in band(1.0, 30.0) if _held(r) and math.isfinite(_val(r, "q_max"))]
    if cand:
        best = max(cand, key=lambda r: _val(r, "q_max"))
        wp = float(best["omega"])
        if PEAK_BAND[0] <= wp <= PEAK_BAND[1]:
            s = 1.0
        else:
            # a peak outside the band is at best "partly": the claim is where it is
            dist = min(abs(wp - PEAK_BAND[0]), abs(wp - PEAK_BAND[1]))
            s = min(0.7, max(0.0, 1.0 - dist / 8.0))
        out["b"] = ClaimScore(
            "b",
            s * held_frac,
            f"q_max peak among held points at {wp:g} rad/s ({_val(best, 'q_max'):.2f} rad); "
            f"held at {held_frac:.0%} of {BAND_OSCILLATES[0]:g}-{BAND_OSCILLATES[1]:g} rad/s",
        )
    else:
        out["b"] = ClaimScore("b", 0.0 if band(1.0, 30.0) else math.nan, "no held point at or below 30 rad/s")
    # (c)
    pts = band(*BAND_ESCAPES)
    if pts:
        lost = [r for r in pts if not _held(r)]
        out["c"] = ClaimScore(
            "c",
            len(lost) / len(pts) * held_frac,
            f"pen lost at {len(lost)}/{len(pts)} frequencies in "
            f"{BAND_ESCAPES[0]:g}-{BAND_ESCAPES[1]:g}, held at {held_frac:.0%} of "
            f"{BAND_OSCILLATES[0]:g}-{BAND_OSCILLATES[1]:g} rad/s",
        )
    else:
        out["c"] = ClaimScore("c", math.nan, "no frequency in the band")
    # (d)
    pts = band(*BAND_HELD_AGAIN)
    if pts:
        ok = [r for r in pts if _held(r) and _val(r, "theta_max") > _val(r, "q_max")]
        out["d"] = ClaimScore(
            "d",
            len(ok) / len(pts),
            f"{len(ok)}/{len(pts)} frequencies in {BAND_HELD_AGAIN[0]:g}-{BAND_HELD_AGAIN[1]:g} "
            f"held with θ_max > q_max",
        )
    else:
        out["d"] = ClaimScore("d", math.nan, "no frequency in the band")
    # (e)
    r = by.get(DOUBLING_OMEGA)
    if r is None:
        out["e"] = ClaimScore("e", math.nan, f"{DOUBLING_OMEGA:g} rad/s not run")
    else:
        s, detail = doubling_at(r)
        out["e"] = ClaimScore("e", s, detail)
    # (f)
    pts = [by[w] for w in PORTRAIT_OMEGAS if w in by]
    if pts:
        sq = [_val(r, "squareness") if _held(r) else float("nan") for r in pts]
        ok = [s for s in sq if math.isfinite(s) and s >= SQUARE_MIN]
        # a held point without a squareness ran less than one forcing period (a --quick report): not "lost"
        txt = ", ".join(
            f"{float(r['omega']):g}: {f'{s:.2f}' if math.isfinite(s) else 'lost' if not _held(r) else 'n/a (too short)'}"
            for r, s in zip(pts, sq)
        )
        out["f"] = ClaimScore(
            "f",
            len(ok) / len(pts),
            f"squareness (loop area / bounding box; ellipse 0.79) at {txt}; square >= {SQUARE_MIN:g}",
        )
    else:
        out["f"] = ClaimScore("f", math.nan, "no portrait frequency run")
    return out


def total(scores: dict[str, ClaimScore]) -> float:
    """Sum of the claim scores (NaN counts 0): 0..6."""
    return float(sum(s.score for s in scores.values() if math.isfinite(s.score)))
