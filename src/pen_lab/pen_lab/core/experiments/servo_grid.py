"""A focused grid of the collocated wrist servo over its bandwidth ω_w, damping ratio ζ and the static friction μ_s.

Each grid point is a candidate of the ``servo`` reading (:mod:`.front_readings`:
``T = K_T (q_r − θ̂) − D_T θ̂̇``, K_T = J ω_w², D_T = 2 ζ J ω_w) with μ_s fitted and
every other box dimension nominal, so that (29 rad/s, 0.4, 1.196) is the hand-placed
``collocated-wrist`` set (the same K_T, D_T, μ_s; :data:`.front_space.COLLOCATED_WRIST_VALUES`).
Each is run and scored exactly as the front search scores a set
(:func:`.front_evaluate.evaluate_set`: 5 s fresh runs at the 19 scoring frequencies, rejected
at its first lost pen in 4-25 rad/s), on the executor of ``jobs`` (local processes or Dask),
appending to a resumable JSON-lines file.  :func:`grid_summary` reduces the results to what
docs/results.md quotes ("The collocated servo on a focused grid").
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from pen_lab.core.experiments.claims import REPRODUCED, SCORE_OMEGAS
from pen_lab.core.experiments.defaults import DURATION
from pen_lab.core.experiments.front_evaluate import _search_task, append_results, read_jsonl
from pen_lab.core.experiments.front_readings import SERVO
from pen_lab.core.experiments.front_space import COLLOCATED_WRIST_VALUES, Candidate
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = ["OMEGA_W", "ZETA", "MU_S", "grid_candidate", "grid_candidates", "run_grid", "grid_summary"]

#: the default grid: around the hand-placed servo (29 rad/s, 0.4, the default set's μ_s 1.196); 8 x 7 x 5 = 280 sets
OMEGA_W = (22.0, 24.0, 26.0, 28.0, 29.0, 30.0, 32.0, 36.0)
ZETA = (0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7)
MU_S = (COLLOCATED_WRIST_VALUES["mu_static"], 1.0, 1.4, 1.1, 1.3)  # run in this order: a grid cut short has the ends


def grid_candidate(omega_w: float, zeta: float, mu_s: float) -> Candidate:
    """The servo-reading set of bandwidth ω_w [rad/s], damping ratio ζ and static friction μ_s (3 values fitted)."""
    for name, v, lo in (("omega_w", omega_w, 0.0), ("zeta", zeta, 0.0), ("mu_s", mu_s, 0.0)):
        if not (math.isfinite(v) and v > lo):
            raise SweepError(f"{name} = {v!r}: allowed: a finite number > 0")
    values = {"servo_bandwidth": float(omega_w), "servo_damping_ratio": float(zeta), "mu_static": float(mu_s)}
    return Candidate(f"g-w{omega_w:g}-z{zeta:g}-m{mu_s:g}", "study", values, SERVO)


def grid_candidates(omega_w=OMEGA_W, zeta=ZETA, mu_s=MU_S) -> list[Candidate]:
    """Every (ω_w, ζ, μ_s) of the grid, μ_s slowest (in the order given)."""
    return [grid_candidate(w, z, m) for m, w, z in itertools.product(mu_s, omega_w, zeta)]


def run_grid(base_cfg, out: str | Path, cands: list[Candidate], *, jobs=1, progress: bool = False) -> list[dict]:
    """Score every candidate not yet in ``out``/results.jsonl (resumable); all results of ``cands``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "results.jsonl"
    done = {r["id"] for r in read_jsonl(path)}
    tasks = [(base_cfg, c.to_dict(), SCORE_OMEGAS, DURATION) for c in cands if c.id not in done]
    append_results(path, _search_task, tasks, jobs=jobs, total=len(cands), desc="servo grid", progress=progress)
    want = {c.id for c in cands}
    return [r for r in read_jsonl(path) if r["id"] in want]


def _score(r: dict, k: str) -> float:
    v = (r.get("scores") or {}).get(k)
    return 0.0 if v is None or not math.isfinite(float(v)) else float(v)


def grid_summary(results: list[dict]) -> dict:
    """Per set (ω_w, ζ, μ_s, claims, where lost) and the region where (c) and (d) are both >= 0.75."""
    sets = []
    for r in results:
        v = r["values"]
        lost = [row["omega"] for row in r.get("rows", []) if row.get("pen_lost") or row.get("fault")]
        sets.append(
            {
                "id": r["id"],
                "omega_w": v["servo_bandwidth"],
                "zeta": v["servo_damping_ratio"],
                "mu_s": v["mu_static"],
                "scores": {k: round(_score(r, k), 3) for k in "abcdef"},
                "total": round(float(r.get("total") or 0.0), 3),
                "rejected_at": r.get("rejected_at"),
                "lost": lost,
                "both_cd": _score(r, "c") >= REPRODUCED and _score(r, "d") >= REPRODUCED,
            }
        )
    sets.sort(key=lambda s: (s["mu_s"], s["omega_w"], s["zeta"]))
    both = [s for s in sets if s["both_cd"]]
    by_mu: dict[str, dict] = {}
    for m in sorted({s["mu_s"] for s in sets}):
        ms = [s for s in sets if s["mu_s"] == m]
        mb = [s for s in ms if s["both_cd"]]
        by_mu[f"{m:g}"] = {
            "sets": len(ms),
            "both_cd": len(mb),
            "held_4_25": sum(1 for s in ms if s["rejected_at"] is None),
            "omega_w": sorted({s["omega_w"] for s in mb}),
            "zeta": sorted({s["zeta"] for s in mb}),
        }
    return {
        "sets": len(sets),
        "both_cd": len(both),
        "four_claims": sum(1 for s in sets if sum(v >= REPRODUCED for v in s["scores"].values()) >= 4),
        "best_total": max((s["total"] for s in sets), default=0.0),
        "by_mu_s": by_mu,
        "results": sets,
    }
