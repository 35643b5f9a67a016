"""report.md's section on the multi-objective calibration: the front, the claim pairs, predicted against fitted.

Renders ``front_summary.json`` (:func:`.front_summary.export_front`); runs nothing.
"""

from __future__ import annotations

import math

from pen_lab.core.experiments.admissibility import strict_admissible
from pen_lab.core.experiments.claims import CLAIMS, PARTLY, REPRODUCED
from pen_lab.core.experiments.front import CLAIM_KEYS, FRONT_SPACE

__all__ = [
    "READINGS_SEARCHES",
    "render_front",
    "render_readings",
    "render_readings_predicted",
    "render_readings_search",
]

#: the columns of the predicted/fitted table: (id prefix, heading)
COLUMNS = (
    ("nominal-study", "predicted, study controller"),
    ("nominal-predictive", "predicted, predictive controller"),
    ("study-literal", "study's K_T = 10, D_T = 0"),
    ("round1-default", "fitted, round 1 (single score)"),
    ("collocated-wrist", "collocated wrist servo, ω_w = 29 rad/s, ζ = 0.4"),
)

#: how the report names a reading (:mod:`.front_readings`)
READING_NAMES = {
    "literal": "literal (q̂ fed back, eq 5.10 as written)",
    "collocated": "collocated (wrist servo on θ̂)",
    "blend": "blend (w q̂ + (1 - w) θ̂)",
    "literal-continuous": "literal, continuous rate",
    "collocated-continuous": "collocated, continuous rate",
    "blend-continuous": "blend, continuous rate",
    "servo": "servo (collocated, searched by ω_w and ζ)",
}


def _pairs(ps) -> str:
    return ", ".join(f"({p[0]})+({p[1]})" for p in ps) if ps else "none"


def render_readings(by_reading: dict) -> list[str]:
    """The per-reading table of the search (``front_summary.json``'s ``by_reading``)."""
    if not by_reading:
        return []
    L = [
        "**Per reading of eq 5.10** (the study controller's sets; a non-literal reading counts as one fitted "
        "parameter, the blend's weight as one more).  *Together*: the most claims one set reproduces "
        f"(>= {REPRODUCED:g}; in brackets at least partly, >= {PARTLY:g}); *best*: the set the rule ranks first "
        "on the scoring grid, its claim vector and total; *exclusive*: pairs each reproduced by some set but "
        "never both by one; *peak*: of the sets that held the pen through 4-25 rad/s, how many peak in "
        "claim (b)'s band, and the range of their peak frequencies.\n",
        "| reading | sets | held 4-25 | together | best set | (a) (b) (c) (d) (e) (f) | total | fitted "
        "| exclusive (reproduced) | exclusive (partly) | peak in band, range |",
        "| --- |" + " --- |" * 10,
    ]
    for name, s in by_reading.items():
        b = s.get("best") or {}
        vec = " ".join(f"{float(v):.2f}" for v in (b.get("scores") or {}).values()) or "-"
        rng = s.get("held_peak_range")
        peak = f"{s.get('held_peak_in_band', 0)}, " + (f"{rng[0]:g}-{rng[1]:g} rad/s" if rng else "none held")
        L.append(
            f"| {READING_NAMES.get(name, name)} | {s['evaluated']} | {s['held_through_band_a']} | "
            f"{s['best_together']} ({s['best_together_partly']}) | `{b.get('id', '-')}` | {vec} | "
            f"{float(b.get('total', 0.0)):.2f} | {b.get('n_fitted', '-')} | {_pairs(s['exclusive_pairs'])} | "
            f"{_pairs(s['exclusive_pairs_partly'])} | {peak} |"
        )
    L.append("")
    return L


def _cell(scores: dict | None, k: str) -> str:
    if scores is None:
        return "-"
    v = scores.get(k)
    if v is None or not math.isfinite(float(v)):
        return "not run"
    v = float(v)
    tag = "✔" if v >= REPRODUCED else ("~" if v >= PARTLY else "✘")
    return f"{v:.2f} {tag}"


def _robust_cells(r: dict | None) -> list[str]:
    rb = (r or {}).get("robust") or {}
    if not rb:
        return ["-", "-", "-"]
    dm = rb.get("delay_margin_ms")
    return [
        f"{rb.get('perturbation_kept', 0.0):.0%}",
        f"{rb.get('long_run_kept', 0.0):.0%}",
        "lost without delay" if dm is None else f"{dm:g} ms",
    ]


#: the admissibility screen's first failed check (``failed`` of admissible.jsonl), as the report says it
FAILURE_NAMES = {
    "drop": "the section 4.3 drop not at rest by 0.6 s",
    "centred": "the pen centre more than 5 mm off the wrist axis at 19 rad/s",
    "estimator": "eq 4.3's q̈ estimate not following in the drop",
    "delay": "the pen lost with one 10 ms command delay",
    "low": "the pen lost at 1-3 rad/s",
    "config": "not a valid configuration",
}


def _admissible(st: dict) -> str:
    """✔, or the checks a strict-checked set fails (drop, centred, estimator, delay, 1-3 rad/s; the last read
    from the full grid's lost frequencies for a row written before that check, :func:`strict_admissible`)."""
    a = st.get("admissibility")
    if not a:
        return "-"
    if strict_admissible(st):
        return "✔"
    if a.get("admissible"):
        return "✘ lost at 1-3 rad/s"
    failed = []
    if not a.get("centred"):
        failed.append("not centred")
    if a.get("drop_rest_s") is None:
        failed.append("drop not at rest")
    if not a.get("estimator_follows"):
        failed.append("estimator")
    if not a.get("held_with_delay"):
        failed.append("lost with 10 ms delay")
    if a.get("held_low") is False:
        failed.append("lost at 1-3 rad/s")
    return "✘ " + ", ".join(failed or ["drop at rest too late"])


def _omegas(ws) -> str:
    if not ws:
        return "none"
    ws = [float(w) for w in ws]
    return f"{len(ws)}: {min(ws):g}-{max(ws):g}" if len(ws) > 3 else ", ".join(f"{w:g}" for w in ws)


def render_front(front: dict, summary: dict) -> str:
    """The Markdown section."""
    L = ["## The claims at scale: a Pareto front\n"]
    kinds = front.get("by_kind", {})
    L.append(
        f"Search: `{front.get('command', '?')}`.  {front['evaluated']} distinct parameter sets "
        f"({kinds.get('study', 0)} with the study's controller, {kinds.get('predictive', 0)} with the predictive one), "
        f"each scored on every claim separately on the scoring grid; {front['rejected']} were rejected at their first "
        f"lost pen in 4-25 rad/s (the study's hand holds it there), {front['held_through_band_a']} held it through "
        f"that band and ran every frequency.  The Pareto front (no set at least as good on every claim and on the "
        f"number of fitted parameters, and better on one) has {front['front_size']} sets.  Cost: "
        f"{front.get('wall_s_total', 0) / 3600:.2f} CPU-hours.\n"
    )
    L.append("![the front](front/front.png)\n")
    pairs = front["claim_pairs"]
    hist = pairs.get("histogram", {})
    L.append(
        f"**Which claims hold together.**  The most claims any one set reproduces (score >= {REPRODUCED:g}) is "
        f"**{pairs['best_together']} of 6** "
        f"({', '.join(f'{n} sets: {k}' for k, n in sorted(hist.items(), key=lambda kv: int(kv[0])) if int(k) > 0)}).  "
        f"Claims reproduced by at least one set: " + ", ".join(f"({k}) {n}" for k, n in pairs["single"].items()) + ".\n"
    )
    ex = front.get("exclusive_pairs") or []
    never = [k for k, n in pairs["single"].items() if n == 0]
    parts = []
    if ex:
        parts.append(
            "pairs that no set reproduces together although each is reproduced alone: "
            + ", ".join(f"({p[0]})+({p[1]})" for p in ex)
        )
    if never:
        parts.append("reproduced by no set at all: " + ", ".join(f"({k})" for k in never))
    if parts:
        L.append("**Which exclude each other (in this search).**  " + "; ".join(parts) + ".\n")
    pa = front.get("claim_pairs_admissible")
    if pa:
        fails = front.get("inadmissible_first_failure") or {}
        names = FAILURE_NAMES
        L.append(
            f"**What a default must also keep** (stage `front-admissible`, the round-1 calibration's admissibility, "
            f"`experiments/admissibility.py`): of the {front.get('screened', 0)} sets that held the pen through "
            f"4-25 rad/s, **{front.get('admissible', 0)} are admissible**; the others fail first at "
            + ", ".join(f"{names.get(k, k)} ({n})" for k, n in sorted(fails.items(), key=lambda kv: -kv[1]))
            + f".  Among the admissible sets the most claims reproduced together is **{pa['best_together']} of 6** "
            f"(reproduced by at least one admissible set: "
            + ", ".join(f"({k}) {n}" for k, n in pa["single"].items())
            + f"); their front has {front.get('front_admissible_size', 0)} sets.\n"
        )
    best = front.get("best_score_by_kind") or {}
    if best:
        L.append("Best score of each claim in the search, by controller:\n")
        L.append("| controller | " + " | ".join(f"({k})" for k in CLAIM_KEYS) + " |")
        L.append("| --- |" + " --- |" * len(CLAIM_KEYS))
        for kind, sc in best.items():
            L.append(f"| {kind} | " + " | ".join(f"{float(sc.get(k, 0.0)):.2f}" for k in CLAIM_KEYS) + " |")
        L.append("")
    L += render_readings(front.get("by_reading") or {})
    pred = {r["id"]: r for r in front.get("predicted") or []}
    chosen = front.get("chosen")
    L.append(
        "**Predicted against fitted.**  Each claim's score (✔ reproduced, ~ partly, ✘ not), all on the scoring "
        "grid, measured in full (no rejection).  *Predicted*: the study's numbers where it gives them "
        "(K_p,δ = 2630 N/m, δ_r = 8e-5 m, Table 1's masses and inertias), the rest at the documented values "
        "of docs/model.md (nothing fitted); the study's own K_T = 10 N m/rad, D_T = 0 read in SI is shown "
        "apart.  *Fitted*: the single-score calibration of round 1 and the set chosen from the front "
        "(the committed default).\n"
    )
    cols = [(pid, head, pred.get(pid)) for pid, head in COLUMNS if pid != "collocated-wrist" or pid in pred]
    by_reading = front.get("by_reading") or {}
    if len(by_reading) > 1:  # a search over readings: its best set of each, as searched (rejected sets: not run)
        cols += [
            (name, f"best of the search, {READING_NAMES.get(name, name)} (`{s['best']['id']}`)", s["best"])
            for name, s in by_reading.items()
            if s.get("best")
        ]
    if chosen:
        cols.append(("chosen", f"fitted, chosen from the front, the default ({chosen['id']})", chosen))
    L += _predicted_table(cols)
    L += _strict_table(front.get("checked") or [])
    grid = front.get("chosen_scoring_grid")
    if chosen:
        strict = chosen.get("strict") or {}
        L.append(
            f"**The set chosen from the front, the committed default**: `{chosen['id']}` ({chosen['kind']} "
            f"controller), by the rule: {chosen.get('rule', '')}.  Strict score "
            f"{float(strict.get('total', float('nan'))):.2f} / 6 (this report's claims table above is measured "
            "with it, since config/pen_hand.yaml holds it)."
            + (
                f"  The rule on the scoring grid alone would pick `{grid['id']}` "
                f"({float(grid['total']):.2f} / 6 there); the strict check above is why it is not the default."
                if grid and grid["id"] != chosen["id"]
                else ""
            )
            + "\n"
        )
        L.append("| parameter | value | nominal | |")
        L.append("| --- | --- | --- | --- |")
        vals = chosen.get("values") or {}
        for d in FRONT_SPACE:
            if chosen["kind"] not in d.keys:
                continue
            v = vals.get(d.name, d.nominal)
            L.append(
                f"| {d.symbol} `{d.keys[chosen['kind']]}` | {float(v):.4g} {d.unit} | {d.nominal:.4g} | "
                + ("fitted" if d.name in vals else "nominal")
                + " |"
            )
        L.append("")
    return "\n".join(L) + "\n"


def _predicted_table(cols: list[tuple]) -> list[str]:
    """The predicted/fitted table: a column per (key, heading, row); a row without scores shows "-"."""
    L = ["| claim | " + " | ".join(h for _, h, _ in cols) + " |", "| --- |" + " --- |" * len(cols)]
    for k in CLAIM_KEYS:
        L.append(f"| ({k}) {CLAIMS[k]} | " + " | ".join(_cell((r or {}).get("scores"), k) for _, _, r in cols) + " |")
    L.append("| fitted parameters | " + " | ".join(str((r or {}).get("n_fitted", "-")) for _, _, r in cols) + " |")
    for i, name in enumerate(
        ("claims kept under ±10 % changes", "pen kept over 15 s (of band (a) held in 5 s)", "delay margin at 19 rad/s")
    ):
        L.append(f"| {name} | " + " | ".join(_robust_cells(r)[i] for _, _, r in cols) + " |")
    L.append("")
    return L


#: the readings search's predicted columns, when measured (:func:`.front_space.predicted_candidates`): (id, heading)
READING_COLUMNS = (
    ("nominal-study", "predicted, literal"),
    ("nominal-study-collocated", "predicted, collocated"),
    ("nominal-study-blend", "predicted, blend (w = 0.5)"),
    ("nominal-study-servo", "predicted, servo (ω_w = 29 rad/s, ζ = 0.4)"),
    ("study-literal", "study's K_T = 10, D_T = 0 in N m/rad"),
    ("study-mm", "study's K_T = 10, D_T = 0 in N·mm/rad"),
    ("collocated-wrist", "collocated servo placed by hand"),
)


def render_readings_predicted(front: dict) -> list[str]:
    """A readings search's predicted/fitted table: the study's numbers under each reading it drew (only the
    structure chosen), its gains in either unit, the servo placed by hand, each reading's best set on the
    scoring grid, the search's own pick and the configured default; the columns that were measured."""
    named = {r["id"]: r for r in front.get("predicted") or []}
    robust = {r["id"]: r for r in front.get("robust") or []}
    cols = [(pid, head, named[pid]) for pid, head in READING_COLUMNS if pid in named]
    for name, s in (front.get("by_reading") or {}).items():
        b = s.get("best")
        if b:
            row = robust.get(b["id"], b)  # measured in full by the robust stage (--per-reading), else as searched
            cols.append((name, f"best of {name} (`{b['id']}`)", row))
    chosen = front.get("chosen")
    if chosen:
        cols.append(("chosen", f"the rule's pick here (`{chosen['id']}`)", chosen))
    if "configured" in named:
        cols.append(("configured", "the configured default", named["configured"]))
    if not cols:
        return []
    L = [
        "**Predicted against fitted, per reading.**  As the front's table above, on the scoring grid measured in "
        "full: *predicted, READING*: every parameter at its documented value with only eq 5.10's reading chosen "
        "(one fitted parameter, the structure); the study's own gains read in either unit; the collocated "
        "servo placed by hand; each reading's best set (the rule's first on the scoring grid; robustness where "
        "the robust stage measured it); the search's own pick after the strict check; the configured default.\n",
    ]
    return L + _predicted_table(cols)


def _strict_table(checked: list[dict]) -> list[str]:
    """The strict check's table (:mod:`.front_check`): each checked set read as the report reads the default."""
    if not checked:
        return []
    L = [
        "**The strict check** (`pen-hand calibrate --stage front-check`): the robust front's best sets by the "
        "rule, and the round-1 set, read as this report reads the default's claims (the full grid of "
        "Figure 6.3, every period reading from the longer bifurcation runs).  The scoring grid's 5 s runs "
        "can show period doubling at 58 rad/s that a longer run loses.\n",
        "| set | fitted | "
        + " | ".join(f"({k})" for k in CLAIM_KEYS)
        + " | total, strict | pen lost at (rad/s) | admissible |",
        "| --- | --- |" + " --- |" * len(CLAIM_KEYS) + " --- | --- | --- |",
    ]
    for c in checked:
        st = c["strict"]
        reading = f", {c['reading']}" if c.get("reading") else ""
        L.append(
            f"| `{c['id']}` ({c['kind']}{reading}) | {c.get('n_fitted')} | "
            + " | ".join(_cell(st["scores"], k) for k in CLAIM_KEYS)
            + f" | {float(st['total']):.2f} | {_omegas(st.get('lost_omegas') or [])} | {_admissible(st)} |"
        )
    L.append("")
    return L


#: the report's searches of the readings: summary key (the folder under the report) -> section title
READINGS_SEARCHES = {
    "front_readings": "The readings of eq 5.10, searched",
    "front_servo": "The collocated servo searched by bandwidth and damping ratio",
}


def render_readings_search(front: dict, name: str = "front_readings") -> str:
    """The section on one search over the readings of eq 5.10 (``NAME/front_summary.json``, NAME in
    :data:`READINGS_SEARCHES`)."""
    kinds = front.get("by_kind", {})
    L = [
        f"## {READINGS_SEARCHES[name]}\n",
        f"Search: `{front.get('command', '?')}`, on the current plant.  {front['evaluated']} sets "
        f"({kinds.get('study', 0)} with the study's controller, each with a reading drawn from "
        f"{', '.join(front.get('readings') or [])}; {kinds.get('predictive', 0)} with the predictive one), scored "
        f"as the front above; {front['held_through_band_a']} held the pen through 4-25 rad/s.  Cost: "
        f"{front.get('wall_s_total', 0) / 3600:.2f} worker-hours.\n",
        f"![the readings front]({name}/front.png)\n",
    ]
    L += render_readings(front.get("by_reading") or {})
    L += render_readings_predicted(front)
    fails = front.get("inadmissible_first_failure") or {}
    if front.get("screened"):
        L.append(
            f"**Screened** (stage `front-admissible`): {front.get('admissible', 0)} of the {front['screened']} sets "
            "that held the pen through 4-25 rad/s are admissible; the others fail first at "
            + ", ".join(f"{FAILURE_NAMES.get(k, k)} ({n})" for k, n in sorted(fails.items(), key=lambda kv: -kv[1]))
            + ".\n"
        )
    L += _strict_table(front.get("checked") or [])
    chosen = front.get("chosen")
    if chosen:
        L.append(
            f"**The rule's pick in this search** (not the default, which the rule picks over every search: "
            f"docs/results.md): `{chosen['id']}`, strict {float(chosen['strict']['total']):.2f} / 6.\n"
        )
    return "\n".join(L) + "\n"
