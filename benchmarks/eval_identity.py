"""The calibration's evaluations as exact text, to prove a speed change left every result as it was.

    python benchmarks/eval_identity.py --out A.jsonl [--n 10] [--seed 1]
    PYTHONPATH=<old checkout's package dirs> python benchmarks/eval_identity.py --out B.jsonl
    python benchmarks/eval_identity.py --compare A.jsonl B.jsonl

Evaluates ``n`` round-1 sets (:func:`pen_lab.core.experiments.calibrate.candidates_random`,
:func:`~pen_lab.core.experiments.calibrate.evaluate_candidate`) and ``n`` front sets
(:func:`pen_lab.core.experiments.front.candidates`, :func:`~pen_lab.core.experiments.front.evaluate_set`,
its early rejection on) from ``seed`` and writes each result, wall times removed, as one
JSON line (floats by repr, so equal text means equal bits).  Then one line per closed-loop
run of :data:`RUNS` (:func:`pen_hand.core.inprocess.run` with every sample recorded, as
``pen-hand run`` records it): the SHA-256 of each of its arrays (name, dtype, shape and
bytes) and its outcome, so that a change to the loop, the plant's records or the recording
is caught in what a run writes, not only in what a search scores.  ``--compare`` names every
line that differs.  Run it with the code before a change and after, on the same machine.

Last line JSON: n (results and runs written or compared), cpu_s (this process's CPU seconds for the
evaluations and runs), identical (with --compare).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time

#: closed-loop runs fingerprinted whole: the default run, and one with every stateful part of the
#: cores switched on (seeded noise, quantisation, sensory and motor delays, a slower controller),
#: the continuous-rate controller, and the predictive controller
RUNS: tuple[tuple[str, dict, float], ...] = (
    ("default", {}, 5.0),
    (
        "imperfect",
        {
            "noise.seed": 7,
            "noise.angle": 0.002,
            "noise.force": 0.01,
            "noise.wrist_rate": 0.01,
            "quantization.force": 0.001,
            "delay_samples": 2,
            "hand.command_delay_samples": 1,
            "timing.control_period": 0.02,
        },
        2.0,
    ),
    ("continuous", {"manipulation.rate": "continuous"}, 1.0),
    ("predictive", {"pen_controller.kind": "predictive"}, 1.0),
)


def comparable(result: dict) -> str:
    """A result without its wall time, as exact text (floats by repr, NaN as NaN)."""
    return json.dumps({k: v for k, v in result.items() if k != "wall_s"}, sort_keys=True, default=repr)


def evaluations(n: int, seed: int) -> list[str]:
    """The 2n results (round-1 sets, then front sets) as exact text."""
    from pen_common.core.params import load_config
    from pen_lab.core.experiments.calibrate import candidates_random, evaluate_candidate
    from pen_lab.core.experiments.front import candidates, evaluate_set

    cfg = load_config()
    out = [comparable(evaluate_candidate(cfg, params)) for _cid, params in candidates_random(n, seed)]
    out += [comparable(evaluate_set(cfg, cand)) for cand in candidates(n, seed)]
    return out


def fingerprint(traj) -> dict:
    """A trajectory as exact text: each array's SHA-256 (dtype, shape, bytes) and the outcome."""
    import numpy as np

    arrays = {"t": traj.t} | {
        f"{group}/{name}": value
        for group in ("truth", "perception", "estimate", "command", "reference", "fine")
        for name, value in getattr(traj, group).items()
    }
    arrays["timing/command_age_ns"] = traj.timing.get("command_age_ns")
    sums = {}
    for name, value in arrays.items():
        a = np.ascontiguousarray(np.asarray(value))
        sums[name] = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()[:16]
    outcome = {k: getattr(traj, k) for k in ("pen_lost", "t_lost", "lost_reason", "fault", "t_end")}
    meta = {k: v for k, v in traj.meta.items() if k != "source"}
    return {"arrays": sums, "outcome": outcome, "meta": meta, "commands_held": traj.timing.get("commands_held")}


def trajectories() -> list[str]:
    """One line per run of :data:`RUNS`, every sample recorded (the fine rows at 1 kHz)."""
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run

    cfg = load_config()
    return [
        json.dumps({"run": name} | fingerprint(run(cfg.with_overrides(over), duration=duration)), default=repr)
        for name, over, duration in RUNS
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10, help="sets of each kind (default 10)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the candidates (default 1)")
    ap.add_argument("--out", help="write the results here (one JSON line each)")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two files written by --out")
    args = ap.parse_args()
    if args.compare:
        a, b = (open(p, encoding="utf-8").read().splitlines() for p in args.compare)
        diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        for i in diff:
            print(f"line {i + 1} differs")
        identical = len(a) == len(b) and not diff
        print(f"{len(a)} and {len(b)} results; identical: {'yes' if identical else 'NO'}")
        print(json.dumps({"n": len(a), "identical": identical}))
        return 0 if identical else 1
    if not args.out:
        ap.error("give --out FILE or --compare A B")
    from pen_hand.core.threads import SINGLE_THREADED

    for key, value in SINGLE_THREADED.items():  # as `pen-hand` does, before numpy is imported
        os.environ.setdefault(key, value)
    t0 = time.process_time()
    lines = evaluations(args.n, args.seed) + trajectories()
    cpu = time.process_time() - t0
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    print(json.dumps({"n": len(lines), "cpu_s": round(cpu, 3)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
