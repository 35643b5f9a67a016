"""The calibration's evaluations as exact text, to prove a speed change left every result as it was.

    python benchmarks/eval_identity.py --out A.jsonl [--n 10] [--seed 1]
    PYTHONPATH=<old checkout's package dirs> python benchmarks/eval_identity.py --out B.jsonl
    python benchmarks/eval_identity.py --compare A.jsonl B.jsonl

Evaluates ``n`` round-1 sets (:func:`pen_lab.core.experiments.calibrate.candidates_random`,
:func:`~pen_lab.core.experiments.calibrate.evaluate_candidate`) and ``n`` front sets
(:func:`pen_lab.core.experiments.front.candidates`, :func:`~pen_lab.core.experiments.front.evaluate_set`,
its early rejection on) from ``seed`` and writes each result, wall times removed, as one
JSON line (floats by repr, so equal text means equal bits).  ``--compare`` names every line
that differs.  Run it with the code before a change and after, on the same machine.

Last line JSON: n (results written or compared), cpu_s (this process's CPU seconds for the
evaluations), identical (with --compare).
"""

from __future__ import annotations

import argparse
import json
import os
import time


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
    lines = evaluations(args.n, args.seed)
    cpu = time.process_time() - t0
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    print(json.dumps({"n": len(lines), "cpu_s": round(cpu, 3)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
