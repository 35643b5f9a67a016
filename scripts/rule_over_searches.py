"""The rule that picks the default, applied to every strict-checked set of several searches at once.

    python scripts/rule_over_searches.py                     # the committed front, servo and readings searches
    python scripts/rule_over_searches.py runs/front runs/front-servo --top 5 --kind any
    python scripts/rule_over_searches.py --max-fitted 3         # within issue 20's target: <= 3 fitted

Each search folder (a run folder of ``pen-hand calibrate`` or its ``--export``) holds the robust
stage's ``robust.jsonl`` and the strict check's ``check.jsonl``.  The rule (docs/model.md, "The
Pareto front"; ``front_check.rank_checked``) orders the admissible checked sets: most claims
reproduced strictly, then most reproduced or partly, then claims kept under ±10 %, then the pen
kept over 15 s, then fewer fitted parameters, then the strict total.  Runs nothing; the last line
is JSON (the ranking, the pick, and where the committed default ``config/pen_hand.yaml`` came from ranks).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pen_lab.core.experiments.claims import CLAIMS, PARTLY, REPRODUCED
from pen_lab.core.experiments.front_check import rank_across

SEARCHES = ("docs/report/front_recheck", "docs/report/front_servo", "docs/report/front_readings")


def _claims(scores: dict, level: float) -> str:
    return "".join(k for k in CLAIMS if float(scores.get(k, 0.0)) >= level) or "-"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="*", default=list(SEARCHES), help="search folders (default: %(default)s)")
    ap.add_argument(
        "--top",
        type=int,
        default=8,
        help="rows printed (default %(default)s; the committed default's row is printed too)",
    )
    ap.add_argument("--kind", default="study", help="controller: study (the rule's), predictive or any")
    ap.add_argument("--default", default="docs/report/front/front_summary.json", help="the committed front's summary")
    ap.add_argument(
        "--max-fitted",
        type=int,
        default=None,
        help="only the sets with at most this many fitted parameters, the structure counted as one (issue 20's "
        "target: 3); default: every set",
    )
    a = ap.parse_args(argv)
    if a.max_fitted is not None and a.max_fitted < 0:
        print(f"rule_over_searches: --max-fitted {a.max_fitted}: must be >= 0", file=sys.stderr)
        return 2
    try:
        ranked = rank_across(a.folders, kind=None if a.kind == "any" else a.kind)
    except Exception as exc:  # a missing folder or file: one line
        print(f"rule_over_searches: {exc}", file=sys.stderr)
        return 2
    if a.max_fitted is not None:  # the rule's order kept, the sets beyond the bound left out
        ranked = [r for r in ranked if r["n_fitted"] <= a.max_fitted]
    p = Path(a.default)
    default_id = (json.loads(p.read_text()).get("chosen") or {}).get("id") if p.exists() else None
    bound = "" if a.max_fitted is None else f" with at most {a.max_fitted} fitted"
    print(f"{len(ranked)} admissible strict-checked sets{bound} over {len(a.folders)} searches, in the rule's order:")
    print(f"{'rank':>4}  {'set':<16} {'reading':<11} {'fitted':>6}  reproduced  partly+  strict total  search")
    for i, r in enumerate(ranked, 1):
        if i > a.top and r["id"] != default_id:  # the committed default's row always shows, where it ranks
            continue
        sc = r["strict"]["scores"]
        mark = "  <- the committed default" if r["id"] == default_id else ""
        print(
            f"{i:>4}  {r['id']:<16} {r.get('reading') or 'literal':<11} {r['n_fitted']:>6}  "
            f"{_claims(sc, REPRODUCED):<10}  {_claims(sc, PARTLY):<7}  {float(r['strict']['total']):>12.2f}  "
            f"{r['search']}{mark}"
        )
    rank_of_default = next((i for i, r in enumerate(ranked, 1) if r["id"] == default_id), None)
    out = {
        "pick": ranked[0]["id"] if ranked else None,
        "pick_reading": (ranked[0].get("reading") or "literal") if ranked else None,
        "default": default_id,
        "default_rank": rank_of_default,
        "max_fitted": a.max_fitted,
        "ranking": [
            {
                "id": r["id"],
                "reading": r.get("reading") or "literal",
                "n_fitted": r["n_fitted"],
                "strict_total": round(float(r["strict"]["total"]), 4),
                "search": r["search"],
            }
            for r in ranked
        ],
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
