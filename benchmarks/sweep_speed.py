"""Speed of the full default frequency sweep (issue 5, item 7): 60 points x 5 s
(A = 0.7 rad, ω = 1..60 rad/s) in at most 60 s wall on the 2-core machine,
scaling with cores.

    python benchmarks/sweep_speed.py [--jobs N] [--no-scaling] [--set key=value ...]

Runs the sweep with N workers (default: all cores) into a fresh temporary
folder (nothing resumed), then, unless --no-scaling, once more with 1 worker,
and prints both wall times and their ratio.  Process start-up and the numba
cache load of each worker are inside the measured time, as a user sees it.
Last line JSON: wall_s (N workers), points, jobs, target_s, ok, wall_1job_s,
speedup (1-job wall / N-job wall), cores.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

TARGET_S = 5.0  # issue 13: the full default sweep under 5 s wall with 2 workers (issue 5 asked 60 s)


def timed_sweep(cfg, jobs: int) -> tuple[float, int, int]:
    from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION
    from pen_lab.core.experiments.sweep import SweepSpec, omega_grid, run_sweep

    spec = SweepSpec(omegas=omega_grid(), amplitude=AMPLITUDE, duration=DURATION)  # Figure 6.3's grid
    with tempfile.TemporaryDirectory(prefix="sweep_speed_") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(spec, cfg, os.path.join(tmp, "sweep"), jobs=jobs, progress=False, plot=True)
        wall = time.perf_counter() - t0
    lost = int(res.lost.sum())
    return wall, len(res.rows), lost


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=None, help="workers (default: all cores)")
    ap.add_argument("--no-scaling", action="store_true", help="skip the 1-worker comparison run")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run
    from pen_lab.core.experiments.defaults import DURATION

    cores = os.cpu_count() or 1
    jobs = args.jobs or cores
    cfg = load_config(overrides=args.set)
    t0 = time.perf_counter()
    run(cfg, duration=0.05)  # compile / load the numba cache once, outside the timings
    print(f"warm-up: {time.perf_counter() - t0:.2f} s")
    wall, points, lost = timed_sweep(cfg, jobs)
    print(
        f"sweep {points} points x {DURATION:g} s with {jobs} worker(s): {wall:.2f} s wall "
        f"({wall / points * 1e3:.0f} ms/point, {lost} points lost the pen), target <= {TARGET_S:g} s"
    )
    out = {
        "wall_s": round(wall, 3),
        "points": points,
        "jobs": jobs,
        "target_s": TARGET_S,
        "ok": wall <= TARGET_S,
        "cores": cores,
    }
    if not args.no_scaling and jobs > 1:
        wall1, _, _ = timed_sweep(cfg, 1)
        print(f"same sweep with 1 worker: {wall1:.2f} s wall; speed-up x{wall1 / wall:.2f} with {jobs} workers")
        out.update(wall_1job_s=round(wall1, 3), speedup=round(wall1 / wall, 3))
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
