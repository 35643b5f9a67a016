#!/usr/bin/env python3
"""The collocated wrist reading of eq 5.10 mapped over its bandwidth ω_w and damping ζ.

Each map cell is a frequency sweep (fresh 5 s runs, in process) with
``manipulation.feedback: wrist``, ``rate_reference: false`` (the servo
``T = K (q_r - θ̂) - D θ̂̇``), ``K = J ω_w²``, ``D = 2 ζ J ω_w`` and
``J = I_b + 2 (I_f + m_f r0²) + I_p`` (hand and pen about the wrist axis, fingers
at the initial grasp; everything else the configuration's;
:mod:`pen_lab.core.experiments.wrist_servo`).  Per cell: where the
pen is lost, where q_max peaks, claims (a)-(d) (:mod:`pen_lab.core.experiments.claims`),
and per point the mechanism's numbers: the wrist's peak acceleration
θ̈_max and the linear servo's gain |θ/q_r| = ω_w² / |ω_w² - ω² + 2iζω_wω| at ω.
docs/model.md "[A-readings]" has the findings.

Usage (about 20 s of CPU per cell at 2 workers; sweeps kept, resumable, in ``--runs``):

    nice .venv/bin/python scripts/wrist_servo_map.py [--omega-w 24 27 29 30 33] [--zeta 0.3 0.4 0.55 0.7]
        [--omegas 2,4,...] [--jobs 2] [--runs runs/wrist_servo_map] [--figure docs/analysis/wrist_servo_map.png]

Markdown table on stdout; last line JSON (one entry per cell).  ``--trace 29:0.4:32,29:0.4:46``
prints instead, per 0.25 s of a 3 s run at each point, the pen's offset along its own axis,
max |q - θ|, max |q̇| and the mean normal force (the mechanism in docs/model.md).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from pen_common.core.params import load_config
from pen_lab.core.executor import Backend
from pen_lab.core.experiments.claims import SCORE_OMEGAS, score_claims
from pen_lab.core.experiments.sweep import SweepSpec, evaluate, point_config, run_sweep
from pen_lab.core.experiments.wrist_servo import servo_gain, servo_inertia, servo_overrides

OMEGA_W = (24.0, 27.0, 29.0, 30.0, 33.0)
ZETA = (0.3, 0.4, 0.55, 0.7)


def map_point(cfg, spec: SweepSpec, omega: float) -> dict:
    """A sweep row plus the wrist's peak acceleration and the largest |q - θ| (a picklable point function)."""
    from pen_hand.core.inprocess import run
    from pen_lab.core.experiments.traces import fine_of

    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    traj = run(pcfg, duration=spec.duration_at(omega), record_rate_hz=spec.record_rate_hz)
    row = evaluate(traj, omega, spec.amplitude, spec.duration_at(omega), spec.settle_at(omega), cfg=pcfg)
    f = fine_of(traj)
    row["theta_accel_max"] = float(np.max(np.abs(np.gradient(f.theta_rate, f.t)))) if f.t.size > 2 else float("nan")
    row["alpha_max"] = float(np.max(np.abs(f.q - f.theta))) if f.t.size else float("nan")
    row["wall_s"] = time.perf_counter() - t0
    row["runner"] = spec.runner
    return row


def ranges(values) -> str:
    """[28, 32, 36, 40] -> '28-40' over the grid (consecutive grid points joined)."""
    grid = sorted(SCORE_OMEGAS)
    vs = sorted(values)
    if not vs:
        return "none"
    out, start, prev = [], vs[0], vs[0]
    for v in vs[1:]:
        if grid.index(v) == grid.index(prev) + 1:
            prev = v
            continue
        out.append(f"{start:g}" if start == prev else f"{start:g}-{prev:g}")
        start = prev = v
    out.append(f"{start:g}" if start == prev else f"{start:g}-{prev:g}")
    return ", ".join(out)


def cell(base, omega_w: float, zeta: float, omegas, jobs: int, runs: Path | None) -> dict:
    cfg = base.with_overrides(servo_overrides(base, omega_w, zeta))
    spec = SweepSpec(omegas=tuple(omegas), duration=5.0)
    out = runs / f"w{omega_w:g}_z{zeta:g}" if runs is not None else None
    res = run_sweep(spec, cfg, out, jobs=Backend(jobs=jobs), point_fn=map_point, plot=False)
    rows = res.rows
    scores = score_claims(rows)
    held = [r for r in rows if not r["pen_lost"] and not r.get("fault")]
    peak = max((r for r in held if r["omega"] <= 30), key=lambda r: r["q_max"], default=None)
    return {
        "omega_w": omega_w,
        "zeta": zeta,
        "lost": [r["omega"] for r in rows if r["pen_lost"] or r.get("fault")],
        "peak_omega": peak["omega"] if peak else None,
        "peak_q_max": peak["q_max"] if peak else None,
        "claims": {k: (None if not math.isfinite(s.score) else round(s.score, 3)) for k, s in scores.items()},
        "points": [
            {
                "omega": r["omega"],
                "q_max": r["q_max"],
                "theta_max": r["theta_max"],
                "alpha_max": r.get("alpha_max"),
                "theta_accel_max": r.get("theta_accel_max"),
                "pen_offset_max": r.get("pen_offset_max"),
                "servo_gain": servo_gain(r["omega"], omega_w, zeta),
                "t_lost": r["t_lost"],
                "lost_reason": r["lost_reason"],
            }
            for r in rows
        ],
    }


def draw(cells, path: Path) -> None:
    """One row per (ω_w, ζ): held with q_max > θ_max (blue), held with θ_max >= q_max (red), lost (black x)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_lab.core.experiments.figures import legend_outside, save_figure

    fig, ax = plt.subplots(figsize=(8.5, 0.35 * len(cells) + 1.4))
    labels = []
    for i, c in enumerate(cells):
        labels.append(f"ω_w {c['omega_w']:g}, ζ {c['zeta']:g}")
        for p in c["points"]:
            if p["t_lost"] is not None:
                ax.plot(p["omega"], i, "kx", ms=7)
            elif p["q_max"] > p["theta_max"]:
                ax.plot(p["omega"], i, "o", color="tab:blue", ms=7)
            else:
                ax.plot(p["omega"], i, "s", color="tab:red", ms=7)
    ax.set_yticks(range(len(cells)), labels, fontsize=7)
    ax.set_xlabel("forcing frequency ω [rad/s]")
    ax.axvspan(27, 44, color="0.9", zorder=0, label="study: pen escapes (27-44)")
    ax.set_title("Collocated wrist servo T = K(q_r − θ̂) − D θ̂̇, K = Jω_w², D = 2ζJω_w: 5 s fresh runs")
    handles = [
        plt.Line2D([], [], marker="o", color="tab:blue", ls="", label="held, q_max > θ_max"),
        plt.Line2D([], [], marker="s", color="tab:red", ls="", label="held, θ_max ≥ q_max"),
        plt.Line2D([], [], marker="x", color="k", ls="", label="pen lost"),
        plt.Rectangle((0, 0), 1, 1, color="0.9", label="study: escapes 27-44"),
    ]
    legend_outside(ax, handles=handles, labels=[h.get_label() for h in handles])
    fig.tight_layout()
    save_figure(fig, path)


def trace(base, omega_w: float, zeta: float, omega: float, duration: float = 3.0) -> list[str]:
    """The mechanism at one point: per 0.25 s, the pen centre's offset along its own axis, max |q - θ|,
    max |q̇| and the mean normal force (what the walk-out along the axis is made of)."""
    from pen_hand.core.inprocess import run

    cfg = base.with_overrides({**servo_overrides(base, omega_w, zeta), "pen_controller.reference.frequency": omega})
    traj = run(cfg, duration=duration, record_rate_hz=4000.0)
    f = traj.fine
    t, q, th = f["t"], f["pen_angle"], f["wrist_angle"]
    axial = f["pen_x"] * np.cos(q) + f["pen_y"] * np.sin(q)
    fn = 0.5 * (f["contact_upper_normal_force"] + f["contact_lower_normal_force"])
    lines = [f"ω = {omega:g} rad/s (ω_w {omega_w:g}, ζ {zeta:g}): t_lost = {traj.t_lost}"]
    for a in np.arange(0.0, duration, 0.25):
        sel = (t >= a) & (t < a + 0.25)
        if not sel.any():
            break
        lines.append(
            f"  {a:4.2f} s: axial offset {axial[sel][-1] * 1e3:+6.1f} mm, max|q-θ| {np.max(np.abs(q[sel] - th[sel])):.2f}"
            f" rad, max|q̇| {np.max(np.abs(f['pen_rate'][sel])):5.1f} rad/s, mean F_n {np.mean(fn[sel]):.4f} N"
        )
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omega-w", type=float, nargs="+", default=OMEGA_W, help="servo bandwidths ω_w [rad/s]")
    ap.add_argument("--zeta", type=float, nargs="+", default=ZETA, help="servo damping ratios ζ")
    ap.add_argument("--cells", default="", help="explicit 'w:z,w:z' cells instead of the --omega-w x --zeta grid")
    ap.add_argument("--omegas", default=",".join(f"{w:g}" for w in SCORE_OMEGAS), help="forcing frequencies")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--runs", default="runs/wrist_servo_map", help="sweep folders (resumable); '' keeps none")
    ap.add_argument("--figure", default="docs/analysis/wrist_servo_map.png")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--trace", default="", help="'w:z:ω,...': print the mechanism per 0.25 s at these points, no map")
    args = ap.parse_args()
    base = load_config(overrides=args.set)
    if args.trace:
        for item in args.trace.split(","):
            w, z, om = (float(v) for v in item.split(":"))
            print("\n".join(trace(base, w, z, om)), flush=True)
        return 0
    omegas = [float(v) for v in args.omegas.split(",")]
    if args.cells:
        pairs = [tuple(float(x) for x in c.split(":")) for c in args.cells.split(",")]
    else:
        pairs = [(w, z) for w in args.omega_w for z in args.zeta]
    runs = Path(args.runs) if args.runs else None
    print(f"J = {servo_inertia(base):.5e} kg m^2 (hand and pen about the wrist axis)")
    print("| ω_w [rad/s] | ζ | lost at [rad/s] | q_max peak | (a) | (b) | (c) | (d) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    cells = []
    for w, z in pairs:
        c = cell(base, w, z, omegas, args.jobs, runs)
        cells.append(c)
        cl = c["claims"]
        peak = f"{c['peak_omega']:g} ({c['peak_q_max']:.2f} rad)" if c["peak_omega"] else "-"
        print(
            f"| {w:g} | {z:g} | {ranges(c['lost'])} | {peak} | "
            + " | ".join(f"{cl[k]:.2f}" if cl[k] is not None else "-" for k in "abcd")
            + " |",
            flush=True,
        )
    if args.figure:
        draw(cells, Path(args.figure))
    print(json.dumps(cells, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
