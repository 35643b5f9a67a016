"""The timing table of docs/model.md ("Timing"): q_max, θ_max and whether the
grasp is kept at the default oscillation (A = 0.7 rad, ω = 19 rad/s, 5 s,
in-process) when sensing, estimation and control run at the physics rate, at
1 kHz and at 100 Hz (sensor period = control period), with the finger servo of
eq 5.1 in the hand (physics rate, the default architecture) or in the
controller (at the control rate, hand servo off).  Usage:

    python scripts/timing_table.py [--duration S] [--set key=value ...]

Prints a Markdown table; last line: JSON list of rows.
"""
from __future__ import annotations

import argparse
import json

from pen_common.params import load_config
from pen_hand.inprocess import run

SERVO_IN_CONTROLLER = {"pen_sim.hand.servo.center_stiffness": 0.0, "pen_sim.hand.servo.center_damping": 0.0,
                       "pen_sim.hand.servo.finger_damping": 0.0, "pen_controller.finger_servo.enabled": True}


def variants(physics_step: float):
    for servo in ("hand", "controller"):
        for label, period in (("physics rate", physics_step), ("1 kHz", 1e-3), ("100 Hz", 1e-2)):
            over = {"timing.sensor_period": period, "timing.control_period": period}
            if servo == "controller":
                over.update(SERVO_IN_CONTROLLER)
            yield servo, label, period, over


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--duration", type=float, default=5.0)
    args = ap.parse_args()
    base = load_config(overrides=args.set)
    rows = []
    print(f"A = {base.get('reference.amplitude')} rad, omega = {base.get('reference.frequency')} rad/s, "
          f"K_T = {base.get('manipulation.stiffness')}, D_T = {base.get('manipulation.damping')}, "
          f"{args.duration} s simulated\n")
    print("| eq 5.1 servo in | sensor = control rate | period [s] | q_max [rad] | θ_max [rad] | grasp | t_lost [s] | rms q̂ err [rad] | wall [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for servo, label, period, over in variants(base.get("timing.physics_step")):
        cfg = base.with_overrides(over)
        s = run(cfg, duration=args.duration).summary()
        rows.append({"servo": servo, "rate": label, "period": period, **s})
        kept = "kept" if not (s["pen_lost"] or s["fault"]) else "lost"
        t_lost = f"{s['t_lost']:.3f}" if s["t_lost"] is not None else "-"
        print(f"| {servo} | {label} | {period:g} | {s['q_max']:.3f} | {s['theta_max']:.3f} | {kept} | {t_lost} "
              f"| {s['estimator_rms_q_err']:.2e} | {s['wall_s']:.1f} |", flush=True)
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
