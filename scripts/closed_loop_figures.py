"""Figures of the closed loop in-process (docs/model.md "Controller", docs/results.md
"Closed loop in-process"): the default oscillation's summary, the same over
20 s (does it settle or grow?), and the finger centre-point sag with the pen
held still (A = 0).  Asserted in tests/test_closed_loop.py.

    python scripts/closed_loop_figures.py [--set key=value ...]

Last line: JSON of the figures.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from pen_common.core.params import load_config
from pen_hand.core.inprocess import run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    cfg = load_config(overrides=args.set)
    out = {}
    default = run(cfg)
    out["default"] = default.summary()
    f = default.fine
    out["default"]["pen_centre_max_distance_m"] = float(np.hypot(f["pen_x"], f["pen_y"]).max())
    long = run(cfg, duration=20.0)
    t, q = long.fine["t"], long.fine["pen_angle"]
    out["long"] = {
        "pen_lost": long.pen_lost,
        "t_lost": long.t_lost,
        "q_max_per_5s": [
            float(np.abs(q[(t > a) & (t <= a + 5)]).max()) if np.any((t > a) & (t <= a + 5)) else None
            for a in (0, 5, 10, 15)
        ],
    }
    still = run(cfg.with_overrides({"reference.amplitude": 0.0}), duration=1.0)
    centre = 0.5 * (still.truth["finger_upper"] - still.truth["finger_lower"])
    m_p, m_f, g = cfg.get("pen.mass"), cfg.get("finger.mass"), cfg.get("gravity")
    kpf = cfg.get("hand.servo.center_stiffness")
    out["sag"] = {
        "centre_point_m": float(centre[-1]),
        "pen_y_m": float(still.truth["pen_y"][-1]),
        "predicted_both_fingers_m": -(m_p + 2 * m_f) * g / (2 * kpf),
        "study_eq_5_2_m": -(m_p + 2 * m_f) * g / kpf,
    }
    for part, figs in out.items():
        print(part)
        for k, v in figs.items():
            print(f"  {k:28s} {v:.5g}" if isinstance(v, float) else f"  {k:28s} {v}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
