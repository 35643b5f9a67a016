#!/usr/bin/env python3
"""Sensing stalls: does the pen survive when samples stop arriving for a while?  [A-control-clock]

    .venv/bin/python scripts/stall_study.py [--stalls 50,80,100,150,200] [--every 2.37]
                                            [--duration 30] [--kind predictive] [--png FILE] [--set K=V ...]

In the real-time graph on a busy machine the sensing pipeline stalls now and then (a 100 ms gap
between pen_sim and pen_sensors was measured, ``benchmarks/realtime_load.py --keep DIR``).  Here the
in-process loop reproduces it deterministically: from t = 1 s, for the first STALL ms of every
EVERY s, the sensor layer delivers no new sample (the newest one stays the last delivered).  Two
schedulings of the same controller are compared:

* ``answers samples``: a command only when a new sample arrives; in between the hand holds the
  last command (what the real-time ``pen_controller`` did before its control clock);
* ``control clock``: a command at every tick from the newest sample, predicted forward over its
  age (what the in-process loop always does, and the real-time node now does).

Prints one line per (stall, scheduling) and, last, JSON ``{"rows": [...]}``; ``--png`` draws the
time the pen was held against the stall length.
"""

from __future__ import annotations

import argparse
import json
import sys

from pen_common.core.params import load_config
from pen_lab.core.experiments.stalls import SCHEDULINGS, START_S, one


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stalls", default="50,80,100,150,200", help="stall lengths [ms], comma-separated")
    ap.add_argument("--every", type=float, default=2.37, help="s between stall starts (not a multiple of the period)")
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run")
    ap.add_argument("--kind", default="predictive", help="pen_controller.kind")
    ap.add_argument("--png", help="write the figure here")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    overrides = dict(kv.split("=", 1) for kv in args.set)
    overrides["pen_controller.kind"] = args.kind
    cfg = load_config(overrides=overrides)
    stalls = [int(x) for x in args.stalls.split(",") if x]
    rows = []
    for stall in stalls:
        for scheduling in SCHEDULINGS:
            r = one(cfg, stall, args.every, args.duration, scheduling)
            rows.append(r)
            held = f"LOST at {r['t_lost']:.2f} s" if r["pen_lost"] else f"kept {r['held_s']:.0f} s"
            print(
                f"stall {stall:4d} ms every {args.every:g} s, {scheduling:15s}: {held}, q_max {r['q_max']:.3f} rad",
                flush=True,
            )
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        width = 0.38
        for j, scheduling in enumerate(SCHEDULINGS):
            held_s = [r["held_s"] for r in rows if r["scheduling"] == scheduling]
            ax.bar([i + (j - 0.5) * width for i in range(len(stalls))], held_s, width, label=scheduling)
        ax.set_xticks(range(len(stalls)), [str(s) for s in stalls])
        ax.set_xlabel(f"sensing stall [ms], one every {args.every:g} s from t = {START_S:g} s")
        ax.set_ylabel("pen held [s]")
        ax.set_ylim(0, args.duration * 1.05)
        ax.set_title(f"{args.kind} controller: who commands while samples stall")
        ax.legend(loc="lower left")
        fig.tight_layout()
        fig.savefig(args.png, dpi=120)
    print(json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
