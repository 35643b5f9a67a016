"""Speed of the in-process closed loop: the default 5 s oscillation, after a JIT
warm-up run, must take at most 0.05 s wall (the speed issue's target; 0.5 s before it).

    python benchmarks/closed_loop_speed.py [--repeat N] [--set key=value ...]

Prints the wall time of each repeat and the per-sample cost; last line JSON
with keys wall_s (the best repeat), target_s, ok, duration_sim_s, samples,
us_per_sample, realtime_factor.  Exit code 1 when the target is missed (every
benchmark: ``ok`` in the last line, exit 1 when false).
"""

from __future__ import annotations

import argparse
import json
import time

TARGET_S = 0.05


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run

    cfg = load_config(overrides=args.set)
    t0 = time.perf_counter()
    run(cfg, duration=0.05)  # JIT warm-up (numba cache or compile)
    print(f"warm-up: {time.perf_counter() - t0:.2f} s")
    walls = []
    for i in range(args.repeat):
        t0 = time.perf_counter()
        traj = run(cfg)  # default duration (pen_hand.duration, 5 s)
        walls.append(time.perf_counter() - t0)  # whole call: set-up, loop and array packing
        s = traj.summary()
        print(
            f"repeat {i}: {walls[-1]:.3f} s wall for {s['duration_sim_s']:.2f} s simulated "
            f"(pen {'lost' if s['pen_lost'] else 'kept'})"
        )
    best = min(walls)
    out = {
        "wall_s": best,
        "target_s": TARGET_S,
        "ok": best <= TARGET_S,
        "duration_sim_s": s["duration_sim_s"],
        "samples": s["samples"],
        "us_per_sample": 1e6 * best / s["samples"],
        "realtime_factor": s["duration_sim_s"] / best,
    }
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
