#!/usr/bin/env python3
"""The collocated wrist servo on a focused (ω_w, ζ, μ_s) grid, scored as the front search scores a set.

Each grid point is the ``servo`` reading with bandwidth ω_w, damping ratio ζ and static
friction μ_s, every other box dimension nominal (:mod:`pen_lab.core.experiments.servo_grid`);
(29, 0.4, 1.196) is the hand-placed ``collocated-wrist`` set.  Runs resumably into
``--out``/results.jsonl on ``--jobs`` local processes or Dask (``--workers``, ``--scheduler``),
writes the summary JSON (``--summary``) and the figure of where claims (c) and (d) hold together
(``--figure``), and prints the tables.  ``--table`` prints the tables from a summary without
running anything (what docs/results.md quotes).

    nice -n 10 python scripts/servo_grid.py --jobs 1     # 280 sets, about 10 CPU-minutes
    python scripts/servo_grid.py --table docs/report/servo_grid/servo_grid.json

Last line: JSON (the counts of the summary).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

SUMMARY = "docs/report/servo_grid/servo_grid.json"
FIGURE = "docs/report/servo_grid/servo_grid.png"


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def _cell(s: dict) -> str:
    """One set as a table cell: 'c/d' scores, bold when both >= 0.75, 'x@ω' when rejected in 4-25 rad/s."""
    if s["rejected_at"] is not None:
        return f"x{s['rejected_at']:g}"
    text = f"{s['scores']['c']:.1f}/{s['scores']['d']:.1f}"
    return f"**{text}**" if s["both_cd"] else text


def print_tables(summary: dict) -> None:
    sets = summary["results"]
    print(
        f"{summary['sets']} sets, (c) and (d) both >= 0.75 in {summary['both_cd']}, "
        f"4 or more claims in {summary['four_claims']}, best total {summary['best_total']:.2f}"
    )
    print()
    print("| μ_s | sets | held 4-25 | (c) and (d) | ω_w of those [rad/s] | ζ of those | best total (ω_w, ζ) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for m, b in summary["by_mu_s"].items():
        ws = ", ".join(f"{w:g}" for w in b["omega_w"]) or "-"
        zs = ", ".join(f"{z:g}" for z in b["zeta"]) or "-"
        best = max((s for s in sets if f"{s['mu_s']:g}" == m), key=lambda s: s["total"])
        top = f"{best['total']:.2f} ({best['omega_w']:g}, {best['zeta']:g})"
        print(f"| {float(m):.4g} | {b['sets']} | {b['held_4_25']} | {b['both_cd']} | {ws} | {zs} | {top} |")
    for m in summary["by_mu_s"]:
        ms = [s for s in sets if f"{s['mu_s']:g}" == m]
        zetas = sorted({s["zeta"] for s in ms})
        print()
        print(f"μ_s = {float(m):.4g}: (c)/(d) scores (bold: both >= 0.75; x ω: pen lost at ω in 4-25 rad/s)")
        print()
        print(f"| ω_w [rad/s] at μ_s {float(m):.4g} \\ ζ | " + " | ".join(f"{z:g}" for z in zetas) + " |")
        print("| --- |" + " --- |" * len(zetas))
        for w in sorted({s["omega_w"] for s in ms}):
            row = {s["zeta"]: s for s in ms if s["omega_w"] == w}
            print(f"| {w:g} | " + " | ".join(_cell(row[z]) if z in row else "-" for z in zetas) + " |")


def draw(summary: dict, path: Path) -> None:
    """One panel per μ_s over (ζ, ω_w): (c) and (d) together, (c) only, (d) only, neither, lost in 4-25."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_lab.core.experiments.figures import legend_outside, save_figure

    mus = list(summary["by_mu_s"])
    fig, axes = plt.subplots(1, len(mus), figsize=(2.4 * len(mus) + 1.6, 3.6), sharey=True, squeeze=False)
    style = {
        "both": ("*", "tab:green", 13, "(c) and (d) both ≥ 0.75"),
        "c": ("^", "tab:orange", 7, "(c) only"),
        "d": ("s", "tab:blue", 6, "(d) only"),
        "none": ("o", "0.6", 5, "neither (held 4-25)"),
        "lost": ("x", "k", 6, "pen lost in 4-25 rad/s"),
    }
    for ax, m in zip(axes[0], mus):
        for s in (s for s in summary["results"] if f"{s['mu_s']:g}" == m):
            c, d = s["scores"]["c"] >= 0.75, s["scores"]["d"] >= 0.75
            kind = (
                "lost" if s["rejected_at"] is not None else ("both" if c and d else "c" if c else "d" if d else "none")
            )
            mk, col, ms, _ = style[kind]
            ax.plot(s["zeta"], s["omega_w"], mk, color=col, ms=ms)
        ax.set_title(f"μ_s = {float(m):.4g}", fontsize=9)
        ax.set_xlabel("ζ")
    axes[0][0].set_ylabel("ω_w [rad/s]")
    handles = [plt.Line2D([], [], marker=v[0], color=v[1], ls="", ms=v[2] * 0.8, label=v[3]) for v in style.values()]
    legend_outside(axes[0][-1], handles=handles, labels=[h.get_label() for h in handles])
    fig.suptitle("Collocated wrist servo: where claims (c) and (d) hold together (5 s fresh runs)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", metavar="SUMMARY", default="", help="print the tables of a summary JSON, run nothing")
    ap.add_argument("--omega-w", default="", help="servo bandwidths ω_w [rad/s], comma-separated (default: the grid)")
    ap.add_argument("--zeta", default="", help="damping ratios ζ, comma-separated")
    ap.add_argument("--mu-s", default="", help="static friction coefficients μ_s, comma-separated")
    ap.add_argument("--out", default="runs/servo_grid", help="results folder (resumable)")
    ap.add_argument("--summary", default=SUMMARY)
    ap.add_argument("--figure", default=FIGURE, help="'' draws none")
    ap.add_argument("--progress", action="store_true")
    from pen_lab.cli import add_backend_arguments, backend_of

    add_backend_arguments(ap, jobs_default=1, jobs_help="worker processes (default 1: the CPU is shared)")
    args = ap.parse_args(argv)
    if args.table:
        summary = json.loads(Path(args.table).read_text())
        print_tables(summary)
        print(json.dumps({k: summary[k] for k in ("sets", "both_cd", "four_claims", "best_total")}))
        return 0
    from pen_common.core.params import load_config
    from pen_lab.core.experiments import servo_grid as G

    backend = backend_of(args)
    cands = G.grid_candidates(
        _floats(args.omega_w) if args.omega_w else G.OMEGA_W,
        _floats(args.zeta) if args.zeta else G.ZETA,
        _floats(args.mu_s) if args.mu_s else G.MU_S,
    )
    results = G.run_grid(load_config(), args.out, cands, jobs=backend, progress=args.progress)
    summary = G.grid_summary(results)
    summary["command"] = "python scripts/servo_grid.py " + " ".join(sys.argv[1:] if argv is None else argv)
    if args.summary:
        Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary).write_text(json.dumps(summary, indent=1) + "\n")
    if args.figure:
        draw(summary, Path(args.figure))
    print_tables(summary)
    print(json.dumps({k: summary[k] for k in ("sets", "both_cd", "four_claims", "best_total")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
