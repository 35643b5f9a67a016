"""Speed of the lockstep node graph (issue 4, item 7): 5 s of sim time through
the four-process graph in at most 3 s wall after start-up, and start-up to the
first step in at most 5 s, on this 2-core machine.

    python benchmarks/graph_speed.py [--repeat N] [--duration S] [--executor events|single] [--no-barrier]

Each repeat is one ``pen-hand run`` (lockstep, a fresh run folder in a temp
dir): four node processes plus the recorder, over DDS on loopback.

* ``startup_s``: orchestrator start of the processes -> first /clock recorded
  (imports, DDS discovery, every endpoint matched);
* ``wall_s``: first /clock -> last command recorded (the run itself);
* ``tick_latency_ms_p50/_p99``: per sample, /clock received -> that sample's
  command received, at the recorder: the pipeline sim -> sensors -> estimator
  -> controller -> (recorder) latency.

Prints each repeat; last line JSON with wall_s, startup_s, tick_latency_ms_p50,
tick_latency_ms_p99 (the median repeat by wall_s), targets, ok, and each
repeat's figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WALL_TARGET_S = 3.0
STARTUP_TARGET_S = 5.0


def one_run(duration: float, executor: str, barrier: bool = True) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        env = dict(os.environ, PEN_HAND_EXECUTOR=executor, PEN_HAND_START_BARRIER="1" if barrier else "0")
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pen_hand", "run", "--duration", str(duration), "--out", str(out), "--json"],
            capture_output=True,
            text=True,
            env=env,
        )
        total = time.perf_counter() - t0
        if proc.returncode != 0:
            print(proc.stdout[-2000:], proc.stderr[-2000:], file=sys.stderr)
            raise SystemExit(f"pen-hand run failed with exit code {proc.returncode}")
        s = json.loads((out / "summary.json").read_text())
    return {
        "wall_s": s["wall_s"],
        "startup_s": s["startup_s"],
        "tick_latency_ms_p50": s["tick_latency_ms_p50"],
        "tick_latency_ms_p99": s["tick_latency_ms_p99"],
        "samples": s["samples"],
        "duration_sim_s": s["duration_sim_s"],
        "pen_lost": s["pen_lost"],
        "command_s": total,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument(
        "--no-barrier",
        action="store_true",
        help="let each node create its DDS participant as soon as it has imported (comparison)",
    )
    args = ap.parse_args()
    runs = []
    for i in range(args.repeat):
        r = one_run(args.duration, args.executor, not args.no_barrier)
        runs.append(r)
        print(
            f"repeat {i}: {r['duration_sim_s']:.2f} s simulated ({r['samples']} samples) in {r['wall_s']:.3f} s wall, "
            f"start-up {r['startup_s']:.2f} s, tick latency p50 {r['tick_latency_ms_p50']:.2f} ms "
            f"p99 {r['tick_latency_ms_p99']:.2f} ms, whole command {r['command_s']:.2f} s",
            flush=True,
        )
    median = sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2]
    out = {
        "wall_s": median["wall_s"],
        "startup_s": median["startup_s"],
        "tick_latency_ms_p50": median["tick_latency_ms_p50"],
        "tick_latency_ms_p99": median["tick_latency_ms_p99"],
        "wall_target_s": WALL_TARGET_S,
        "startup_target_s": STARTUP_TARGET_S,
        "ok": median["wall_s"] <= WALL_TARGET_S and median["startup_s"] <= STARTUP_TARGET_S,
        "duration_sim_s": median["duration_sim_s"],
        "executor": args.executor,
        "start_barrier": not args.no_barrier,
        "repeats": runs,
    }
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
