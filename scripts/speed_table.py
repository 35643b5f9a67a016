"""The README's speed table: what a user waits for, now against its target, from the benchmarks' own output.

    python scripts/speed_table.py             # the table, from the recorded results in benchmarks/results/
    python scripts/speed_table.py --measure   # run the benchmarks first and record their results there
    python scripts/speed_table.py --measure --only closed_loop   # one of them (names: --list)
    python scripts/speed_table.py --readme    # and write the table into README.md's block

Each benchmark prints its figures as JSON on its last line; ``--measure`` runs it
(``benchmarks/<script>`` with the arguments below) and writes that line, with the command,
the time and the load average before and after, to ``benchmarks/results/<name>.json``.
The table is made from those files alone, so the README's copy (checked by
tests/test_docs_numbers.py) changes only when they are measured again: the figures are
the machine's at that time, under the load the table gives; compare ratios taken in one
run, not numbers across days.  Last line: JSON ``{"rows": [...]}``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
#: where README.md's copy of the table starts (tests/test_docs_numbers.py checks it against this script)
README_MARK = "<!-- from: python scripts/speed_table.py -->"

#: name -> (what a user waits for, the benchmark and its arguments); the order of the table
BENCHMARKS = {
    "graph": ("`pen-hand run` (5 s lockstep), whole command", ["graph_speed.py", "--repeat", "3"]),
    "compile": ("first run's numba compile, paid at set-up", ["compile_speed.py"]),
    "evaluation": ("one calibration evaluation", ["scale_speed.py", "--serial-only", "--n", "8"]),
    "closed_loop": ("closed loop in-process, 5 s", ["closed_loop_speed.py"]),
    "fast_tier": ('fast tier, `pytest -m "not slow"` as make test runs it', ["suite_speed.py", "--tier", "fast"]),
    "suite": ("`make test`'s pytest, both phases", ["suite_speed.py", "--tier", "all"]),
}

#: the closed loop's target [s of wall for 5 s simulated] (closed_loop_speed.py judges against 0.5 s)
CLOSED_LOOP_TARGET_S = 0.05


def _figures(name: str, r: dict) -> tuple[str, str, bool]:
    """(now, target, met) of one benchmark's last-line JSON ``r``."""
    if name == "graph":
        b = r["budget_s"]
        start = b["process_start"] + b["discovery"]
        now = f"{r['command_s']:.1f} s; stepping {b['stepping']:.1f} s, start-up {start:.1f} s"
        return now, "≤ 3 s; stepping ≤ 1 s, start-up ≤ 1 s", r["command_s"] <= 3 and b["stepping"] <= 1 and start <= 1
    if name == "compile":
        return f"{r['cpu_s']:.1f} s of CPU", f"≤ {r['target_cpu_s']:g} s of CPU", bool(r["ok"])
    if name == "evaluation":
        cpu = r["cpu_s_per_eval"]
        return f"{cpu:.2f} CPU s", "≤ 0.35 CPU s (10 000 sets in 1 h on 2 cores)", cpu <= 0.35
    if name == "closed_loop":  # the target, ten times the benchmark's own older one
        return f"{r['wall_s']:.3f} s", f"≤ {CLOSED_LOOP_TARGET_S:g} s", r["wall_s"] <= CLOSED_LOOP_TARGET_S
    if name in ("fast_tier", "suite"):
        phases = " + ".join(f"{p:.0f}" for p in r["phases_s"])
        passed = "" if r["passed"] else " (FAILED)"
        return f"{r['total_s']:.0f} s ({phases}){passed}", f"≤ {r['target_s']:g} s", bool(r["ok"])
    raise KeyError(name)


def measure(name: str) -> dict:
    """Run benchmark ``name`` and record its last line; returns the record."""
    _, argv = BENCHMARKS[name]
    cmd = [sys.executable, str(ROOT / "benchmarks" / argv[0]), *argv[1:]]
    print(f"speed_table: {name}: python benchmarks/{' '.join(argv)}", file=sys.stderr, flush=True)
    load_before = os.getloadavg()[0]
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    lines = done.stdout.strip().splitlines()
    try:
        result = json.loads(lines[-1])
    except (IndexError, ValueError):
        raise SystemExit(f"speed_table: {name} printed no JSON last line (exit {done.returncode})") from None
    record = {
        "command": f"python benchmarks/{' '.join(argv)}",
        "at": datetime.datetime.now().astimezone().isoformat(timespec="minutes"),
        "load_average_1min": [round(load_before, 1), round(os.getloadavg()[0], 1)],
        "result": result,
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def table(records: dict[str, dict]) -> tuple[str, list[dict]]:
    """The Markdown table of the recorded benchmarks, in :data:`BENCHMARKS` order, and its rows."""
    lines = [
        "| what a user waits for | now | target (quiet machine) | met | measured (load) |",
        "| --- | --- | --- | --- | --- |",
    ]
    rows = []
    for name, (what, _) in BENCHMARKS.items():
        rec = records.get(name)
        if rec is None:
            continue
        now, target, met = _figures(name, rec["result"])
        lo, hi = rec["load_average_1min"]
        when = f"{rec['at'][:16].replace('T', ' ')} ({lo:g}-{hi:g})"
        lines.append(f"| {what} | {now} | {target} | {'yes' if met else 'no'} | {when} |")
        rows.append(
            {"name": name, "now": now, "target": target, "met": met, "command": rec["command"], "at": rec["at"]}
        )
    return "\n".join(lines), rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--measure", action="store_true", help="run the benchmarks first and record their results")
    ap.add_argument("--only", action="append", choices=list(BENCHMARKS), help="with --measure: only these")
    ap.add_argument("--list", action="store_true", help="the benchmarks' names and commands, then exit")
    ap.add_argument("--readme", action="store_true", help="write the table into README.md's block")
    args = ap.parse_args()
    if args.list:
        for name, (what, argv) in BENCHMARKS.items():
            print(f"{name}: {what}: python benchmarks/{' '.join(argv)}")
        return 0
    if args.measure:
        for name in args.only or list(BENCHMARKS):
            measure(name)
    records = {p.stem: json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json")) if p.stem in BENCHMARKS}
    text, rows = table(records)
    if args.readme:
        readme = ROOT / "README.md"
        block = re.compile(re.escape(README_MARK) + r"\n.*?(?=<!-- end -->)", re.S)
        old = readme.read_text()
        if not block.search(old):
            raise SystemExit(f"speed_table: README.md has no block that starts with {README_MARK}")
        readme.write_text(block.sub(lambda _: f"{README_MARK}\n{text}\n", old, count=1))
    print(text)
    print(json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
