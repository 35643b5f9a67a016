"""One candidate of the Pareto calibration run and scored (a worker task), and the results' JSON-lines files."""

from __future__ import annotations

import gzip
import json
import math
import time
from pathlib import Path

from tqdm import tqdm

from pen_lab.core.executor import executor
from pen_lab.core.experiments.claims import BAND_OSCILLATES, SCORE_OMEGAS, score_claims, total
from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION
from pen_lab.core.experiments.front_space import Candidate
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_point import simulate_point
from pen_lab.core.experiments.sweep_spec import SweepSpec

__all__ = ["evaluation_order", "evaluate_set", "read_jsonl", "append_results"]

#: the fields of a sweep row kept per frequency in the results (enough to re-score every claim)
_ROW_FIELDS = (
    "omega",
    "q_max",
    "theta_max",
    "pen_lost",
    "t_lost",
    "fault",
    "squareness",
    "mean_penetration",
    "omega_r",
    "pen_offset_max",
    "subharmonic_ratio",
)


def _compact(row: dict) -> dict:
    out = {k: row.get(k) for k in _ROW_FIELDS}
    for k, v in out.items():
        if isinstance(v, float) and math.isfinite(v):
            out[k] = float(f"{v:.6g}")
    out["period"] = (row.get("period") or {}).get("label")
    out["period_drift"] = (row.get("period_drift") or {}).get("label")
    return out


def evaluation_order(omegas) -> list[float]:
    """The order a set's frequencies run in: band (a) first (ascending), then the rest (ascending).

    Band (a) first so that :func:`evaluate_set` can reject a set at its first
    lost pen there before paying for the other frequencies.
    """
    lo, hi = BAND_OSCILLATES
    ws = sorted(float(w) for w in omegas)
    return [w for w in ws if lo <= w <= hi] + [w for w in ws if not lo <= w <= hi]


def evaluate_set(
    base_cfg,
    cand: Candidate,
    omegas=SCORE_OMEGAS,
    duration: float = DURATION,
    amplitude: float = AMPLITUDE,
    reject_on_loss: bool = True,
) -> dict:
    """Run one candidate at ``omegas`` (A, 5 s each, as Figure 6.3) and score each claim (a worker task).

    With ``reject_on_loss`` (the search's cheaper scoring) a set is rejected
    at its first lost pen in band (a), 4-25 rad/s (:func:`evaluation_order`):
    the study's hand holds the pen through that band, and claims (b), (c)
    and (f) are measured on a pen held there.  A rejected set keeps the rows
    it ran (``rejected_at`` names the frequency); the claims whose
    frequencies did not run score NaN, which the front counts as 0.
    """
    t0 = time.perf_counter()
    res: dict = cand.to_dict() | {"n_fitted": cand.n_fitted}
    try:
        cfg = base_cfg.with_overrides(cand.overrides())
    except ValueError as exc:  # e.g. μ_s below μ_d: not a hand
        return res | {"error": str(exc), "wall_s": 0.0}
    spec = SweepSpec(omegas=tuple(omegas), amplitude=amplitude, duration=duration)
    lo, hi = BAND_OSCILLATES
    rows = []
    rejected_at = None
    for w in evaluation_order(omegas):
        row = _compact(simulate_point(cfg, spec, w))
        rows.append(row)
        if reject_on_loss and lo <= w <= hi and (row["pen_lost"] or row.get("fault")):
            rejected_at = w
            break
    rows.sort(key=lambda r: r["omega"])
    sc = score_claims(rows)
    return res | {
        "total": total(sc),
        "scores": {k: v.score for k, v in sc.items()},
        "rejected_at": rejected_at,
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }


def _search_task(base_cfg, cand_dict, omegas, duration, reject_on_loss=True):
    return evaluate_set(base_cfg, Candidate.from_dict(cand_dict), omegas, duration, reject_on_loss=reject_on_loss)


def read_jsonl(path: Path) -> list[dict]:
    """The records of a JSON-lines file (a torn last line is skipped; none if the file is missing)."""
    out = []
    if path.exists():
        opener = open
        if path.suffix == ".gz":
            opener = gzip.open  # type: ignore[assignment]
        with opener(path, "rt") as fh:
            for line in fh:
                line = line.strip()
                if line:
                    try:
                        out.append(json.loads(line))
                    except json.JSONDecodeError:
                        continue
    return out


def append_results(path: Path, fn, tasks: list, *, jobs, total: int, desc: str, progress: bool, postfix=None) -> None:
    """Run ``fn(*task)`` for every task on ``jobs`` and append each result to the JSON-lines file ``path``
    as it completes (a killed run keeps what finished; a rerun skips it), with a progress bar of
    ``total`` sets (``postfix(result)``: its text per result)."""
    bar = None
    if progress:
        bar = tqdm(total=total, initial=total - len(tasks), unit="set", desc=desc, smoothing=0.02)
    try:
        with open(path, "a") as fh, executor(jobs, tasks=len(tasks)) as ex:
            for _, r in ex.imap_unordered(fn, tasks):
                fh.write(json.dumps(json_safe(r)) + "\n")
                fh.flush()
                if bar is not None:
                    bar.update(1)
                    if postfix is not None:
                        bar.set_postfix_str(postfix(r))
    finally:
        if bar is not None:
            bar.close()
