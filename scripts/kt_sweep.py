"""Sweep the pen-angle stiffness K_T (and damping D_T) of eq 5.10 at the default
oscillation (A = 0.7 rad, ω = 19 rad/s, in-process, 20 s by default: a slow
growth shows only after 5 s) and print q_max, θ_max, q_max over the last 2 s
and whether the grasp is kept: the evidence behind assumption [A-KT]
(docs/model.md).  Usage:

    python scripts/kt_sweep.py [--duration S] [--stiffness K ...] [--damping D ...] [--set key=value ...]

Last line: JSON list of rows.
"""
from __future__ import annotations

import argparse
import json

from pen_common.params import load_config
from pen_hand.inprocess import run

import numpy as np

STIFFNESS = (10.0, 0.01, 0.004, 0.003, 0.002, 0.0015, 0.001, 0.0005)
DAMPING = (0.0, 5e-5, 1e-4, 2e-4)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--stiffness", type=float, nargs="*", default=STIFFNESS)
    ap.add_argument("--damping", type=float, nargs="*", default=DAMPING)
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    base = load_config(overrides=args.set)
    rows = []
    print(f"{'K_T [N m/rad]':>14} {'D_T [N m s/rad]':>16} {'q_max':>7} {'theta_max':>9} {'q_last2s':>8} "
          f"{'kept':>5} {'t_lost':>7} {'rms q err':>9}")
    for kt in args.stiffness:
        for dt in args.damping:
            cfg = base.with_overrides({"pen_controller.manipulation.stiffness": kt,
                                       "pen_controller.manipulation.damping": dt})
            tr = run(cfg, duration=args.duration)
            s = tr.summary()
            t, q = tr.fine["t"], tr.fine["pen_angle"]
            last = np.abs(q[t >= t[-1] - 2.0]).max() if not s["pen_lost"] else float("nan")
            row = {"K_T": kt, "D_T": dt, "q_max_last_2s": float(last),
                   **{k: s[k] for k in ("q_max", "theta_max", "pen_lost", "t_lost", "estimator_rms_q_err", "fault")}}
            rows.append(row)
            t_lost = f"{s['t_lost']:.3f}" if s["t_lost"] is not None else "-"
            print(f"{kt:14g} {dt:16g} {s['q_max']:7.3f} {s['theta_max']:9.3f} {last:8.3f} {str(not s['pen_lost']):>5} "
                  f"{t_lost:>7} {s['estimator_rms_q_err']:9.4f}" + (f"  fault: {s['fault']}" if s["fault"] else ""))
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
