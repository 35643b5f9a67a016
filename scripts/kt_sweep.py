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

import numpy as np

from pen_common.core.params import load_config
from pen_hand.core.inprocess import run

STIFFNESS = (10.0, 0.01, 0.004, 0.003, 0.002, 0.0015, 0.001, 0.0005)
DAMPING = (0.0, 5e-5, 1e-4, 2e-4)


def flutter_bound(cfg) -> dict:
    """Largest K_T for which T = K_T (q_r - q) on the wrist, coupled to the pen by the
    contact stiffness k_c, keeps real oscillation frequencies (no damping anywhere):
    I_w I_p s^4 + k_c (I_w + I_p) s^2 + K_T k_c = 0 has s^2 real and negative iff
    K_T <= k_c (I_w + I_p)^2 / (4 I_w I_p).  k_c is the linearised torque of the two
    normal forces per radian of alpha (eqs 6.3-6.4) at the grasp's delta* (eq 5.6)."""
    g, m_p, mu = cfg.get("gravity"), cfg.get("pen.mass"), cfg.get("friction.mu_dynamic")
    k, a = cfg.get("contact.stiffness"), cfg.get("contact.exponent")
    reach = cfg.get("finger.tip_radius") + 0.5 * cfg.get("pen.width")
    delta = (m_p * g / (2 * mu) / k) ** (1 / a)  # eq 5.6
    k_c = 2 * k * (reach - delta) * delta**a
    r0 = cfg.get("initial.finger_upper")
    i_w = cfg.get("base.inertia") + 2 * cfg.get("finger.inertia") + 2 * cfg.get("finger.mass") * r0**2
    i_p = cfg.get("pen.inertia")
    return {"I_w": i_w, "I_p": i_p, "k_c": k_c, "delta": delta, "K_T_max": k_c * (i_w + i_p) ** 2 / (4 * i_w * i_p)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--stiffness", type=float, nargs="*", default=STIFFNESS)
    ap.add_argument("--damping", type=float, nargs="*", default=DAMPING)
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    base = load_config(overrides=args.set)
    bound = flutter_bound(base)
    print(
        "two-inertia model: wrist I_w = {I_w:.4e} kg m^2, pen I_p = {I_p:.4e} kg m^2, contact coupling "
        "k_c = 2 k (d + w/2 - delta) delta^a = {k_c:.4e} N m/rad at delta* = {delta:.3e} m (eq 6.6's numerator); "
        "undamped P control of q through k_c flutters above K_T = k_c (I_w + I_p)^2 / (4 I_w I_p) = "
        "{K_T_max:.4e} N m/rad".format(**bound)
    )
    rows = []
    print(
        f"{'K_T [N m/rad]':>14} {'D_T [N m s/rad]':>16} {'q_max':>7} {'theta_max':>9} {'q_last2s':>8} "
        f"{'kept':>5} {'t_lost':>7} {'rms q err':>9}"
    )
    for kt in args.stiffness:
        for dt in args.damping:
            cfg = base.with_overrides(
                {"pen_controller.manipulation.stiffness": kt, "pen_controller.manipulation.damping": dt}
            )
            tr = run(cfg, duration=args.duration)
            s = tr.summary()
            t, q = tr.fine["t"], tr.fine["pen_angle"]
            last = np.abs(q[t >= t[-1] - 2.0]).max() if not s["pen_lost"] else float("nan")
            row = {
                "K_T": kt,
                "D_T": dt,
                "q_max_last_2s": float(last),
                **{k: s[k] for k in ("q_max", "theta_max", "pen_lost", "t_lost", "estimator_rms_q_err", "fault")},
            }
            rows.append(row)
            t_lost = f"{s['t_lost']:.3f}" if s["t_lost"] is not None else "-"
            print(
                f"{kt:14g} {dt:16g} {s['q_max']:7.3f} {s['theta_max']:9.3f} {last:8.3f} {str(not s['pen_lost']):>5} "
                f"{t_lost:>7} {s['estimator_rms_q_err']:9.4f}" + (f"  fault: {s['fault']}" if s["fault"] else "")
            )
    print(json.dumps({"flutter_bound": bound, "rows": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
