"""Delay tolerance of every selectable controller (issue 9): the largest total sensorimotor delay
(half sensory, half motor, whole 10 ms periods) at which the pen is kept for 20 s at the default
oscillation (A = 0.7 rad, ω = 19 rad/s), without and with 0-30 ms of uniform jitter on each channel.

    .venv/bin/python benchmarks/delay_tolerance.py [--max-ms 250] [--jobs N] [--set key=value ...]

Target: at least 100 ms, with and without jitter, for the delay-tolerant controller.  Prints one
line per controller; last line JSON
``{"controllers": {NAME: {"critical_delay_ms": X, "critical_delay_jitter_ms": Y}, ...}, "target_ms": 100, "ok": ...}``.
The figure against ω is scripts/delay_study.py's.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

TARGET_MS = 100.0
#: the controller the target applies to
DELAY_TOLERANT = "predictive"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-ms", type=float, default=250.0, help="largest total delay scanned [ms]")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: every core)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    from pen_common.core.params import load_config
    from pen_common.core.schema import CONTROLLER_KINDS
    from pen_lab.core.experiments.delays import DELAY_DURATION, JITTER_MS, critical_delays

    cfg = load_config(overrides=args.set)
    omega = cfg.controller.reference.frequency
    t0 = time.perf_counter()
    plain = critical_delays(cfg, CONTROLLER_KINDS, (omega,), max_ms=args.max_ms, jobs=args.jobs)
    jittered = critical_delays(cfg, CONTROLLER_KINDS, (omega,), max_ms=args.max_ms, jitter_ms=JITTER_MS, jobs=args.jobs)
    out = {}
    for a, b in zip(plain, jittered):
        out[a.kind] = {
            "critical_delay_ms": a.critical_ms,
            "critical_delay_jitter_ms": b.critical_ms,
            "first_lost_ms": a.first_lost_ms,
            "first_lost_jitter_ms": b.first_lost_ms,
        }
        print(
            f"{a.kind:>10}: pen kept {DELAY_DURATION:g} s up to {a.critical_ms} ms total delay "
            f"(first lost at {a.first_lost_ms} ms); with 0-{JITTER_MS:g} ms jitter per channel up to "
            f"{b.critical_ms} ms (first lost at {b.first_lost_ms} ms)"
        )
    best = out.get(DELAY_TOLERANT, {})
    ok = all((best.get(k) or 0.0) >= TARGET_MS for k in ("critical_delay_ms", "critical_delay_jitter_ms"))
    print(
        json.dumps(
            {
                "controllers": out,
                "omega": omega,
                "amplitude": cfg.controller.reference.amplitude,
                "duration_s": DELAY_DURATION,
                "jitter_ms": JITTER_MS,
                "max_ms": args.max_ms,
                "target_ms": TARGET_MS,
                "ok": ok,
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        )
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
