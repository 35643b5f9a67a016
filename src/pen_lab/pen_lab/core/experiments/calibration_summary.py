"""The calibration's results for people and for the report: a set described, the committed search, the export."""

from __future__ import annotations

import json
from pathlib import Path

from pen_lab.core.experiments.admissibility import admissible, centred
from pen_lab.core.experiments.calibrate import SPACE, key_of, rank, space_record
from pen_lab.core.experiments.claims import CLAIMS, SCORE_OMEGAS
from pen_lab.core.experiments.front import read_jsonl
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = ["describe", "COMMANDS", "export_summary"]


def describe(best: dict) -> str:
    """Human-readable lines of a result."""
    sym = {key_of(d): d.symbol for d in SPACE}
    lines = [f"score {best['total']:.2f} / {len(CLAIMS)}  ({best.get('id', '?')})"]
    for k, v in best["params"].items():
        lines.append(f"  {sym.get(k, k):4s} {k} = {v:.4g}")
    for k, s in (best.get("scores") or {}).items():
        lines.append(f"  ({k}) {s if s is None else round(s, 2)}: {best['details'][k]}")
    return "\n".join(lines)


#: the committed search, in order (docs/model.md, "Experiments and calibration")
COMMANDS = (
    "pen-hand calibrate --out runs/calib --stage random --n 400 --seed 1 --jobs 1",
    "pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 2 --top 8 --width 0.2 --jobs 1",
    "pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 3 --top 6 --width 0.1 --jobs 1",
    "pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 4 --top 6 --width 0.08 --jobs 1",
    "pen-hand calibrate --out runs/calib --stage validate --top 40 --jobs 1",
    "pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 5 --top 3 --width 0.06 --from-admissible --jobs 1",
    "pen-hand calibrate --out runs/calib --stage validate --top 60 --jobs 1",
)


def export_summary(out: str | Path, dest: str | Path) -> dict:
    """Write ``dest/summary.json`` (what the report quotes) and ``dest/top.csv``
    (the 30 best sets of the search, scoring grid, with their claim scores)."""
    out, dest = Path(out), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    ranked = rank(read_jsonl(out / "results.jsonl"))
    val = rank(read_jsonl(out / "validated.jsonl"), require_admissible=True)
    if not ranked:
        raise SweepError(f"no results in '{out / 'results.jsonl'}'")
    best = val[0] if val else ranked[0]
    summary = {
        "command": " && ".join(COMMANDS),
        "evaluated": len(ranked),
        "validated": len(val),
        "scoring_omegas": list(SCORE_OMEGAS),
        "space": [space_record(d) for d in SPACE],
        "best_id": best["id"],
        "best_total": best["total"],
        "best_grid_total": best.get("grid_total"),
        "params": best["params"],
        "scores": best["scores"],
        "details": best["details"],
        "validated_ranking": [
            {
                "id": r["id"],
                "total": r["total"],
                "grid_total": r.get("grid_total"),
                "centred_at_19": centred(r),
                "drop_rest_s": r.get("drop_rest_s"),
                "held_with_delay": r.get("held_with_delay"),
                "estimator_follows": r.get("estimator_follows"),
                "admissible": admissible(r),
            }
            for r in val
        ],
    }
    (dest / "summary.json").write_text(json.dumps(json_safe(summary), indent=1))
    keys = [key_of(d) for d in SPACE]
    lines = ["id,total," + ",".join(f"score_{k}" for k in CLAIMS) + "," + ",".join(k.split(".", 1)[1] for k in keys)]
    for r in ranked[:30]:
        lines.append(
            ",".join(
                [r["id"], f"{r['total']:.3f}"]
                + [f"{(r['scores'].get(k) or 0):.3f}" for k in CLAIMS]
                + [f"{r['params'][k]:.6g}" for k in keys]
            )
        )
    (dest / "top.csv").write_text("\n".join(lines) + "\n")
    return summary
