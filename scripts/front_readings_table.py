"""The readings search's findings per reading of eq 5.10, from an exported front summary (runs nothing).

    python scripts/front_readings_table.py docs/report/front_readings/front_summary.json

Prints the search's size, one row per reading (sets, held through 4-25 rad/s,
the most claims reproduced together, the best set by the rule and its claim
vector on the scoring grid, the claim pairs that exclude each other, where
the held sets' q_max peaks) and the named sets measured in full with their
robustness.  The summary is written by
``pen-hand calibrate --out runs/front-readings --export docs/report/front_readings``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

CLAIMS = "abcdef"


def _pairs(ps) -> str:
    return " ".join(f"{p[0]}{p[1]}" for p in ps) if ps else "none"


def _score(v) -> str:
    return "-" if v is None or not math.isfinite(float(v)) else f"{float(v):.2f}"


def main(argv=None) -> int:
    """Print the tables of ``argv``'s summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", nargs="?", default="docs/report/front_readings/front_summary.json")
    s = json.loads(Path(ap.parse_args(argv).summary).read_text())
    kinds = s.get("by_kind", {})
    print(
        f"{s['evaluated']} sets ({kinds.get('study', 0)} study controller, {kinds.get('predictive', 0)} predictive), "
        f"{s['held_through_band_a']} held through 4-25 rad/s, readings {', '.join(s.get('readings') or [])}"
    )
    print()
    print(
        "| reading | sets | held 4-25 | together | best set | fitted | "
        + " | ".join(f"({k})" for k in CLAIMS)
        + " | total | best peak [rad/s] | exclusive, both >= 0.75 | exclusive, both >= 0.25 | held peaks in 17-23 |"
    )
    print("| --- |" + " --- |" * (11 + len(CLAIMS)))
    for name, r in (s.get("by_reading") or {}).items():
        b = r.get("best") or {}
        sc = b.get("scores") or {}
        peak = b.get("peak_omega")
        print(
            f"| {name} | {r['evaluated']} | {r['held_through_band_a']} | {r['best_together']} | {b.get('id', '-')} | "
            f"{b.get('n_fitted', '-')} | "
            + " | ".join(_score(sc.get(k)) for k in CLAIMS)
            + f" | {float(b.get('total', 0.0)):.2f} | {'-' if peak is None else f'{peak:g}'} | "
            f"{_pairs(r['exclusive_pairs'])} | {_pairs(r['exclusive_pairs_partly'])} | {r['held_peak_in_band']} |"
        )
    named = s.get("predicted") or []
    if named:
        print()
        print(
            "| set | reading | fitted | "
            + " | ".join(f"({k})" for k in CLAIMS)
            + " | total | claims kept ±10 % | pen kept 15 s | delay margin [ms] |"
        )
        print("| --- |" + " --- |" * (6 + len(CLAIMS)))
        for r in sorted(named, key=lambda r: r["id"]):
            rb = r.get("robust") or {}
            sc = r.get("scores") or {}
            dm = rb.get("delay_margin_ms")
            print(
                f"| {r['id']} | {r.get('reading', 'literal')} | {r.get('n_fitted')} | "
                + " | ".join(_score(sc.get(k)) for k in CLAIMS)
                + f" | {float(r.get('total') or 0.0):.2f} | {rb.get('perturbation_kept', 0.0):.0%} | "
                f"{rb.get('long_run_kept', 0.0):.0%} | {'lost' if dm is None else f'{dm:g}'} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
