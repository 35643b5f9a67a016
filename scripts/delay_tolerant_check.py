#!/usr/bin/env python3
"""Feasibility check of a delay-tolerant structure (docs/analysis_draft.md, "Recommendations").

Not the delay-tolerant controller (that is ``pen_controller.kind: predictive``): a
subclass of the study controller, swapped into the in-process runner, that

* keeps the grasp law of eq 5.3 but with K_p,δ = 1000 N/m < a k δ̄^(a-1)
  (small gain: delay-independent grasp loop) and δ_r = 2e-4 m (more normal
  force, hence more friction damping of the pen's rolling mode);
* replaces eq 5.10's pen-angle feedback by a low-bandwidth collocated wrist
  PD, ``T = K_θ (θ_r - θ̂) + D_θ (θ̇_r - θ̂̇) + J_ff θ̈_r(t + τ_out)``, with
  ``θ_r = B(t - τ_in) sin ω(t - τ_in)``: the reference is compared with the
  measurement of the same instant and the feed-forward is advanced by the
  known outbound delay; B ramps up as ``B (1 - exp(-t / t_ramp))``.

Usage:

    .venv/bin/python scripts/delay_tolerant_check.py [--omega 12 19 25] [--delays-ms 0 100 150 200]

Markdown table; last line JSON.  About 15 s.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

import pen_hand.core.inprocess as inprocess
from pen_common.core.params import load_config
from pen_common.core.records import Command
from pen_controller_node.core.controller import ImpedanceController

IW = 2.624e-5  # wrist inertia about z0 with the fingers at the grasp [kg m²]


def make_controller(kth, dth, amp, jff, t_in, t_out, t_ramp):
    class WristFeedForward(ImpedanceController):
        def compute(self, perception, estimate, now_ns):
            grasp = super().compute(perception, estimate, now_ns)  # eq 5.3 forces (eq 5.10 torque discarded)
            t = now_ns * 1e-9
            w = self.frequency

            def env(tt):
                return amp * (1.0 - math.exp(-max(tt, 0.0) / t_ramp))

            tm = t - t_in
            th_r, thd_r = env(tm) * math.sin(w * tm), env(tm) * w * math.cos(w * tm)
            ta = t + t_out
            ff = -jff * env(ta) * w * w * math.sin(w * ta)
            torque = kth * (th_r - perception.wrist_angle) + dth * (thd_r - perception.wrist_rate) + ff
            return Command(torque, grasp.finger_upper_force, grasp.finger_lower_force, now_ns)

    return WristFeedForward


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--omega", type=float, nargs="+", default=[12.0, 19.0, 25.0])
    ap.add_argument("--delays-ms", type=float, nargs="+", default=[0.0, 100.0, 150.0, 200.0])
    ap.add_argument("--kth", type=float, default=3e-4, help="K_θ [N m/rad]")
    ap.add_argument("--dth", type=float, default=1e-4, help="D_θ [N m s/rad]")
    ap.add_argument("--amp", type=float, default=0.5, help="wrist amplitude B [rad]")
    ap.add_argument("--ramp", type=float, default=2.0, help="amplitude ramp time constant [s]")
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    base = load_config(overrides={"grasp.gain": 1000.0, "grasp.penetration_ref": 2e-4})
    ts = base.get("timing.sensor_period")
    rows = []
    original = inprocess.make_controller
    try:
        for w in args.omega:
            for dms in args.delays_ms:
                n = int(round(dms * 1e-3 / ts))
                nin, nout = n // 2, n - n // 2
                cfg = base.with_overrides(
                    {
                        "reference.frequency": w,
                        "pen_sensors.delay_samples": nin,
                        "pen_sim.hand.command_delay_samples": nout,
                    }
                )
                inprocess.make_controller = make_controller(
                    args.kth, args.dth, args.amp, IW, nin * ts, nout * ts, args.ramp
                )
                tr = inprocess.run(cfg, duration=args.duration, record_rate_hz=None)
                s = tr.summary()
                sel = tr.t > tr.t[-1] - 2.0
                rows.append(
                    {
                        "omega": w,
                        "delay_ms": n * ts * 1e3,
                        "kept": not s["pen_lost"],
                        "t_lost": s["t_lost"],
                        "q_last2s": float(np.abs(tr.truth["pen_angle"][sel]).max()),
                        "theta_last2s": float(np.abs(tr.truth["wrist_angle"][sel]).max()),
                    }
                )
    finally:
        inprocess.make_controller = original
    print(
        f"K_p,δ = 1000 N/m, δ_r = 2e-4 m, K_θ = {args.kth:g}, D_θ = {args.dth:g}, J_ff = I_w = {IW:g}, "
        f"B = {args.amp} rad (ramp {args.ramp} s), {args.duration:.0f} s runs, delay half in / half out\n"
    )
    print("| ω [rad/s] | total delay [ms] | pen | max |q| last 2 s [rad] | max |θ| last 2 s [rad] |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        pen = "kept" if r["kept"] else f"lost at {r['t_lost']:.1f} s"
        print(f"| {r['omega']:.0f} | {r['delay_ms']:.0f} | {pen} | {r['q_last2s']:.2f} | {r['theta_last2s']:.2f} |")
    print(json.dumps({"rows": rows, "args": vars(args)}))


if __name__ == "__main__":
    main()
