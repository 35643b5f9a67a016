"""The real-time node graph under load (issue 9): does the pen stay held when the machine is busy?

    .venv/bin/python benchmarks/realtime_load.py [--runs 5] [--duration 60] [--kinds predictive,study]
                                                 [--burners 2] [--set key=value ...] [--keep DIR]
                                                 [--rt-priority N]

Runs ``pen-hand run --realtime --duration D --set pen_controller.kind=NAME --json`` RUNS times per
controller while BURNERS CPU-bound processes of normal priority keep the cores busy (one per core
by default), and reports per run whether the pen was kept, the commands held (late) and the command
age the hand measured.  Target: the delay-tolerant controller keeps the pen in every run.  Last line
JSON: the delay-tolerant controller's ``pen_lost`` (any run), ``commands_held`` (total),
``command_age_ms_p99`` (worst run), ``runs``, ``runs_pen_kept``, and ``controllers`` with every
controller's runs.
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

DELAY_TOLERANT = "predictive"


def burn() -> None:
    """A CPU-bound loop at normal priority (a stand-in for other work on a shared machine)."""
    x = 0
    while True:
        x += 1


def one_run(kind: str, duration: float, overrides: list[str], out: Path, rt_priority: int = 0) -> dict:
    cmd = [
        str(Path(sys.executable).parent / "pen-hand"),
        "run",
        "--realtime",
        "--duration",
        str(duration),
        "--set",
        f"pen_controller.kind={kind}",
        "--json",
        "--out",
        str(out),
    ]
    for o in overrides:
        cmd += ["--set", o]
    if rt_priority:
        cmd += ["--rt-priority", str(rt_priority)]
    if out.exists() and any(out.iterdir()):
        # pen-hand refuses a used folder: its old summary.json must not be read as this run's
        return {"kind": kind, "exit_code": None, "error": f"{out} is not empty", "wall_s": 0.0, "pen_lost": True}
    t0 = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=duration * 4 + 120)
    wall = time.monotonic() - t0
    try:
        s = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {
            "kind": kind,
            "exit_code": done.returncode,
            "error": done.stderr[-400:],
            "wall_s": wall,
            "pen_lost": True,
        }
    simulated = float(s.get("duration_sim_s") or 0.0)
    if not s.get("pen_lost") and simulated < duration - 0.02:
        # neither lost nor run to the end (interrupted, a node failed): not a kept pen
        return {
            "kind": kind,
            "exit_code": done.returncode,
            "error": f"ran {simulated:.2f} s of {duration:g} s: {s.get('failure')}",
            "wall_s": wall,
            "pen_lost": True,
        }
    return {
        "kind": kind,
        "exit_code": done.returncode,
        "pen_lost": bool(s.get("pen_lost")),
        "t_lost": s.get("t_lost"),
        "commands_held": s.get("commands_held"),
        "command_age_ms_p50": s.get("command_age_ms_p50"),
        "command_age_ms_p99": s.get("command_age_ms_p99"),
        "command_age_ms_max": s.get("command_age_ms_max"),
        "samples": s.get("samples"),
        "tick_latency_ms_p99": s.get("tick_latency_ms_p99"),
        "hop_latency_ms": s.get("hop_latency_ms"),
        "q_max": s.get("q_max"),
        "scheduling": s.get("scheduling"),
        "commands_bridged": bridged(out),
        "wall_s": wall,
    }


def outcome(r: dict) -> str:
    """One run's line: kept or lost (when), the commands held and their age; or why it did not count."""
    if "error" in r:
        return f"NOT COUNTED as kept: {r['error']}"
    pen = f"LOST at {r['t_lost']:.2f} s" if r["pen_lost"] and r.get("t_lost") is not None else "kept"
    return (
        f"pen {pen}, commands held {r.get('commands_held')}, bridged {r.get('commands_bridged')}, "
        f"command age p99 {r.get('command_age_ms_p99')} ms (max {r.get('command_age_ms_max')} ms)"
    )


def bridged(out: Path) -> int | None:
    """Commands the controller's control clock issued without a new sample (pen_controller's notes)."""
    try:
        rows = json.loads((out / "logs" / "pen_controller.timing.json").read_text())["rows"]
    except (OSError, ValueError, KeyError):
        return None
    return max((v.get("commands_bridged", 0) for _, v in rows), default=0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--duration", type=float, default=60.0, help="simulated (= wall) seconds per run")
    ap.add_argument("--kinds", default=f"{DELAY_TOLERANT},study", help="controllers, comma-separated")
    ap.add_argument("--burners", type=int, default=os.cpu_count() or 2, help="CPU-bound load processes")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        metavar="N",
        help="pass --rt-priority N to each run (SCHED_FIFO nodes; 0: normal priority, the default)",
    )
    ap.add_argument(
        "--keep",
        type=Path,
        metavar="DIR",
        help="keep each run's folder (bag, logs, summary.json) under DIR/KIND-I (default: a temporary folder, removed)",
    )
    args = ap.parse_args()
    import multiprocessing as mp

    kinds = [k for k in args.kinds.split(",") if k]
    burners = [mp.Process(target=burn, daemon=True) for _ in range(args.burners)]
    for b in burners:
        b.start()
    results: dict[str, list] = {k: [] for k in kinds}
    try:
        with tempfile.TemporaryDirectory(prefix="pen_rt_load_") as tmp_dir:
            tmp = args.keep if args.keep is not None else Path(tmp_dir)
            tmp.mkdir(parents=True, exist_ok=True)
            for i in range(args.runs):
                for kind in kinds:
                    r = one_run(kind, args.duration, args.set, Path(tmp) / f"{kind}-{i}", args.rt_priority)
                    results[kind].append(r)
                    print(f"run {i + 1}/{args.runs} {kind:>10}: {outcome(r)}", flush=True)
    finally:
        for b in burners:
            b.terminate()
    main_kind = kinds[0]
    rs = results[main_kind]
    ages = [r["command_age_ms_p99"] for r in rs if r.get("command_age_ms_p99") is not None]
    out = {
        "controller": main_kind,
        "pen_lost": any(r["pen_lost"] for r in rs),
        "commands_held": sum(r.get("commands_held") or 0 for r in rs),
        "command_age_ms_p99": max(ages) if ages else None,
        "runs": len(rs),
        "runs_pen_kept": sum(not r["pen_lost"] for r in rs),
        "ok": all(not r["pen_lost"] for r in rs),
        "burners": args.burners,
        "rt_priority": args.rt_priority,
        "duration_s": args.duration,
        "controllers": {
            k: {"runs": len(v), "runs_pen_kept": sum(not r["pen_lost"] for r in v), "details": v}
            for k, v in results.items()
        },
    }
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
