#!/usr/bin/env python3
"""Figure 6.3 under two sweep protocols and two observation windows (docs/model.md [A-readings]).

* fresh start per frequency (today's protocol), read over the study's 5 s and over the
  steady state (the second half of a 15 s run);
* one continuous up-sweep and one down-sweep through the same grid
  (:mod:`pen_lab.core.experiments.sweep_continuous`, 5 s per frequency, phase
  continuous), read over each dwell or its second half.

Each column gives, per ω: ``q/θ`` (q_max/θ_max, rad), or ``lost`` (``LOST`` where the
pen left).  Claims (a)-(d) are scored per column (:mod:`pen_lab.core.experiments.claims`).

Usage (about 1.5 min wall at 2 workers):

    nice .venv/bin/python scripts/sweep_protocols.py [--servo 29:0.4] [--set key=value ...] [--jobs 2]

``--servo ω_w:ζ`` runs the collocated wrist servo of ``scripts/wrist_servo_map.py``;
without it, the configuration as it is.  Markdown on stdout; last line JSON.
"""

from __future__ import annotations

import argparse
import json
import math

from pen_common.core.params import load_config
from pen_lab.core.executor import Backend
from pen_lab.core.experiments.claims import SCORE_OMEGAS, score_claims
from pen_lab.core.experiments.sweep import SweepSpec, run_sweep
from pen_lab.core.experiments.sweep_continuous import continuous_sweep
from pen_lab.core.experiments.wrist_servo import servo_overrides

STEADY_DURATION = 15.0  # s: the fresh runs read over their second half as the steady state


def fresh(cfg, omegas, window: str, jobs: int) -> list[dict]:
    """Fresh-start rows; ``steady`` reads q, θ over the second half of a 15 s run."""
    spec = SweepSpec(omegas=tuple(omegas), duration=5.0 if window == "study" else STEADY_DURATION)
    rows = run_sweep(spec, cfg, None, jobs=Backend(jobs=jobs), plot=False).rows
    out = []
    for r in rows:
        r = dict(r)
        if window == "steady" and not r["pen_lost"]:
            r["q_max"], r["theta_max"] = r["q_amp"], r["theta_amp"]
        out.append(r)
    return out


def cell(r) -> str:
    if r["pen_lost"]:
        return "LOST" if r.get("lost_here", True) else "lost"
    return f"{r['q_max']:.2f}/{r['theta_max']:.2f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--servo", default="", help="ω_w:ζ of the collocated wrist servo (default: the configuration)")
    ap.add_argument("--omegas", default=",".join(f"{w:g}" for w in SCORE_OMEGAS))
    ap.add_argument("--dwell", type=float, default=5.0, help="seconds per frequency of the continuous sweeps")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    cfg = load_config(overrides=args.set)
    if args.servo:
        w, z = (float(v) for v in args.servo.split(":"))
        cfg = cfg.with_overrides(servo_overrides(cfg, w, z))
    omegas = [float(v) for v in args.omegas.split(",")]
    columns = {}
    for window in ("study", "steady"):
        columns[f"fresh, {window}"] = fresh(cfg, omegas, window, args.jobs)
        cont = continuous_sweep(cfg, omegas, dwell=args.dwell, window=window, jobs=args.jobs)
        columns[f"up, {window}"] = cont["up"]["rows"]
        columns[f"down, {window}"] = cont["down"]["rows"]
    names = list(columns)
    print("| ω [rad/s] | " + " | ".join(names) + " |")
    print("| --- |" + " --- |" * len(names))
    by = {n: {r["omega"]: r for r in rows} for n, rows in columns.items()}
    for w in sorted(omegas):
        print(f"| {w:g} | " + " | ".join(cell(by[n][w]) for n in names) + " |")
    scores = {n: score_claims(rows) for n, rows in columns.items()}
    for k in "abcd":
        print(f"| claim ({k}) | " + " | ".join(f"{scores[n][k].score:.2f}" for n in names) + " |")
    out = {
        n: {
            "rows": [{k: r.get(k) for k in ("omega", "q_max", "theta_max", "pen_lost", "t_lost")} for r in rows],
            "claims": {k: (s.score if math.isfinite(s.score) else None) for k, s in scores[n].items() if k in "abcd"},
        }
        for n, rows in columns.items()
    }
    print(json.dumps(out, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
