"""The real-time node graph under load (issue 9): does the pen stay held when the machine is busy?

    .venv/bin/python benchmarks/realtime_load.py [--runs 5] [--duration 60] [--kinds predictive,study]
                                                 [--burners 2] [--set key=value ...] [--keep DIR]
                                                 [--rt-priority N] [--drain-limit S]

Runs ``pen-hand run --realtime --duration D --set pen_controller.kind=NAME --json`` RUNS times per
controller while BURNERS CPU-bound processes of normal priority keep the cores busy (one per core
by default), and reports per run whether the pen was kept, the commands held (late) and the command
age the hand measured.  Target: the delay-tolerant controller keeps the pen in every run.  Last line
JSON: the delay-tolerant controller's ``pen_lost`` (any run), ``commands_held`` (total),
``command_age_ms_p99`` (worst run), ``runs``, ``runs_pen_kept``, ``runs_on_time`` (a run is on time
when its nodes stopped and its bag closed within its duration plus ``--drain-limit`` seconds after its
first step, by summary.json's ``timing.steps_s``; the summary's decoding afterwards is reported as
``summary_s``; a run still going at four times its duration plus 120 s is stopped and counted late), ``stage_latency_ms_p99_9`` (per
pipeline stage of ``summary.json`` ``hop_latency_ms``, the worst run's 99.9th percentile [ms], with
``tick latency`` for the whole reaction), ``stalls`` (the nodes' stall probes, ``logs/<node>.stalls.json``:
stalls per node and kind, over every run) and ``controllers`` with every controller's runs.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pen_common.ros import graph
from pen_hand.ros import run_latency

DELAY_TOLERANT = "predictive"
#: seconds a run may take after its start-up beyond its duration (the recorder's end grace, the nodes'
#: stop) and still count as on time
DRAIN_LIMIT_S = 10.0


def burn() -> None:
    """A CPU-bound loop at normal priority (a stand-in for other work on a shared machine)."""
    x = 0
    while True:
        x += 1


def stage_p99_9_ms(folder: Path) -> dict[str, float]:
    """Per pipeline stage (the nodes' timing notes) and the tick latency: the run's p99.9 [ms]."""
    out = {}
    for name, d in run_latency.stage_latencies_ms(folder).items():
        out[name] = round(d["p99.9"], 2)
    ticks = run_latency.tick_latencies_ms(folder)
    if ticks:
        out["tick latency"] = round(float(np.percentile(ticks, 99.9)), 2)
    return out


def stall_counts(folder: Path) -> dict[str, dict]:
    """Per node: its stall probe's counts by kind and its longest stall [ms] (``logs/<node>.stalls.json``)."""
    out = {}
    for node in graph.NODES:
        try:
            data = json.loads((folder / "logs" / f"{node}.stalls.json").read_text())
        except (OSError, ValueError):
            continue
        longest = max(
            (r.get("late_ms") or r.get("busy_ms_at_least") or r.get("duration_ms") or 0.0 for r in data["stalls"]),
            default=0.0,
        )
        out[node] = {"counts": data.get("counts", {}), "longest_ms": longest}
    return out


def _run_itself_steps() -> tuple[str, ...]:
    """The steps of summary.json ``timing.steps_s`` from the first step to the bag closed: the run itself
    (from the run's own list of steps, :data:`pen_hand.ros.run_finish.RUN_STEPS`)."""
    from pen_hand.ros.run_finish import RUN_STEPS

    names = [name for name, _, _ in RUN_STEPS]
    return tuple(names[names.index("stepping") : names.index("bag_close") + 1])


def run_end_s(summary: dict) -> float | None:
    """Seconds from the first step until the nodes stopped and the bag closed (the run itself, without
    the summary's decoding afterwards); None when summary.json does not say."""
    steps = (summary.get("timing") or {}).get("steps_s") or {}
    if "stepping" not in steps:
        return None
    return float(sum(steps.get(k) or 0.0 for k in _run_itself_steps()))


def run_bounded(cmd: list[str], timeout_s: float) -> tuple[int | None, str, float]:
    """Run ``cmd`` in its own session; after ``timeout_s`` SIGINT it, then SIGKILL its group. (code, stderr, wall)."""
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
        err = f"still running after {timeout_s:g} s: stopped. " + (err or "")
    return proc.returncode, err or "", time.monotonic() - t0


def one_run(
    kind: str,
    duration: float,
    overrides: list[str],
    out: Path,
    rt_priority: int = 0,
    drain_limit: float = DRAIN_LIMIT_S,
) -> dict:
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
    code, stderr, wall = run_bounded(cmd, duration * 4 + 120)
    try:
        s = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {
            "kind": kind,
            "exit_code": code,
            "error": stderr[-400:],
            "wall_s": wall,
            "on_time": False,
            "pen_lost": True,
        }
    ended = run_end_s(s)
    timing = {
        "wall_s": wall,
        "ended_after_s": None if ended is None else round(ended, 2),
        "summary_s": round(wall - float(s.get("startup_s") or 0.0) - (ended or 0.0), 2),
        "on_time": ended is not None and ended <= duration + drain_limit,
        "stage_latency_ms_p99_9": stage_p99_9_ms(out),
        "stalls": stall_counts(out),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    simulated = float(s.get("duration_sim_s") or 0.0)
    if not s.get("pen_lost") and simulated < duration - 0.02:
        # neither lost nor run to the end (interrupted, a node failed): not a kept pen
        return {
            "kind": kind,
            "exit_code": code,
            "error": f"ran {simulated:.2f} s of {duration:g} s: {s.get('failure')}",
            "pen_lost": True,
            **timing,
        }
    return {
        "kind": kind,
        "exit_code": code,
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
        **timing,
    }


def outcome(r: dict) -> str:
    """One run's line: kept or lost (when), the commands held and their age; or why it did not count."""
    if "error" in r:
        return f"NOT COUNTED as kept: {r['error']}"
    pen = f"LOST at {r['t_lost']:.2f} s" if r["pen_lost"] and r.get("t_lost") is not None else "kept"
    late = "" if r.get("on_time") else f", LATE: ended {r.get('ended_after_s')} s after its first step"
    return (
        late.lstrip(", ")
        + ("; " if late else "")
        + f"pen {pen}, commands held {r.get('commands_held')}, bridged {r.get('commands_bridged')}, "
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
    ap.add_argument(
        "--drain-limit",
        type=float,
        default=DRAIN_LIMIT_S,
        metavar="S",
        help=f"seconds after its duration (and start-up) within which a run must end to be on time (default {DRAIN_LIMIT_S:g})",
    )
    args = ap.parse_args()
    import multiprocessing as mp

    kinds = [k for k in args.kinds.split(",") if k]
    burners = [mp.Process(target=burn, daemon=True) for _ in range(args.burners)]
    for b in burners:
        b.start()
    results: dict[str, list] = {k: [] for k in kinds}
    load_start = [round(x, 2) for x in os.getloadavg()]
    try:
        with tempfile.TemporaryDirectory(prefix="pen_rt_load_") as tmp_dir:
            tmp = args.keep if args.keep is not None else Path(tmp_dir)
            tmp.mkdir(parents=True, exist_ok=True)
            for i in range(args.runs):
                for kind in kinds:
                    r = one_run(
                        kind, args.duration, args.set, Path(tmp) / f"{kind}-{i}", args.rt_priority, args.drain_limit
                    )
                    results[kind].append(r)
                    print(f"run {i + 1}/{args.runs} {kind:>10}: {outcome(r)}", flush=True)
    finally:
        for b in burners:
            b.terminate()
    main_kind = kinds[0]
    rs = results[main_kind]
    ages = [r["command_age_ms_p99"] for r in rs if r.get("command_age_ms_p99") is not None]
    worst: dict[str, float] = {}
    for r in rs:
        for stage, v in (r.get("stage_latency_ms_p99_9") or {}).items():
            worst[stage] = max(worst.get(stage, 0.0), v)
    stalls: dict[str, dict] = {}
    for r in rs:
        for node, st in (r.get("stalls") or {}).items():
            acc = stalls.setdefault(node, {"longest_ms": 0.0})
            acc["longest_ms"] = max(acc["longest_ms"], st["longest_ms"])
            for k, n in st["counts"].items():
                acc[k] = acc.get(k, 0) + n
    out = {
        "controller": main_kind,
        "pen_lost": any(r["pen_lost"] for r in rs),
        "commands_held": sum(r.get("commands_held") or 0 for r in rs),
        "command_age_ms_p99": max(ages) if ages else None,
        "runs": len(rs),
        "runs_pen_kept": sum(not r["pen_lost"] for r in rs),
        "runs_on_time": sum(bool(r.get("on_time")) for r in rs),
        "ok": all(not r["pen_lost"] and r.get("on_time") for r in rs),
        "stage_latency_ms_p99_9": worst,
        "stalls": stalls,
        "load_average_start": load_start,
        "load_average_end": [round(x, 2) for x in os.getloadavg()],
        "burners": args.burners,
        "rt_priority": args.rt_priority,
        "duration_s": args.duration,
        "drain_limit_s": args.drain_limit,
        "controllers": {
            k: {"runs": len(v), "runs_pen_kept": sum(not r["pen_lost"] for r in v), "details": v}
            for k, v in results.items()
        },
    }
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
