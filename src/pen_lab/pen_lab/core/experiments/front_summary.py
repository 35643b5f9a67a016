"""The multi-objective calibration's results for people and for the report.

:func:`export_front` turns a search folder (``results.jsonl``, ``robust.jsonl``,
``search.json``, ``check.jsonl``) into what is committed and quoted: ``front_summary.json``
(counts, the front, which claims hold together, the robust sets, the chosen
default and the predicted sets), ``front.csv``, every result as
``results.jsonl.gz``, the figure ``front.png`` and, for every set measured for
robustness, its ``--set`` lines in ``overrides/ID.txt``.

Why this file is over 300 lines: the summary, its CSV and its figure are one format, kept together.
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np

from pen_lab.core.experiments.claims import CLAIMS, PARTLY, REPRODUCED
from pen_lab.core.experiments.figures import _plt, legend_outside, save_figure
from pen_lab.core.experiments.front import (
    CLAIM_KEYS,
    FRONT_SPACE,
    Candidate,
    choose_default,
    claim_pairs,
    claim_score,
    pareto_front,
    read_jsonl,
)
from pen_lab.core.experiments.front_check import admissible_ids, choose_checked
from pen_lab.core.experiments.front_reading_summary import by_reading, exclusive_pairs
from pen_lab.core.experiments.front_readings import (
    BLEND_WEIGHT,
    LITERAL,
    SEARCH_READINGS,
    SERVO_BANDWIDTH,
    SERVO_DAMPING_RATIO,
)
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.sweep_spec import SweepError

__all__ = ["FRONT_COMMANDS", "search_commands", "describe_set", "verdicts", "export_front", "plot_front"]

#: the committed search, in order (docs/model.md, "The Pareto front")
FRONT_COMMANDS = (
    "pen-hand calibrate --out runs/front --stage front --n 5200 --seed 13 --jobs 2",
    "pen-hand calibrate --out runs/front --stage front-refine --n 800 --seed 14 --top 20 --jobs 2",
    "pen-hand calibrate --out runs/front --stage robust --top 40 --jobs 2",
    "pen-hand calibrate --out runs/front --stage front-admissible --jobs 2",
    "pen-hand calibrate --out runs/front --stage robust --admissible --top 20 --jobs 2",
    "pen-hand calibrate --out runs/front --stage front-check --admissible --top 8 --jobs 2",
    "pen-hand calibrate --out runs/front --export docs/report/front",
)


#: the named sets measured in full by every robust stage (the predicted/fitted table's fixed columns; "configured":
#: the set the configuration held, when it is none of the others)
NAMED_PREFIXES = ("nominal-", "study-literal", "study-mm", "round1-default", "collocated-wrist", "configured")


def search_commands(out: Path, dest: Path, meta: dict) -> tuple[str, ...]:
    """The commands that made a search folder: :data:`FRONT_COMMANDS` for the committed literal search
    (a folder from before the readings), else its stages as recorded in ``search.json``."""
    if "readings" not in meta:
        return FRONT_COMMANDS

    def rel(p: Path) -> str:
        try:
            return str(p.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            return str(p)

    tail = "" if tuple(meta["readings"]) == SEARCH_READINGS else f" --readings {','.join(meta['readings'])}"
    cmds = []
    for st in meta.get("stages") or []:
        if st.get("stage") == "random":
            kinds = "" if len(st.get("kinds") or "xx") > 1 else f" --kinds {st['kinds'][0]}"
            cmds.append(
                f"pen-hand calibrate --out {rel(out)} --stage front --n {st['n']} --seed {st['seed']} --jobs 2"
                + tail
                + kinds
            )
        elif st.get("stage") == "refine":
            cmds.append(
                f"pen-hand calibrate --out {rel(out)} --stage front-refine --n {st['n']} --seed {st['seed']} "
                f"--top {st.get('top')} --jobs 2"
            )
    for rb in meta.get("robust") or []:
        cmds.append(
            f"pen-hand calibrate --out {rel(out)} --stage robust --top {rb['top']} --jobs 2"
            + (" --per-reading" if rb.get("per_reading") else "")
            + (" --admissible" if rb.get("admissible") else "")
        )
    return (*cmds, f"pen-hand calibrate --out {rel(out)} --export {rel(dest)}")


def verdicts(scores: dict) -> tuple[int, int]:
    """(claims reproduced, claims at least partly) of a score dict."""
    vals = [claim_score(scores, k) for k in CLAIM_KEYS]
    return sum(v >= REPRODUCED for v in vals), sum(v >= PARTLY for v in vals)


def describe_set(r: dict) -> str:
    """Human-readable lines of one result of the front search."""
    rep, part = verdicts(r.get("scores", {}))
    lines = [
        f"{r.get('id')} ({r.get('kind')}, {r.get('reading') or LITERAL} reading): {r.get('total', float('nan')):.2f} / 6, {rep} reproduced, "
        f"{part} at least partly, {r.get('n_fitted')} fitted"
        + (f"; rejected at {r['rejected_at']:g} rad/s" if r.get("rejected_at") else "")
    ]
    cand = Candidate.from_dict(r)
    for d in cand.dims():
        v = cand.value(d)
        mark = "fitted" if d.name in cand.values else "nominal"
        lines.append(f"  {d.symbol:6s} {d.keys[cand.kind]} = {v:.4g} {d.unit} ({mark})")
    sc = r.get("scores", {})
    lines.append("  claims: " + ", ".join(f"({k}) {claim_score(sc, k):.2f}" for k in CLAIM_KEYS))
    rb = r.get("robust")
    if rb:
        lines.append(
            f"  robust: claims kept under ±10 % {rb['perturbation_kept']:.0%}, pen kept over 15 s "
            f"{rb['long_run_kept']:.0%}, delay margin {rb.get('delay_margin_ms')} ms"
        )
    return "\n".join(lines)


def _row(r: dict) -> dict:
    rep, part = verdicts(r.get("scores", {}))
    return {
        "id": r["id"],
        "kind": r["kind"],
        "reading": r.get("reading") or LITERAL,
        "n_fitted": r.get("n_fitted"),
        "total": r.get("total"),
        "reproduced": rep,
        "partly": part,
        "scores": r.get("scores"),
        "rejected_at": r.get("rejected_at"),
        "values": r.get("values"),
        "robust": {k: v for k, v in (r.get("robust") or {}).items() if k != "wall_s"} or None,
    }


def export_front(out: str | Path, dest: str | Path, formats=("png",)) -> dict:
    """Write ``dest/front_summary.json``, ``front.csv``, ``results.jsonl.gz`` and ``front.png``; return the summary."""
    out, dest = Path(out), Path(dest)
    results = [r for r in read_jsonl(out / "results.jsonl") if "scores" in r]
    if not results:
        raise SweepError(f"no results in '{out / 'results.jsonl'}'; run `pen-hand calibrate --stage front` first")
    meta = json.loads((out / "search.json").read_text()) if (out / "search.json").exists() else {}
    robust = [r for r in read_jsonl(out / "robust.jsonl") if "robust" in r]
    dest.mkdir(parents=True, exist_ok=True)
    front = pareto_front(results)
    held = [r for r in results if r.get("rejected_at") is None]
    checked = [r for r in read_jsonl(out / "check.jsonl") if "strict" in r]
    on_grid = choose_default(robust)
    chosen = choose_checked(robust, checked) if checked else None
    best_any = choose_checked(robust, checked, kind=None) if checked else None
    predicted = [r for r in robust if r["id"].startswith(NAMED_PREFIXES)]
    by_kind = {k: sum(r["kind"] == k for r in results) for k in ("study", "predictive")}
    best_by_kind = {
        k: {c: max((claim_score(r["scores"], c) for r in results if r["kind"] == k), default=0.0) for c in CLAIMS}
        for k in by_kind
    }
    pairs_all = claim_pairs(results)
    ok_ids = admissible_ids(out)
    screened = read_jsonl(out / "admissible.jsonl")
    admissible = [r for r in results if ok_ids is not None and r["id"] in ok_ids]
    failed_first: dict = {}
    for r in screened:
        if not r.get("admissible"):
            failed_first[str(r.get("failed"))] = failed_first.get(str(r.get("failed")), 0) + 1
    summary = {
        "command": " && ".join(search_commands(out, dest, meta)),
        "readings": meta.get("readings", [LITERAL]),
        "seed": meta.get("seed"),
        "omegas": meta.get("omegas"),
        "evaluated": len(results),
        "distinct": len({json.dumps(Candidate.from_dict(r).to_dict() | {"id": None}, sort_keys=True) for r in results}),
        "by_kind": by_kind,
        "rejected": len(results) - len(held),
        "held_through_band_a": len(held),
        "wall_s_total": float(sum(float(r.get("wall_s") or 0.0) for r in results)),
        "space": [d.to_dict() for d in FRONT_SPACE],
        "front_size": len(front),
        "front": [_row(r) for r in front[:60]],
        "claim_pairs": pairs_all,
        "claim_pairs_held": claim_pairs(held),
        "claim_pairs_partly": claim_pairs(results, level=PARTLY),
        "screened": len(screened),
        "admissible": len(admissible),
        "inadmissible_first_failure": failed_first,
        "front_admissible_size": len(pareto_front(admissible)) if admissible else 0,
        "claim_pairs_admissible": claim_pairs(admissible) if admissible else None,
        "exclusive_pairs": exclusive_pairs(pairs_all),
        "best_score_by_kind": best_by_kind,
        "by_reading": by_reading(results),
        "robust": [_row(r) for r in robust],
        "predicted": [_row(r) for r in predicted],
        "checked": [
            {k: c.get(k) for k in ("id", "kind", "reading", "n_fitted", "values")} | {"strict": c["strict"]}
            for c in checked
        ],
        "chosen_scoring_grid": _row(on_grid) if on_grid is not None else None,
        "best_checked_any_controller": (_row(best_any) | {"strict": best_any["strict"]}) if best_any else None,
        "chosen": None,
    }
    if chosen is not None:
        cand = Candidate.from_dict(chosen)
        summary["chosen"] = _row(chosen) | {
            "strict": chosen["strict"],
            "overrides": cand.overrides(),
            "rule": "most claims reproduced, then most partly, then claims kept under ±10 %, then pen kept "
            "over 15 s, then fewer fitted parameters, then the total score (front.rule_key), over the robust "
            "front's best sets and the round-1 set with their claims read as pen-hand report reads them, "
            "admissible (section 4.3 drop at rest, centred, one sample of delay, estimator, held at 1-3 rad/s) and with the "
            "study's controller (front_check.choose_checked)",
        }
        (dest / "chosen_overrides.txt").write_text("".join(f"{k}={v}\n" for k, v in cand.overrides().items()))
    # every measured set as --set lines, so any of them can be rerun by `pen-hand report` or `sweep`
    sets = dest / "overrides"
    sets.mkdir(exist_ok=True)
    for r in robust:
        ov = Candidate.from_dict(r).overrides()
        (sets / f"{r['id']}.txt").write_text("".join(f"{k}={v}\n" for k, v in ov.items()))
    (dest / "front_summary.json").write_text(json.dumps(json_safe(summary), indent=1))
    lines = [
        "id,kind,n_fitted,total,reproduced,"
        + ",".join(f"score_{k}" for k in CLAIMS)
        + ","
        + ",".join(d.name for d in FRONT_SPACE)
        + ",reading,"
        + ",".join(d.name for d in (BLEND_WEIGHT, SERVO_BANDWIDTH, SERVO_DAMPING_RATIO))
    ]
    for r in front:
        cand = Candidate.from_dict(r)
        rep, _ = verdicts(r["scores"])
        lines.append(
            ",".join(
                [r["id"], r["kind"], str(r["n_fitted"]), f"{r['total']:.3f}", str(rep)]
                + [f"{claim_score(r['scores'], k):.3f}" for k in CLAIMS]
                + [f"{cand.value(d):.6g}" if r["kind"] in d.keys else "" for d in FRONT_SPACE]
                + [cand.reading]
                + [
                    f"{cand.value(d):.6g}" if d in cand.dims() else ""
                    for d in (BLEND_WEIGHT, SERVO_BANDWIDTH, SERVO_DAMPING_RATIO)
                ]
            )
        )
    (dest / "front.csv").write_text("\n".join(lines) + "\n")
    # mtime 0: the same results give the same bytes (no churn in the committed file)
    with (
        open(out / "results.jsonl", "rb") as src,
        open(dest / "results.jsonl.gz", "wb") as raw,
        gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0) as gz,
    ):
        shutil.copyfileobj(src, gz)
    for name in ("robust.jsonl", "check.jsonl", "admissible.jsonl"):
        if (out / name).exists():
            shutil.copyfile(out / name, dest / name)
    if (out / "search.json").exists():
        shutil.copyfile(out / "search.json", dest / "search.json")
    summary["figures"] = [str(p) for p in plot_front(results, front, summary, dest / "front.png", formats)]
    return summary


def plot_front(results, front, summary, path, formats=("png",)) -> list:
    """Two panels: every set's total against its fitted count (the front ringed, the chosen and predicted
    sets marked); and how many sets reproduce each pair of claims."""
    plt = _plt()
    fig, (ax, axm) = plt.subplots(1, 2, figsize=(14.0, 4.8), gridspec_kw={"width_ratios": [1.4, 1.0]})
    rng = np.random.default_rng(0)
    colours = {"study": "tab:blue", "predictive": "tab:orange"}
    for kind, col in colours.items():
        rs = [r for r in results if r["kind"] == kind]
        if rs:
            x = np.array([r["n_fitted"] for r in rs], dtype=float) + rng.uniform(-0.25, 0.25, len(rs))
            y = np.array([r["total"] for r in rs], dtype=float)
            ax.plot(x, y, ".", ms=2.5, alpha=0.35, color=col, label=f"{kind} controller ({len(rs)} sets)")
    fx = [r["n_fitted"] for r in front]
    fy = [r["total"] for r in front]
    ax.plot(fx, fy, "o", ms=6, mfc="none", mec="k", mew=0.8, label=f"Pareto front ({len(front)} sets)")
    for r in summary.get("predicted") or []:
        if r["id"].startswith("nominal-"):
            ax.plot([0], [r["total"]], "s", ms=7, color=colours[r["kind"]], mec="k", label=f"predicted, {r['kind']}")
        elif r["id"] == "round1-default":
            ax.plot([r["n_fitted"]], [r["total"]], "D", ms=7, color="w", mec="k", label="round 1 (single score)")
    grid = summary.get("chosen_scoring_grid")
    ch = summary.get("chosen")
    if grid and (not ch or grid["id"] != ch["id"]):
        ax.plot(
            [grid["n_fitted"]],
            [grid["total"]],
            "P",
            ms=10,
            color="0.6",
            mec="k",
            label=f"the rule's pick on the scoring grid alone: {grid['id']}",
        )
    if ch:
        ax.plot(
            [ch["n_fitted"]],
            [ch["total"]],
            "*",
            ms=15,
            color="gold",
            mec="k",
            label=f"chosen (the default; after the strict check): {ch['id']}",
        )
    ax.axhline(6 * REPRODUCED, color="0.5", ls=":", lw=1, label=f"sum {6 * REPRODUCED:g}: six claims at {REPRODUCED:g}")
    ax.set_xlabel("fitted parameters (away from their nominal value)")
    ax.set_ylabel("claims score (a)-(f), sum")
    ax.set_xticks(range(0, 11))
    ax.set_ylim(-0.1, 6.1)
    ax.grid(alpha=0.3)
    ax.set_title("every set searched (ringed: the Pareto front)", fontsize=9)
    legend_outside(ax, fontsize=7)
    pairs = summary["claim_pairs"]
    n = len(CLAIM_KEYS)
    m = np.zeros((n, n))
    for i, a in enumerate(CLAIM_KEYS):
        m[i, i] = pairs["single"][a]
        for j, b in enumerate(CLAIM_KEYS):
            if j > i:
                m[i, j] = m[j, i] = pairs["pairs"][a + b]
    im = axm.imshow(np.log10(1.0 + m), cmap="viridis")
    for i in range(n):
        for j in range(n):
            axm.text(
                j,
                i,
                f"{int(m[i, j])}",
                ha="center",
                va="center",
                fontsize=8,
                color="w" if m[i, j] < m.max() / 3 else "k",
            )
    axm.set_xticks(range(n), [f"({k})" for k in CLAIM_KEYS])
    axm.set_yticks(range(n), [f"({k})" for k in CLAIM_KEYS])
    axm.set_title(f"sets reproducing both claims (>= {REPRODUCED:g}); diagonal: each", fontsize=9)
    fig.colorbar(im, ax=axm, fraction=0.046, label="log10(1 + sets)")
    fig.tight_layout()
    return save_figure(fig, path, formats)
