"""The multi-objective calibration (issue 13): every claim its own objective, a Pareto front.

Why several objectives.  The single score of :mod:`.calibrate` (claims (a)-(f)
summed) hides trade-offs: a set that reproduces (b) and (e) but not (c) ties
with one that reproduces (c) and (d).  Here each claim's score is its own
objective, and a seventh is the number of *fitted* parameters (fewer is
better: a set that reaches the same scores with more parameters at their
documented physical values is the better explanation).  The sets that no other
set beats on every objective at once are the Pareto front
(:func:`pareto_front`).

The search space (:data:`FRONT_SPACE`) holds the parameters the study leaves
open (μ_s, ε, K_s, η, γ), the grasp loop's gains, the manipulation gains and
the wrist base inertia, each within a documented physical range and with its
*nominal* value (the study's number where it gives one, else the documented
assumption of docs/model.md), and the controller (``study`` or
``predictive``).  Candidate ``i`` of seed ``s`` is drawn from its own random
stream ``default_rng([s, i])``: the first 5 000 candidates of ``--n 100000``
are the 5 000 of ``--n 5000``, so a search grows by rerunning it with a larger
``n`` and never recomputes a finished set (results are appended to
``OUT/results.jsonl`` as they complete).  How many parameters a candidate
fits is drawn uniformly from 1..10 and which ones uniformly, so that sets with
few fitted parameters are as well explored as sets with many (0 is redrawn:
the all-nominal set of each controller is the *predicted* set, evaluated once
by :func:`run_robust`).

Robustness (:func:`robustness`, stage ``robust``) is too costly for every set;
it is measured for the front's best sets: the fraction of ±10 % single-parameter
changes under which each reproduced claim stays reproduced, whether the pen
held in the 5 s runs is still held over 15 s, and the delay margin of the
timing issue (:func:`.delays.critical_delay`).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pen_lab.core.executor import Backend, executor
from pen_lab.core.experiments.box import SearchDim
from pen_lab.core.experiments.claims import (
    BAND_OSCILLATES,
    CLAIMS,
    PARTLY,
    REPRODUCED,
    SCORE_OMEGAS,
    score_claims,
    total,
)
from pen_lab.core.experiments.defaults import (
    AMPLITUDE,
    DURATION,
    ROBUST_DELAY_DURATION,
    ROBUST_DELAY_MAX_MS,
    ROBUST_DELAY_OMEGA,
    ROBUST_DURATION,
    ROBUST_PERTURBATION,
)
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec

__all__ = [
    "FRONT_SPACE",
    "CONTROLLER_SHARE",
    "CLAIM_KEYS",
    "ROBUST_PERTURBATION",
    "ROBUST_DURATION",
    "ROBUST_DELAY_OMEGA",
    "Candidate",
    "draw_candidate",
    "candidates",
    "refine_candidates",
    "nominal_candidate",
    "study_literal_candidate",
    "evaluation_order",
    "evaluate_set",
    "run_front_search",
    "append_results",
    "read_jsonl",
    "claim_score",
    "objectives_of",
    "pareto_front",
    "claim_pairs",
    "robustness",
    "predicted_candidates",
    "configured_candidate",
    "round1_candidate",
    "ROUND1_VALUES",
    "rule_key",
    "rank_robust",
    "run_robust",
    "choose_default",
]

#: the claims, in order: each one objective (maximised)
CLAIM_KEYS = tuple(CLAIMS)
#: probability of each controller in the search
CONTROLLER_SHARE = {"study": 0.75, "predictive": 0.25}


_BOTH = ("study", "predictive")

#: the box searched: nominal values are the study's numbers where it gives them,
#: else the documented assumptions of docs/model.md (the values before calibration)
FRONT_SPACE: tuple[SearchDim, ...] = (
    SearchDim(
        "manipulation_stiffness",
        "K_T",
        {"study": "pen_controller.manipulation.stiffness", "predictive": "pen_controller.predictive.stiffness"},
        1e-4,
        3e-2,
        0.002,
        "[A-KT]: first stable K_T (the study's 10 loses the pen in 0.13 s)",
        unit="N m/rad",
    ),
    SearchDim(
        "manipulation_damping",
        "D_T",
        {"study": "pen_controller.manipulation.damping", "predictive": "pen_controller.predictive.damping"},
        1e-7,
        1e-3,
        1e-4,
        "[A-KT] (the study's D_T = 0 lets q grow until lost)",
        zero_p=0.3,
        unit="N m s/rad",
    ),
    SearchDim(
        "mu_static",
        "μ_s",
        {k: "pen_sim.friction.mu_static" for k in _BOTH},
        0.3,
        1.2,
        0.5,
        "[A-mu-static]: rubber on plastic, above μ_d = 0.3",
        scale="lin",
    ),
    SearchDim(
        "restitution",
        "ε",
        {k: "pen_sim.contact.restitution" for k in _BOTH},
        0.05,
        0.95,
        0.2,
        "[A-restitution]: a soft fingertip bounces little",
        scale="lin",
    ),
    SearchDim(
        "stick_stiffness",
        "K_s",
        {k: "pen_sim.friction.stick_stiffness" for k in _BOTH},
        1e2,
        1e5,
        2000.0,
        "[A-stick-stiffness]",
        unit="N/m",
    ),
    SearchDim(
        "stick_damping",
        "η",
        {k: "pen_sim.friction.stick_damping" for k in _BOTH},
        1.0,
        1e3,
        100.0,
        "[A-stick-damping]",
        unit="s/m",
    ),
    SearchDim(
        "smoothing",
        "γ",
        {k: "pen_sim.friction.smoothing" for k in _BOTH},
        1e3,
        1e6,
        1e5,
        "[A-smoothing]",
        unit="1/m",
    ),
    SearchDim(
        "grasp_gain",
        "K_p,δ",
        {"study": "pen_controller.grasp.gain"},
        300.0,
        1e4,
        2630.0,
        "study eq 5.7 (K_p,δ = 2630 N/m)",
        unit="N/m",
    ),
    SearchDim(
        "predictive_grasp_gain",
        "K_g",
        {"predictive": "pen_controller.predictive.grasp_gain"},
        100.0,
        5000.0,
        500.0,
        "[A-predictive]: grasp loop gain K_g / k_n = 0.18; predictive controller only",
        unit="N/m",
    ),
    SearchDim(
        "grasp_reference",
        "δ_r",
        {"study": "pen_controller.grasp.penetration_ref"},
        2e-5,
        3e-4,
        8e-5,
        "study §5.2 (δ_r = 8e-5 m); not used by the predictive controller",
        unit="m",
    ),
    SearchDim(
        "squeeze_factor",
        "σ",
        {"predictive": "pen_controller.predictive.squeeze_factor"},
        1.2,
        4.0,
        2.0,
        "[A-predictive]: safety factor on eq 5.5's normal force; predictive controller only",
        scale="lin",
    ),
    SearchDim(
        "base_inertia",
        "I_b",
        {k: "base.inertia" for k in _BOTH},
        4.4e-6,
        7.0e-5,
        1.7584e-5,
        "study Table 1 (17584 g mm²); range ×0.25..×4: a lighter or heavier wrist",
        unit="kg m²",
    ),
)


@dataclass
class Candidate:
    """One parameter set: ``values`` by dimension name (the fitted ones only), the controller."""

    id: str
    kind: str
    values: dict = field(default_factory=dict)

    def dims(self) -> list[SearchDim]:
        """The dimensions this candidate's controller uses."""
        return [d for d in FRONT_SPACE if self.kind in d.keys]

    @property
    def n_fitted(self) -> int:
        """How many parameters are away from their nominal value (the controller choice not counted)."""
        return len(self.values)

    def value(self, dim: SearchDim) -> float:
        """This candidate's value of ``dim`` (fitted or nominal)."""
        return float(self.values.get(dim.name, dim.nominal))

    def overrides(self) -> dict:
        """Configuration overrides of the whole set: every used dimension, nominal ones included."""
        out: dict = {"pen_controller.kind": self.kind}
        for d in self.dims():
            out[d.keys[self.kind]] = self.value(d)
        return out

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"id": self.id, "kind": self.kind, "values": dict(self.values)}

    @classmethod
    def from_dict(cls, d: dict) -> Candidate:
        """The inverse of :meth:`to_dict`."""
        return cls(str(d["id"]), str(d["kind"]), {str(k): float(v) for k, v in d.get("values", {}).items()})


def draw_candidate(seed: int, index: int) -> Candidate:
    """Candidate ``index`` of ``seed``: its own random stream, so any prefix of a search is a search."""
    rng = np.random.default_rng([int(seed), int(index)])
    kinds = list(CONTROLLER_SHARE)
    kind = kinds[int(rng.choice(len(kinds), p=[CONTROLLER_SHARE[k] for k in kinds]))]
    dims = [d for d in FRONT_SPACE if kind in d.keys]
    n_fit = int(rng.integers(0, len(dims) + 1))
    if n_fit == 0:
        # the all-nominal set is one set per controller (the *predicted* one, evaluated by
        # itself): draw again, from the same stream, so that no two candidates are the same
        n_fit = int(rng.integers(1, len(dims) + 1))
    chosen = sorted(rng.choice(len(dims), size=n_fit, replace=False).tolist()) if n_fit else []
    values = {dims[j].name: dims[j].draw(rng) for j in chosen}
    return Candidate(f"s{seed}-{index:06d}", kind, values)


def candidates(n: int, seed: int) -> list[Candidate]:
    """The first ``n`` candidates of ``seed``."""
    return [draw_candidate(seed, i) for i in range(n)]


def nominal_candidate(kind: str = "study") -> Candidate:
    """Every parameter at its nominal value: the *predicted* set (nothing fitted)."""
    return Candidate(f"nominal-{kind}", kind, {})


def study_literal_candidate() -> Candidate:
    """The study's own eq 5.10 gains read literally in SI (K_T = 10 N m/rad, D_T = 0), the rest nominal.

    Out of :data:`FRONT_SPACE`'s range on purpose: it shows what the study's
    numbers do in this hand (docs/model.md, "A-KT").
    """
    return Candidate("study-literal", "study", {"manipulation_stiffness": 10.0, "manipulation_damping": 0.0})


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
    from pen_lab.core.experiments.sweep_point import simulate_point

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
            import gzip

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
        from tqdm import tqdm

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


def _check_search_args(n, seed, duration) -> None:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepError(f"n = {n!r}: allowed: an integer >= 1 (candidates in the search)")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"seed = {seed!r}: allowed: an integer >= 0")
    if not (isinstance(duration, (int, float)) and duration > 0):
        raise SweepError(f"duration = {duration!r}: allowed: > 0 s")


#: what must match for a rerun into the same folder to extend its search
_SEARCH_IDENTITY = ("kind", "omegas", "duration", "space", "controller_share", "reject_on_loss")
#: refine: chance that a fitted parameter of the parent goes back to its nominal value, and that a
#: nominal one is fitted (moved from its nominal value), per parameter
REFINE_DROP = 0.15
REFINE_ADD = 0.10


def refine_candidates(parents: list[Candidate], n: int, seed: int, width: float = 0.15) -> list[Candidate]:
    """``n`` children of ``parents`` (round robin): a multi-objective local search around the front.

    Child ``j`` draws from its own stream ``default_rng([seed, j, 1])``: each
    fitted value of its parent moves by a normal step of ``width`` (decades
    for log dimensions, a fraction of the range for linear ones) or, with
    :data:`REFINE_DROP`, returns to nominal; each nominal one is fitted with
    :data:`REFINE_ADD` (moved from its nominal value).  So the fitted count
    can fall as well as rise.  A child that ends with nothing fitted gets
    one parameter moved (the all-nominal set is the predicted one).
    """
    if not parents:
        raise SweepError("refine needs at least one parent set")
    out = []
    for j in range(n):
        rng = np.random.default_rng([int(seed), int(j), 1])
        parent = parents[j % len(parents)]
        values: dict = {}
        for d in parent.dims():
            u = rng.random()
            if d.name in parent.values:
                if u >= REFINE_DROP:
                    values[d.name] = d.perturb(parent.values[d.name], rng, width)
            elif u < REFINE_ADD:
                values[d.name] = d.perturb(d.nominal, rng, width)
        if not values:
            dims = parent.dims()
            d = dims[int(rng.integers(0, len(dims)))]
            values[d.name] = d.perturb(d.nominal, rng, width)
        out.append(Candidate(f"r{seed}-{j:06d}", parent.kind, values))
    return out


def run_front_search(
    base_cfg,
    out: str | Path,
    *,
    n: int,
    seed: int = 0,
    refine: bool = False,
    top: int = 20,
    width: float = 0.15,
    jobs: int | Backend = 1,
    omegas=SCORE_OMEGAS,
    duration: float = DURATION,
    reject_on_loss: bool = True,
    progress: bool = False,
) -> list[dict]:
    """Evaluate candidates 0..n-1 of a stage not yet in ``OUT/results.jsonl``; all results returned.

    The stage is the random search of ``seed`` (:func:`draw_candidate`), or
    with ``refine`` the children of the front's ``top`` best sets and of the
    set ``base_cfg`` holds (:func:`refine_candidates`; the parents are
    recorded in ``OUT/search.json`` the first time, so a rerun of the same
    seed refines the same parents).  ``OUT/search.json`` records the box,
    frequencies, duration and rejection rule; a rerun into the same folder
    with a different one of them is refused (its results would not be
    comparable).  ``jobs`` is anything :func:`pen_lab.core.executor.executor`
    takes (an int or a Backend).
    """
    _check_search_args(n, seed, duration)
    if not (isinstance(width, (int, float)) and width > 0):
        raise SweepError(f"width = {width!r}: allowed: > 0 (decades, or a fraction of the range)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res_path = out / "results.jsonl"
    meta = {
        "kind": "front",
        "omegas": [float(w) for w in omegas],
        "duration": float(duration),
        "space": [d.to_dict() for d in FRONT_SPACE],
        "controller_share": CONTROLLER_SHARE,
        "reject_on_loss": bool(reject_on_loss),
        "base_config": base_cfg.source,
        "stages": [],
    }
    meta_path = out / "search.json"
    if meta_path.exists():
        have = json.loads(meta_path.read_text())
        diff = [k for k in _SEARCH_IDENTITY if have.get(k) != meta[k]]
        if diff:
            raise SweepError(
                f"calibration folder '{out}' holds a search with another {', '.join(diff)}; use another --out"
            )
        meta["stages"] = have.get("stages") or (
            [{"stage": "random", "seed": have["seed"], "n": have.get("n_requested", 0)}] if "seed" in have else []
        )
    name = "refine" if refine else "random"
    stage = next((st for st in meta["stages"] if st["stage"] == name and st["seed"] == seed), None)
    if stage is None:
        stage = {"stage": name, "seed": seed, "n": 0}
        if refine:
            results = read_jsonl(res_path)
            if not results:
                raise SweepError(f"stage refine needs results in '{res_path}'; run the random stage first")
            parents = [Candidate.from_dict(r) for r in pareto_front(results)[:top]]
            parents.append(round1_candidate())
            stage |= {"top": top, "width": width, "parents": [c.to_dict() for c in parents]}
        meta["stages"].append(stage)
    stage["n"] = max(int(n), int(stage.get("n", 0)))
    meta_path.write_text(json.dumps(json_safe(meta), indent=1))
    if refine:
        parents = [Candidate.from_dict(c) for c in stage["parents"]]
        cands = refine_candidates(parents, n, seed, float(stage["width"]))
    else:
        cands = candidates(n, seed)
    done = {r["id"] for r in read_jsonl(res_path) if "id" in r}
    todo = [c for c in cands if c.id not in done]
    append_results(
        res_path,
        _search_task,
        [(base_cfg, c.to_dict(), omegas, duration, reject_on_loss) for c in todo],
        jobs=jobs,
        total=n,
        desc=f"calibrate front ({name})",
        progress=progress,
        postfix=lambda r: f"{r.get('total', -1):.2f}/6, {r.get('kind')}",
    )
    return read_jsonl(res_path)


# ---------------------------------------------------------------- the front


def claim_score(scores: dict, key: str) -> float:
    """One claim's score from a stored result: NaN (not run) and null (NaN in JSON) count 0."""
    v = scores.get(key)
    v = 0.0 if v is None else float(v)
    return v if math.isfinite(v) else 0.0


def objectives_of(result: dict, robust: bool = False) -> np.ndarray:
    """The objective vector of a result, every entry *maximised*.

    Claims (a)-(f) (NaN counts 0), then −n_fitted; with ``robust``, also the
    robustness measures of :func:`robustness` (claims kept under ±10 %, pen
    kept over 15 s, delay margin in ms).
    """
    sc = result.get("scores", {})
    v = [claim_score(sc, k) for k in CLAIM_KEYS]
    v.append(-float(result.get("n_fitted", 0)))
    if robust:
        rb = result.get("robust", {})
        v += [
            float(rb.get("perturbation_kept", 0.0)),
            float(rb.get("long_run_kept", 0.0)),
            float(rb.get("delay_margin_ms") or 0.0),
        ]
    return np.asarray(v, dtype=float)


def pareto_front(results: list[dict], robust: bool = False) -> list[dict]:
    """The non-dominated results (no other is at least as good on every objective and better on one).

    Duplicates in objective space are all kept (they tie); order: by total
    score, then fewer fitted parameters, then id.
    """
    ok = [r for r in results if "error" not in r and "scores" in r]
    if not ok:
        return []
    f = np.vstack([objectives_of(r, robust) for r in ok])
    keep = np.ones(len(ok), dtype=bool)
    for i in range(len(ok)):
        if not keep[i]:
            continue
        ge = np.all(f >= f[i], axis=1)
        gt = np.any(f > f[i], axis=1)
        if np.any(ge & gt):
            keep[i] = False
    front = [r for r, k in zip(ok, keep) if k]
    return sorted(front, key=lambda r: (-float(r.get("total", 0.0)), int(r.get("n_fitted", 0)), str(r.get("id"))))


def claim_pairs(results: list[dict], level: float = REPRODUCED) -> dict:
    """Which claims hold together: for each pair, how many sets reach ``level`` on both.

    Returns ``{"single": {claim: count}, "pairs": {"ab": count, ...},
    "best_together": max number of claims reproduced by one set, "sets": n}``;
    a pair with count 0 while both claims are reached separately is a pair
    that no evaluated set reconciles.
    """
    ok = [r for r in results if "scores" in r]
    hit = {k: np.array([claim_score(r["scores"], k) >= level for r in ok], dtype=bool) for k in CLAIM_KEYS}
    single = {k: int(v.sum()) for k, v in hit.items()}
    pairs = {}
    for i, a in enumerate(CLAIM_KEYS):
        for b in CLAIM_KEYS[i + 1 :]:
            pairs[a + b] = int((hit[a] & hit[b]).sum())
    n_rep = np.sum(np.vstack([hit[k] for k in CLAIM_KEYS]), axis=0) if ok else np.zeros(0)
    return {
        "level": level,
        "sets": len(ok),
        "single": single,
        "pairs": pairs,
        "best_together": int(n_rep.max()) if n_rep.size else 0,
        "histogram": {int(k): int((n_rep == k).sum()) for k in range(len(CLAIM_KEYS) + 1)},
    }


# ---------------------------------------------------------------- robustness


def _perturbed(cand: Candidate, dim: SearchDim, factor: float) -> Candidate:
    values = dict(cand.values)
    values[dim.name] = cand.value(dim) * factor
    return Candidate(f"{cand.id}:{dim.name}x{factor:g}", cand.kind, values)


def robustness(base_cfg, cand: Candidate, scores: dict | None = None) -> dict:
    """The robustness measures of one set (a worker task; tens of closed-loop runs).

    * ``perturbation_kept``: over every used, non-zero parameter changed by
      ±:data:`ROBUST_PERTURBATION` one at a time, the fraction of (change,
      claim) pairs in which a claim the set reproduces stays reproduced
      (1: no claim is lost by any 10 % change; NaN counts as 0 when the set
      reproduces none);
    * ``long_run_kept``: of the frequencies of band (a) where the 5 s run
      holds the pen, the fraction where a :data:`ROBUST_DURATION` s run still holds it;
    * ``delay_margin_ms``: :func:`.delays.critical_delay` at
      :data:`ROBUST_DELAY_OMEGA` (total sensory + motor delay kept, ms).
    """
    from pen_lab.core.experiments.delays import critical_delay
    from pen_lab.core.experiments.sweep_point import simulate_point

    t0 = time.perf_counter()
    if scores is None:
        scores = evaluate_set(base_cfg, cand, reject_on_loss=False).get("scores", {})
    reproduced = [k for k in CLAIM_KEYS if claim_score(scores, k) >= REPRODUCED]
    kept = tried = 0
    worst: dict = {}
    for d in cand.dims():
        if cand.value(d) == 0.0:
            continue
        for factor in (1.0 - ROBUST_PERTURBATION, 1.0 + ROBUST_PERTURBATION):
            r = evaluate_set(base_cfg, _perturbed(cand, d, factor), reject_on_loss=False)
            sc = r.get("scores", {})
            for k in reproduced:
                tried += 1
                if claim_score(sc, k) >= REPRODUCED:
                    kept += 1
                else:
                    worst.setdefault(k, []).append(f"{d.symbol} x{factor:g}")
    cfg = base_cfg.with_overrides(cand.overrides())
    lo, hi = BAND_OSCILLATES
    band = [w for w in SCORE_OMEGAS if lo <= w <= hi]
    spec5 = SweepSpec(omegas=tuple(band), amplitude=AMPLITUDE, duration=DURATION)
    spec15 = SweepSpec(omegas=tuple(band), amplitude=AMPLITUDE, duration=ROBUST_DURATION)
    held5 = [w for w in band if not simulate_point(cfg, spec5, w)["pen_lost"]]
    held15 = [w for w in held5 if not simulate_point(cfg, spec15, w)["pen_lost"]]
    scan = critical_delay(
        cfg.with_overrides({"pen_controller.reference.frequency": ROBUST_DELAY_OMEGA}),
        max_ms=ROBUST_DELAY_MAX_MS,
        duration=ROBUST_DELAY_DURATION,
        jobs=1,
    )
    return {
        "reproduced": reproduced,
        "perturbation_kept": (kept / tried) if tried else 0.0,
        "perturbation_lost": worst,
        "long_run_kept": (len(held15) / len(held5)) if held5 else 0.0,
        "long_run_lost_at": [w for w in held5 if w not in held15],
        "delay_margin_ms": scan.critical_ms,
        "wall_s": time.perf_counter() - t0,
    }


def _robust_task(base_cfg, cand_dict: dict) -> dict:
    """A set evaluated in full (no rejection: the search may have stopped it early) and its robustness."""
    cand = Candidate.from_dict(cand_dict)
    full = evaluate_set(base_cfg, cand, reject_on_loss=False)
    if "error" in full:
        return full
    return full | {"robust": robustness(base_cfg, cand, full["scores"])}


def configured_candidate(cfg, cid: str = "configured") -> Candidate:
    """The set a configuration holds (its controller and each dimension's value; nominal ones not counted).

    With the committed config/pen_hand.yaml: the set chosen from the front
    (``r14-000773``, docs/model.md "The Pareto front").
    """
    kind = cfg.controller.kind
    values = {}
    for d in Candidate(cid, kind, {}).dims():
        v = float(cfg.get(d.keys[kind]))  # a dimension names its parameter by key
        if v != d.nominal:
            values[d.name] = v
    return Candidate(cid, kind, values)


#: the single-score calibration of round 1 (config/pen_hand.yaml until issue 13 adopted the front's
#: choice; docs/report/calibration): fixed here so that the committed search (its refine stage's
#: parent, the robust stage's comparison) reruns the same whatever the configuration holds now
ROUND1_VALUES = {
    "manipulation_stiffness": 0.00307651,  # N m/rad, K_T
    "manipulation_damping": 0.000415535,  # N m s/rad, D_T
    "mu_static": 0.874667,  # μ_s
    "restitution": 0.445511,  # ε
    "stick_stiffness": 5312.45,  # N/m, K_s
    "stick_damping": 880.771,  # s/m, η
    "smoothing": 12612.0,  # 1/m, γ
}


def round1_candidate() -> Candidate:
    """The round-1 calibrated set (:data:`ROUND1_VALUES`, study controller, the rest nominal)."""
    return Candidate("round1-default", "study", dict(ROUND1_VALUES))


def predicted_candidates() -> list[Candidate]:
    """The *predicted* sets: every parameter nominal, each controller; and the study's literal eq 5.10 gains."""
    return [nominal_candidate("study"), nominal_candidate("predictive"), study_literal_candidate()]


def run_robust(
    base_cfg,
    out: str | Path,
    *,
    top: int = 30,
    jobs: int | Backend = 1,
    progress: bool = False,
    only: set[str] | None = None,
) -> list[dict]:
    """Evaluate in full and measure :func:`robustness` for the ``top`` best sets of the front.

    The front is that of the search's results (``OUT/results.jsonl``; with
    ``only``, of those ids alone: the admissible sets, :mod:`.front_check`); its
    sets are taken best total first, then fewer fitted parameters.  The
    predicted sets (:func:`predicted_candidates`) are always measured too.
    Results go to ``OUT/robust.jsonl`` (sets already there are skipped) and
    are returned, for the picked sets only.
    """
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise SweepError(f"top = {top!r}: allowed: an integer >= 1")
    out = Path(out)
    results = read_jsonl(out / "results.jsonl")
    if not results:
        raise SweepError(f"stage robust needs results in '{out / 'results.jsonl'}'; run the search first")
    if only is not None:
        results = [r for r in results if r.get("id") in only]
    picked = [Candidate.from_dict(r) for r in pareto_front(results)[:top]] + predicted_candidates()
    picked.append(round1_candidate())
    configured = configured_candidate(base_cfg, "configured")
    if all(configured.values != c.values or configured.kind != c.kind for c in picked):
        picked.append(configured)  # a configuration that is none of them (a user's own set) is measured too
    path = out / "robust.jsonl"
    done = {r["id"] for r in read_jsonl(path)}
    todo = [c for c in picked if c.id not in done]
    tasks = [(base_cfg, c.to_dict()) for c in todo]
    append_results(path, _robust_task, tasks, jobs=jobs, total=len(picked), desc="robustness", progress=progress)
    have = {r["id"]: r for r in read_jsonl(path)}
    return [have[c.id] for c in picked if c.id in have]


def rule_key(r: dict, scores: dict | None = None, score_total: float | None = None) -> tuple:
    """The stated rule's sort key (smaller first): the most claims *reproduced* (score >= 0.75), then
    the most *partly* (>= 0.25), then the largest ``perturbation_kept``, then ``long_run_kept``,
    then fewer fitted parameters, then the total score.  ``scores``/``score_total`` replace the
    result's own (the strict check's, :mod:`.front_check`)."""
    sc = r.get("scores", {}) if scores is None else scores
    rep = sum(claim_score(sc, k) >= REPRODUCED for k in CLAIM_KEYS)
    part = sum(claim_score(sc, k) >= PARTLY for k in CLAIM_KEYS)
    rb = r.get("robust") or {}
    return (
        -rep,
        -part,
        -float(rb.get("perturbation_kept", 0.0)),
        -float(rb.get("long_run_kept", 0.0)),
        int(r.get("n_fitted", 0)),
        -float(r.get("total", 0.0) if score_total is None else score_total),
        str(r["id"]),
    )


def rank_robust(robust_results: list[dict]) -> list[dict]:
    """The robust front (non-dominated on the claims, fitted count and robustness together),
    best first by :func:`rule_key`."""
    front = pareto_front([r for r in robust_results if "robust" in r], robust=True)
    return sorted(front, key=rule_key)


def choose_default(robust_results: list[dict]) -> dict | None:
    """The set the stated rule picks from the robust front on the scoring grid (:func:`rule_key`).

    Reproduced claims count first because they are what the study asserts;
    robustness next because a claim that a 10 % change undoes is not a
    property of the hand.  The committed default is this rule applied after
    the strict check (:func:`.front_check.choose_checked`)."""
    ranked = rank_robust(robust_results)
    return ranked[0] if ranked else None
