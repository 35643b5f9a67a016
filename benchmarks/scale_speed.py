"""Speed of the scale-out backend (issue 13): the same calibration evaluations on local
processes and on a Dask LocalCluster, 1 and 2 workers each, in one run.

The speed-up and overhead targets are judged on warm workers (the engine's
cost per task, what a long calibration pays); the cold figures (pool or
cluster start-up and each worker's first import and numba cache load
included) are printed and reported beside them.

    python benchmarks/scale_speed.py [--n 40] [--seed 1] [--set key=value ...] [--serial-only]
    python benchmarks/scale_speed.py --serial-only --breakdown [--n 8]
    python benchmarks/scale_speed.py --vs OLD_CHECKOUT [--rounds 3] [--n 8]

Evaluates the N parameter sets of ``candidates_random(N, seed)`` with
``evaluate_candidate(base_cfg, params)`` (pen_lab.core.experiments.calibrate) four
times: on local worker processes (``ProcessExecutor``; 1 worker is one worker
process, not this one) with 1 and 2 workers, and on a ``distributed.LocalCluster``
of 1 and 2 single-threaded worker processes.  The cold wall time runs from asking
for the backend to the last result, so pool / cluster start-up and each worker's
imports and numba cache load are inside it, as a user sees a short run; the warm
one times the evaluations alone, after one warm-up task per worker.  The results
must be identical on all four (wall times aside).

First, the same N evaluations run one after the other in this process, timed in CPU
seconds (``time.process_time``): ``evals_per_cpu_s`` and ``cpu_s_per_eval`` are what one
core pays per evaluation, whatever the machine's load (a search of 10 000 sets on two
cores within an hour needs ``evals_per_cpu_s`` >= 1.4).  ``--serial-only`` stops there.

``--breakdown`` (with ``--serial-only``) times the parts of those serial evaluations
(``eval_parts.py``: the kernel's physics steps and its zero-step truth evaluation, the
closed loop's other per-sample Python, each run's set-up and arrays, the points'
configurations, the rows' metrics, the scoring) and adds them to the JSON as ``parts``
(CPU seconds per evaluation).  2026-12-23 19:15-19:27, load 8-9 on the 2 cores, 4 sets
(8903 samples, 4.44 million physics steps per evaluation), the code before the per-sample
work / after it: kernel physics steps 0.94 / 0.94, the zero-step truth evaluation 0.02 /
0.01, the loop's other per-sample Python 0.46 / 0.29, run set-up and arrays 0.08 / 0.02,
point configurations 0.01 / 0.01, row metrics 0.06 / 0.05, the rest 0.002.  What is left is
the kernel's: no Python cut brings an evaluation below its physics steps (about 0.5 CPU s
on a quiet machine; the load stretches them most).

``--vs OLD_CHECKOUT`` measures this code against another checkout's (e.g. a git worktree
of the commit before a change) side by side: one process on each code (imports and warm-up
outside the timing) evaluates the same N sets, each set by both in turn (which goes first
alternates), ``--rounds`` times; it prints the ratio old / new of the CPU seconds per
evaluation of each round, their median (``speedup``), and whether the two codes' results
were identical set by set (exit 1 if not).

Last line JSON: n, evals_per_cpu_s, cpu_s_per_eval, local_1_s, local_2_s, dask_1_s, dask_2_s (warm; *_cold_s and *_startup_s too),
dask_speedup_2_over_1, local_speedup_2_over_1, dask_overhead_1 and dask_overhead_2
(dask wall / local wall - 1 at the same worker count), identical, the targets
(speedup >= 1.8, overhead <= 0.10), ok, cores; with --serial-only only n, evals_per_cpu_s,
cpu_s_per_eval, cores (and parts, samples, steps with --breakdown); with --vs: n, rounds,
cpu_s_per_eval_old, cpu_s_per_eval_new, speedup (median of the rounds' old / new),
speedup_min, speedup_max, identical, old, cores.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

SPEEDUP_TARGET = 1.8
#: one evaluation's CPU seconds (the speed issue's target: a third of what it cost when the issue was filed)
TARGET_CPU_S_PER_EVAL = 0.35
OVERHEAD_TARGET = 0.10


def warm_up(cfg) -> float:
    """A tiny closed loop: imports done, numba cache loaded (a worker task)."""
    from pen_hand.core.inprocess import run

    t0 = time.perf_counter()
    run(cfg, duration=0.05)
    return time.perf_counter() - t0


def timed(make, tasks, workers: int, cfg) -> tuple[float, float, float, dict]:
    """(cold wall, start-up, warm wall, results by index).

    Cold: from asking for the backend to the last result, with one warm-up
    task per worker first (the imports and numba cache load a spawned Dask
    worker pays and a forked pool worker inherits), as a user sees a short
    run.  Warm: the evaluations alone, every worker already warm: the engine's
    own overhead, which is what a long run pays.
    """
    from pen_lab.core.experiments.calibrate import evaluate_candidate

    t0 = time.perf_counter()
    with make() as ex:
        started = time.perf_counter() - t0
        list(ex.imap_unordered(warm_up, [(cfg,)] * workers))
        t1 = time.perf_counter()
        results = dict(ex.imap_unordered(evaluate_candidate, tasks))
        t2 = time.perf_counter()
    return t2 - t0, started, t2 - t1, results


def comparable(result: dict) -> str:
    """A result without its wall time, as exact text (floats by repr, NaN as NaN)."""
    return json.dumps({k: v for k, v in result.items() if k != "wall_s"}, sort_keys=True, default=repr)


def comparable_all(a: dict, b: dict) -> bool:
    """Whether two {index: result} maps hold the same results, wall times aside."""
    return len(a) == len(b) and all(comparable(a[i]) == comparable(b[i]) for i in b)


PACKAGES = ("pen_common", "pen_sim_node", "pen_estimator_node", "pen_controller_node", "pen_hand", "pen_lab")


def start_worker(checkout: Path, args) -> subprocess.Popen:
    """This script in ``--worker`` mode on ``checkout``'s code: it evaluates the sets it is sent."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(checkout / "src" / p) for p in PACKAGES))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--n", str(args.n), "--seed", str(args.seed)]
    for kv in args.set:
        cmd += ["--set", kv]
    proc = subprocess.Popen(cmd, env=env, cwd=checkout, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    while proc.stdout.readline().strip() != "ready":  # after its imports and warm-up
        if proc.poll() is not None:
            raise RuntimeError(f"the worker on {checkout} ended before it was ready")
    return proc


def ask(proc: subprocess.Popen, i: int) -> dict:
    """Set ``i`` evaluated by a worker: its CPU seconds and its result as exact text."""
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(f"{i}\n")
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def worker(tasks, evaluate) -> int:
    """``--worker``: evaluate the set of each index read from stdin, answer one JSON line each."""
    print("ready", flush=True)
    for line in sys.stdin:
        c0 = time.process_time()
        result = evaluate(*tasks[int(line)])
        cpu = time.process_time() - c0
        print(json.dumps({"cpu_s": cpu, "result": comparable(result)}), flush=True)
    return 0


def side_by_side(args) -> int:
    """``--vs``: this checkout against another, each set evaluated by both in turn, ``--rounds`` times."""
    new = Path(__file__).resolve().parents[1]
    old = Path(args.vs).resolve()
    if not (old / "src" / "pen_hand").is_dir():
        print(f"--vs {args.vs!r}: not a checkout of this project (no src/pen_hand); allowed: a checkout's top folder")
        return 2
    procs = {"old": start_worker(old, args), "new": start_worker(new, args)}
    pairs = []
    identical = True
    try:
        for r in range(args.rounds):
            cpu = {"old": 0.0, "new": 0.0}
            for i in range(args.n):
                # each set by both codes one after the other, the first in turn: the machine's load is shared
                answers = {
                    side: ask(procs[side], i) for side in (("old", "new") if (i + r) % 2 == 0 else ("new", "old"))
                }
                identical &= answers["old"]["result"] == answers["new"]["result"]
                for side, a in answers.items():
                    cpu[side] += a["cpu_s"]
            a, b = cpu["old"] / args.n, cpu["new"] / args.n
            pairs.append((a, b))
            print(f"round {r}: {a:.4f} CPU s per evaluation before, {b:.4f} after: x{a / b:.3f}")
    finally:
        for proc in procs.values():
            proc.communicate(timeout=60)  # stdin closed: the worker's loop ends
    ratios = [a / b for a, b in pairs]
    out = {
        "n": args.n,
        "rounds": args.rounds,
        "cpu_s_per_eval_old": round(statistics.median(a for a, _ in pairs), 4),
        "cpu_s_per_eval_new": round(statistics.median(b for _, b in pairs), 4),
        "speedup": round(statistics.median(ratios), 3),
        "speedup_min": round(min(ratios), 3),
        "speedup_max": round(max(ratios), 3),
        "identical": identical,
        "old": str(old),
        "cores": os.cpu_count() or 1,
    }
    print(f"results identical, set by set: {'yes' if identical else 'NO'}")
    print(json.dumps(out))
    return 0 if identical else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="calibration evaluations per backend (default 40)")
    ap.add_argument("--seed", type=int, default=1, help="seed of candidates_random (default 1)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a base parameter")
    ap.add_argument("--serial-only", action="store_true", help="only the in-process CPU seconds per evaluation")
    ap.add_argument("--breakdown", action="store_true", help="with --serial-only: the parts of an evaluation")
    ap.add_argument("--vs", metavar="OLD_CHECKOUT", help="measure against another checkout's code, side by side")
    ap.add_argument("--rounds", type=int, default=3, help="with --vs: rounds of (old, new) (default 3)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # --vs's evaluating process
    args = ap.parse_args()
    if args.n < 1:
        ap.error(f"--n = {args.n}: allowed: an integer >= 1")
    if args.vs:
        if args.rounds < 1:
            ap.error(f"--rounds = {args.rounds}: allowed: an integer >= 1")
        return side_by_side(args)
    from pen_hand.core.threads import SINGLE_THREADED

    for key, value in SINGLE_THREADED.items():  # as `pen-hand` does, before numpy is imported
        os.environ.setdefault(key, value)
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run
    from pen_lab.core.executor import Backend, ProcessExecutor, executor
    from pen_lab.core.experiments.calibrate import candidates_random, evaluate_candidate

    cores = os.cpu_count() or 1
    cfg = load_config(overrides=args.set)
    t0 = time.perf_counter()
    run(cfg, duration=0.05)  # compile / fill the numba cache once, outside the timings
    print(f"warm-up: {time.perf_counter() - t0:.2f} s")
    tasks = [(cfg, params) for _cid, params in candidates_random(args.n, args.seed)]
    if args.worker:
        return worker(tasks, evaluate_candidate)
    c0 = time.process_time()
    serial = {i: evaluate_candidate(*task) for i, task in enumerate(tasks)}
    cpu = time.process_time() - c0
    out: dict = {
        "n": args.n,
        "evals_per_cpu_s": round(args.n / cpu, 3),
        "cpu_s_per_eval": round(cpu / args.n, 4),
        "target_cpu_s_per_eval": TARGET_CPU_S_PER_EVAL,
    }
    print(f"serial  : {cpu:7.2f} CPU s for {args.n} evaluations in this process: {args.n / cpu:.3f} per CPU second")
    if args.serial_only:
        if args.breakdown:
            from eval_parts import breakdown  # type: ignore[import-not-found]  # a sibling file (benchmarks/ is no package)

            parts = breakdown(tasks, evaluate_candidate)
            print(f"parts (CPU s per evaluation of {parts['cpu_s_per_eval']:.3f}, timers on):")
            for name, value in parts["parts"].items():
                print(f"  {name:22s} {value:7.3f}")
            print(f"  ({parts['samples']} samples and {parts['steps']} physics steps per evaluation)")
            out |= {"parts": parts["parts"], "samples": parts["samples"], "steps": parts["steps"]}
        print(json.dumps(out | {"cores": cores}))
        return 0
    backends = {
        # pairs at the same worker count run one after the other: the machine's load changes slowly
        "local_1": lambda: ProcessExecutor(1),
        "dask_1": lambda: executor(Backend(workers=1), tasks=len(tasks)),
        "local_2": lambda: ProcessExecutor(2),
        "dask_2": lambda: executor(Backend(workers=2), tasks=len(tasks)),
    }
    results = {}
    for name, make in backends.items():
        wall, started, warm, results[name] = timed(make, tasks, int(name[-1]), cfg)
        out[f"{name}_s"] = round(warm, 3)
        out[f"{name}_cold_s"] = round(wall, 3)
        out[f"{name}_startup_s"] = round(started, 3)
        print(
            f"{name:8s}: {warm:7.2f} s for {args.n} evaluations on warm workers; {wall:7.2f} s cold "
            f"(start-up {started:.2f} s, then one warm-up task per worker)"
        )
    ref = results["local_1"]
    identical = comparable_all(serial, ref) and all(
        len(r) == len(ref) and all(comparable(r[i]) == comparable(ref[i]) for i in ref) for r in results.values()
    )
    out["dask_speedup_2_over_1"] = round(out["dask_1_s"] / out["dask_2_s"], 3)
    out["local_speedup_2_over_1"] = round(out["local_1_s"] / out["local_2_s"], 3)
    for w in (1, 2):
        out[f"dask_overhead_{w}"] = round(out[f"dask_{w}_s"] / out[f"local_{w}_s"] - 1, 3)
        out[f"dask_overhead_cold_{w}"] = round(out[f"dask_{w}_cold_s"] / out[f"local_{w}_cold_s"] - 1, 3)
    scores = sorted((r["total"] for r in ref.values()), reverse=True)
    print(
        f"speed-up 2 over 1 worker: Dask x{out['dask_speedup_2_over_1']:.2f} (target >= {SPEEDUP_TARGET:g}), "
        f"local x{out['local_speedup_2_over_1']:.2f}"
    )
    print(
        f"Dask overhead against local processes: {out['dask_overhead_1']:+.1%} with 1 worker, "
        f"{out['dask_overhead_2']:+.1%} with 2 (target <= {OVERHEAD_TARGET:.0%}); cold (start-up and "
        f"warm-up included) {out['dask_overhead_cold_1']:+.1%} and {out['dask_overhead_cold_2']:+.1%}"
    )
    print(
        f"results identical on all four backends: {'yes' if identical else 'NO'} "
        f"(best score {scores[0]:.2f} / 6 of {len(scores)})"
    )
    ok = (
        identical
        and out["dask_speedup_2_over_1"] >= SPEEDUP_TARGET
        and max(out["dask_overhead_1"], out["dask_overhead_2"]) <= OVERHEAD_TARGET
    )
    out.update(
        identical=identical,
        speedup_target=SPEEDUP_TARGET,
        overhead_target=OVERHEAD_TARGET,
        ok=ok,
        cores=cores,
    )
    print(json.dumps(out))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
