#!/usr/bin/env python3
"""Sensory and motor delays (the study's future work, section 7.2).

"a delay of over 100 milliseconds should be enough to cause the pen to slip
the fingertips' grasp."  For the default oscillation (A = 0.7 rad,
ω = 19 rad/s, 5 s, in-process), add an inbound delay (pen_sensors.delay_samples)
or an outbound delay (pen_sim.hand.command_delay_samples), or both split in
half, in whole sensor periods, and record whether the pen is kept.  Usage:

    .venv/bin/python scripts/delay_study.py [--max-ms 150] [--set key=value ...] [--png PATH]

Prints a Markdown table; last line JSON.
"""
from __future__ import annotations

import argparse
import json

from pen_common.core.params import load_config
from pen_hand.core.inprocess import run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max-ms", type=float, default=150.0)
    ap.add_argument("--step-ms", type=float, default=10.0)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--png", help="also draw q_max and the time of loss against the delay")
    args = ap.parse_args()
    base = load_config(overrides=args.overrides)
    ts = base.get("timing.sensor_period")
    rows = []
    n_max = int(round(args.max_ms * 1e-3 / ts))
    step = max(1, int(round(args.step_ms * 1e-3 / ts)))
    for n in range(0, n_max + 1, step):
        for where in ("sensory", "motor", "both"):
            if n == 0 and where != "sensory":
                continue
            inbound = n if where == "sensory" else (n // 2 if where == "both" else 0)
            outbound = n if where == "motor" else (n - n // 2 if where == "both" else 0)
            cfg = base.with_overrides({"pen_sensors.delay_samples": inbound,
                                       "pen_sim.hand.command_delay_samples": outbound})
            s = run(cfg, record_rate_hz=None).summary()
            rows.append({"delay_ms": n * ts * 1e3, "where": "none" if n == 0 else where,
                         "inbound_samples": inbound, "outbound_samples": outbound,
                         "kept": not s["pen_lost"], "t_lost": s["t_lost"], "q_max": s["q_max"],
                         "theta_max": s["theta_max"]})
    print("| total delay [ms] | where | pen | q_max [rad] | θ_max [rad] |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        pen = "kept" if r["kept"] else f"lost at {r['t_lost']:.2f} s"
        print(f"| {r['delay_ms']:.0f} | {r['where']} | {pen} | {r['q_max']:.3f} | {r['theta_max']:.3f} |")
    if args.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 3.8))
        duration = base.get("pen_hand.duration")
        for where, mk in (("sensory", "o"), ("motor", "s"), ("both", "^")):
            sel = [r for r in rows if r["where"] in (where, "none")]
            held = [duration if r["kept"] else r["t_lost"] for r in sel]
            ax.plot([r["delay_ms"] for r in sel], held, marker=mk, label=f"{where} delay")
        ax.set_xlabel("total delay [ms]")
        ax.set_ylabel("time the pen is held [s]")
        ax.set_title(f"Delays at the default oscillation (A = {base.get('reference.amplitude'):g} rad, "
                     f"ω = {base.get('reference.frequency'):g} rad/s, {duration:g} s)")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.png, dpi=110)
    print(json.dumps({"rows": rows}))


if __name__ == "__main__":
    main()
