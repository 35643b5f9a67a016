"""The strict check, the last step of the rule that chooses the default from the front.

The search scores each set on the scoring grid's 5 s runs, as the study's figures are made; that
reading is fragile for claim (e), period doubling at 58 rad/s: a set whose pen moves at ω/2 for
5 s may lose it at 5.9 s (``r14-000512``, docs/model.md "The Pareto front").  The strict check
reads the claims as ``pen-hand report`` does (:func:`.report.report_claims`): the full 1-60 rad/s
grid of Figure 6.3 and every period reading from the longer bifurcation runs (3 s + 30 periods),
and it checks what round 1's calibration required of a default beyond the claims
(:mod:`.admissibility`): the pen centred at 19 rad/s, the section 4.3 drop at rest, the pen held
with one 10 ms command delay, the estimator following q̈ in the drop.  A set that loses the
section 4.3 pen is not a default, whatever its claims (``r14-000773`` does: the first adoption of
it broke the drop, which is how this check came to be).

Stage ``front-check`` (``pen-hand calibrate --out DIR --stage front-check --top 6``) runs it for
the robust front's ``top`` best sets by the rule (:func:`.front.rank_robust`) and for the round-1
set, appending to ``DIR/check.jsonl`` (sets already there are skipped; each set's sweeps resume
from ``DIR/check/<id>/``).  :func:`choose_checked` then applies the same rule with the strict
scores in place of the scoring grid's: that is the committed default.
"""

from __future__ import annotations

import json
from pathlib import Path

from pen_lab.core.executor import Backend
from pen_lab.core.experiments import admissibility as AD
from pen_lab.core.experiments.claims import total
from pen_lab.core.experiments.front import (
    Candidate,
    append_results,
    rank_robust,
    read_jsonl,
    round1_candidate,
    rule_key,
)
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.report import report_claims, run_sweeps
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = [
    "CHECK_TOP",
    "strict_scores",
    "admissibility_of",
    "screen_set",
    "run_screen",
    "admissible_ids",
    "run_check",
    "DEFAULT_KIND",
    "choose_checked",
    "rank_checked",
    "rank_across",
]

#: how many of the robust front's best sets the strict check reads by default (about 30 s each with 2 workers)
CHECK_TOP = 6


def strict_scores(cfg, folder: Path, jobs: int | Backend = 1, progress: bool = False) -> dict:
    """The claims as ``pen-hand report`` reads them, for configuration ``cfg`` (sweeps kept in ``folder``),
    and the study's other results that a default must keep (:func:`admissibility_of`)."""
    sweeps = run_sweeps(cfg, Path(folder), jobs, progress, names=("sweep", "bifurcation"))
    sw = sweeps["sweep"]
    sc = report_claims(sw, sweeps["bifurcation"])
    return {
        "scores": {k: v.score for k, v in sc.items()},
        "verdicts": {k: v.verdict for k, v in sc.items()},
        "total": total(sc),
        "lost_omegas": [r["omega"] for r in sw.rows if r["pen_lost"] or r.get("fault")],
        "admissibility": admissibility_of(cfg, sw.rows),
    }


def admissibility_of(cfg, rows) -> dict:
    """The round-1 calibration's admissibility (:mod:`.admissibility`) of configuration ``cfg``: the pen
    centred at the Figure 5.1 point (from the sweep ``rows``), the section 4.3 drop at rest within
    :data:`~.admissibility.DROP_REST_BY` s, the pen held with one control period of command delay,
    eq 4.3's estimate following q̈ in the drop, and the pen held at 1-3 rad/s (read from the full-grid
    ``rows``); ``admissible`` is all five."""
    result = {"rows": list(rows), "drop_rest_s": AD.drop_rest_time(cfg, {})}
    result["held_with_delay"] = AD.held_with_delay(cfg, {})
    result["estimator_follows"] = AD.estimator_follows(cfg, {})
    result["held_low"] = AD.held_at_low_frequencies(cfg, {}, rows=result["rows"])
    return {
        "centred": bool(AD.centred(result)),
        "drop_rest_s": result["drop_rest_s"],
        "held_with_delay": result["held_with_delay"],
        "estimator_follows": result["estimator_follows"],
        "held_low": result["held_low"],
        "admissible": AD.admissible(result),
    }


def screen_set(base_cfg, result: dict) -> dict:
    """The admissibility of one search result (a worker task), cheapest check first and stopping at the
    first that fails: centred at 19 rad/s (from its scoring rows), the drop at rest (0.1 s of CPU),
    the estimator in the drop (0.5 s), held with one sample of delay (a 5 s closed-loop run), held at 1-3 rad/s
    (three 5 s runs)."""
    cand = Candidate.from_dict(result)
    out: dict = {"id": cand.id}
    try:
        cfg = base_cfg.with_overrides(cand.overrides())
    except ValueError as exc:
        return out | {"admissible": False, "failed": "config", "error": str(exc)}
    out["centred"] = bool(AD.centred(result))
    if not out["centred"]:
        return out | {"admissible": False, "failed": "centred"}
    out["drop_rest_s"] = AD.drop_rest_time(cfg, {})
    if out["drop_rest_s"] is None or out["drop_rest_s"] >= AD.DROP_REST_BY:
        return out | {"admissible": False, "failed": "drop"}
    out["estimator_follows"] = AD.estimator_follows(cfg, {})
    if not out["estimator_follows"]:
        return out | {"admissible": False, "failed": "estimator"}
    out["held_with_delay"] = AD.held_with_delay(cfg, {})
    if not out["held_with_delay"]:
        return out | {"admissible": False, "failed": "delay"}
    out["held_low"] = AD.held_at_low_frequencies(cfg, {})
    if not out["held_low"]:
        return out | {"admissible": False, "failed": "low"}
    return out | {"admissible": True, "failed": None}


def screened(row: dict) -> bool:
    """Whether a row of ``admissible.jsonl`` is final: refused by a check, or admissible after every check
    (a set found admissible before the 1-3 rad/s check existed, with no ``held_low``, is screened again)."""
    return not row.get("admissible") or "held_low" in row


def run_screen(base_cfg, out: str | Path, *, jobs: int | Backend = 1, progress: bool = False) -> list[dict]:
    """Screen every set of ``OUT/results.jsonl`` that held the pen through band (a) for admissibility
    (:func:`screen_set`), appending to ``OUT/admissible.jsonl`` (sets already there are skipped)."""
    out = Path(out)
    results = [r for r in read_jsonl(out / "results.jsonl") if "scores" in r and r.get("rejected_at") is None]
    if not results:
        raise SweepError(f"stage front-admissible needs results in '{out / 'results.jsonl'}'; run the search first")
    path = out / "admissible.jsonl"
    rows = read_jsonl(path)
    done = {r["id"] for r in rows if screened(r)}
    if len(done) < len(rows):  # screened before a check was added: those rows go, their sets are screened again
        path.write_text("".join(json.dumps(r) + "\n" for r in rows if r["id"] in done))
    todo = [r for r in results if r["id"] not in done]
    tasks = [(base_cfg, r) for r in todo]
    append_results(path, screen_set, tasks, jobs=jobs, total=len(results), desc="admissibility", progress=progress)
    return read_jsonl(path)


def admissible_ids(out: str | Path) -> set[str] | None:
    """The ids screened admissible in ``OUT/admissible.jsonl`` by every check (:func:`screened`); None when
    no screen was run."""
    path = Path(out) / "admissible.jsonl"
    if not path.exists():
        return None
    return {r["id"] for r in read_jsonl(path) if r.get("admissible") and screened(r)}


def run_check(
    base_cfg,
    out: str | Path,
    *,
    top: int = CHECK_TOP,
    jobs: int | Backend = 1,
    progress: bool = False,
    only: set[str] | None = None,
) -> list[dict]:
    """Strict-check the robust front's ``top`` best sets and the round-1 set; return their check rows.

    Needs ``OUT/robust.jsonl`` (stage ``robust``); with ``only``, the robust front of those ids
    (the screened admissible sets, :func:`admissible_ids`).  Each row: the set (id, kind, values,
    n_fitted) and ``strict`` (:func:`strict_scores`).
    """
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise SweepError(f"top = {top!r}: allowed: an integer >= 1")
    out = Path(out)
    robust = [r for r in read_jsonl(out / "robust.jsonl") if "robust" in r]
    if not robust:
        raise SweepError(f"stage front-check needs '{out / 'robust.jsonl'}'; run stage robust first")
    pool = robust if only is None else [r for r in robust if r["id"] in only]
    picked = rank_robust(pool)[:top]
    r1 = round1_candidate()
    if all(r["id"] != r1.id for r in picked):
        picked += [r for r in robust if r["id"] == r1.id]  # the incumbent, always read the same way
    path = out / "check.jsonl"
    done = {r["id"] for r in read_jsonl(path)}
    for i, r in enumerate(picked, 1):
        if r["id"] in done:
            continue
        cand = Candidate.from_dict(r)
        if progress:
            print(f"pen-hand: strict check {i}/{len(picked)}: {cand.id}", flush=True)
        strict = strict_scores(base_cfg.with_overrides(cand.overrides()), out / "check" / cand.id, jobs, progress)
        row = cand.to_dict() | {"n_fitted": cand.n_fitted, "strict": strict}
        with open(path, "a") as fh:
            fh.write(json.dumps(json_safe(row)) + "\n")
    have = {r["id"]: r for r in read_jsonl(path)}
    return [have[r["id"]] for r in picked if r["id"] in have]


#: the controller of the committed default: the study's (eqs 5.3, 5.10), because the default is what
#: reruns the study; the best set of any controller is reported beside it (front_summary.json)
DEFAULT_KIND = "study"


def rank_checked(robust_results: list[dict], checked: list[dict], kind: str | None = DEFAULT_KIND) -> list[dict]:
    """The strict-checked, admissible sets in the rule's order (best first), each the robust result with
    ``strict`` added (:func:`choose_checked` takes the first).  ``kind``: only that controller's (None: any)."""
    robust = {r["id"]: r for r in robust_results if "robust" in r}
    pool = [
        robust[c["id"]] | {"strict": c["strict"]}
        for c in checked
        if c["id"] in robust and AD.strict_admissible(c["strict"]) and (kind is None or robust[c["id"]]["kind"] == kind)
    ]
    return sorted(pool, key=lambda r: rule_key(r, r["strict"]["scores"], r["strict"]["total"]))


def choose_checked(robust_results: list[dict], checked: list[dict], kind: str | None = DEFAULT_KIND) -> dict | None:
    """The rule (:func:`.front.rule_key`) over the strict-checked, *admissible* sets, their strict scores
    in place of the scoring grid's: the robust result with ``strict`` added; None when none is admissible.

    The checked sets are the robust front's best (:func:`run_check`) and the incumbent round-1 set.
    Admissible (:func:`admissibility_of`): a default must keep the study's section 4.3 drop and a
    usable margin, as round 1's did.  ``kind``: only sets of that controller (default
    :data:`DEFAULT_KIND`); None: any.
    """
    ranked = rank_checked(robust_results, checked, kind)
    return ranked[0] if ranked else None


def rank_across(folders: list[str | Path], kind: str | None = DEFAULT_KIND) -> list[dict]:
    """:func:`rank_checked` over several searches' folders (each with ``robust.jsonl`` and ``check.jsonl``,
    as a search's run folder or its export): the rule applied to every strict-checked set at once, each row
    with ``search`` (its folder).  A set checked in more than one folder (the round-1 set) is kept once."""
    robust: list[dict] = []
    checked: list[dict] = []
    seen: set[str] = set()
    for folder in map(Path, folders):
        for name in ("robust.jsonl", "check.jsonl"):
            if not (folder / name).exists():
                raise SweepError(f"'{folder / name}' not found: the rule across searches reads each one's strict check")
        ids = {c["id"] for c in read_jsonl(folder / "check.jsonl")} - seen
        robust += [r | {"search": str(folder)} for r in read_jsonl(folder / "robust.jsonl") if r["id"] in ids]
        checked += [c for c in read_jsonl(folder / "check.jsonl") if c["id"] in ids]
        seen |= ids
    return rank_checked(robust, checked, kind)
