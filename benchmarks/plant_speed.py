#!/usr/bin/env python3
"""Plant speed: simulated seconds per wall second for 5 s of a grasped,
oscillating pen (pen_lab.core.exercises.driven_grasp) at the configured step,
on one core.  JIT compile (or cache load) time is reported apart.

    .venv/bin/python benchmarks/plant_speed.py [--duration S] [--repeat N] [--compare] [--set key=value ...]

Last line: JSON with realtime_factor (best of --repeat), realtime_factor_cpu (the same on the
process's CPU time, for a machine shared with other load), target_realtime_factor,
ok, jit_s, step_s; exit code 1 when the target (60x real time, issue 10) is missed.
``--compare`` also runs the same workload with ``timing.locate_events: false``,
interleaved with the located runs (so that both see the same machine load), and
adds realtime_factor_unlocated and ratio_located_over_unlocated (issue 10: at
least TARGET_LOCATED_RATIO) to the JSON; ok then also needs that ratio.
"""

from __future__ import annotations

import argparse
import json
import time

from pen_common.core.params import load_config

#: simulated seconds per wall second the plant must reach (docs/results.md, "The plant")
TARGET_REALTIME_FACTOR = 60.0
#: real-time factor with located events over that without, measured side by side (issue 10)
TARGET_LOCATED_RATIO = 0.75


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--compare", action="store_true", help="also time timing.locate_events=false, side by side (issue 10)"
    )
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter (repeatable), e.g. timing.physics_step=2e-05",
    )
    args = ap.parse_args()
    t0 = time.perf_counter()
    from pen_lab.core.exercises import driven_grasp  # imports (and JIT-loads) the kernel

    cfg = load_config(overrides=args.overrides)
    driven_grasp(cfg, duration=0.002)  # compile or load from the numba cache
    jit_s = time.perf_counter() - t0
    unlocated = cfg.with_overrides({"timing.locate_events": False})
    walls, walls_unlocated, cpus = [], [], []
    for _ in range(args.repeat):
        t1, c1 = time.perf_counter(), time.process_time()
        plant, _ = driven_grasp(cfg, duration=args.duration)
        walls.append(time.perf_counter() - t1)
        cpus.append(time.process_time() - c1)
        if args.compare:
            t1 = time.perf_counter()
            plant_unlocated, _ = driven_grasp(unlocated, duration=args.duration)
            walls_unlocated.append(time.perf_counter() - t1)
    wall = min(walls)
    out = {
        "benchmark": "plant_speed",
        "sim_s": plant.t,
        "wall_s": wall,
        "realtime_factor": plant.t / wall,
        # on the CPU time the process got (best of --repeat): what a loaded machine's wall clock hides
        "realtime_factor_cpu": plant.t / min(cpus),
        "jit_s": jit_s,
        "step_s": cfg.get("timing.physics_step"),
        "steps": plant.steps,
        "ns_per_step": wall / plant.steps * 1e9,
        "pen_lost": plant.lost_reason() is not None,
        "target_realtime_factor": TARGET_REALTIME_FACTOR,
        "ok": plant.t / wall >= TARGET_REALTIME_FACTOR,
        "locate_events": cfg.get("timing.locate_events"),
    }
    print(
        f"{plant.t:.2f} s simulated in {wall:.3f} s wall: {out['realtime_factor']:.1f}x real time "
        f"({out['ns_per_step']:.0f} ns per {out['step_s']:g} s step); JIT/cache {jit_s:.2f} s"
    )
    if args.compare:
        factor_unlocated = plant_unlocated.t / min(walls_unlocated)
        out["realtime_factor_unlocated"] = factor_unlocated
        out["ratio_located_over_unlocated"] = out["realtime_factor"] / factor_unlocated
        out["target_located_ratio"] = TARGET_LOCATED_RATIO
        out["ok"] = out["ok"] and out["ratio_located_over_unlocated"] >= TARGET_LOCATED_RATIO
        print(
            f"without event location: {factor_unlocated:.1f}x real time; "
            f"located / unlocated = {out['ratio_located_over_unlocated']:.3f} (target >= {TARGET_LOCATED_RATIO})"
        )
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
