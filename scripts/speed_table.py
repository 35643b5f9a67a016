"""The README's speed table: what a user waits for, now against its target, from the benchmarks' own output.

    python scripts/speed_table.py             # the table, from the recorded results in benchmarks/results/
    python scripts/speed_table.py --measure   # run the benchmarks, record their results there, rewrite README's table
    python scripts/speed_table.py --measure --only closed_loop   # one of them (names: --list)
    python scripts/speed_table.py --readme    # only rewrite README's (and docs/results.md's) table

Each benchmark prints its figures and its targets as JSON on its last line; ``--measure``
runs it (``benchmarks/<script>`` with the arguments below; its output passes through) and,
once every one has run, writes that line, with the command, the time and the 1-minute
load average before and after, to ``benchmarks/results/<name>.json``, then the table into
the blocks of README.md and docs/results.md that tests/test_docs_numbers.py checks against
this script.  The figures are the machine's at that time, under the load the table gives:
compare ratios taken in one run, not numbers across days.  Exit 1 when a benchmark printed
no JSON (the others are recorded).  Last line: JSON ``{"rows": [...]}``.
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
#: where the table's copies in README.md and docs/results.md start (tests/test_docs_numbers.py checks them)
README_MARK = "<!-- from: python scripts/speed_table.py -->"

#: name -> (what a user waits for, the benchmark and its arguments); the order of the table
BENCHMARKS = {
    "graph": ("`pen-hand run` (5 s lockstep), whole command", ["graph_speed.py", "--repeat", "3"]),
    "graph_served": (
        "the same, its nodes forked by a running node server (`$PEN_HAND_NODE_SERVER`)",
        ["graph_speed.py", "--repeat", "3", "--node-server"],
    ),
    "compile": ("first run's numba compile, paid at set-up", ["compile_speed.py"]),
    "evaluation": ("one calibration evaluation", ["scale_speed.py", "--serial-only", "--n", "8"]),
    "closed_loop": ("closed loop in-process, 5 s", ["closed_loop_speed.py"]),
    "fast_tier": (
        'fast tier, `pytest -m "not slow"`, in make test\'s two phases',
        ["suite_speed.py", "--tier", "fast"],
    ),
    "suite": ("`make test`'s pytest, both phases", ["suite_speed.py", "--tier", "all"]),
}


def _figures(name: str, r: dict) -> tuple[str, str, bool]:
    """(now, target, met) of one benchmark's last-line JSON ``r``, judged by the targets it printed."""
    if name in ("graph", "graph_served"):
        stepping = r["budget_s"]["stepping"]
        # two decimals: 1.05 s of stepping shown as "1.0 s" read as a target met
        now = f"{r['command_s']:.1f} s; stepping {stepping:.2f} s, start-up {r['startup_s']:.2f} s"
        target = (
            f"≤ {r['command_target_s']:g} s; stepping ≤ {r['stepping_target_s']:g} s, "
            f"start-up ≤ {r['startup_target_s']:g} s"
        )
        return now, target, bool(r["ok"])
    if name == "compile":
        return (
            f"{r['cpu_s']:.1f} s of CPU",
            f"≤ {r['target_cpu_s']:g} s of CPU, nothing left to the first run",
            bool(r["ok"]),
        )
    if name == "evaluation":
        cpu, target = r["cpu_s_per_eval"], r["target_cpu_s_per_eval"]
        return f"{cpu:.2f} CPU s", f"≤ {target:g} CPU s", cpu <= target
    if name == "closed_loop":
        return f"{r['wall_s']:.3f} s", f"≤ {r['target_s']:g} s", bool(r["ok"])
    if name in ("fast_tier", "suite"):
        phases = " + ".join(f"{p:.0f}" for p in r["phases_s"])
        failed = "" if r["passed"] else ", a test FAILED"
        return f"{r['total_s']:.0f} s ({phases}{failed})", f"≤ {r['target_s']:g} s", bool(r["ok"])
    raise KeyError(name)


def measure(name: str) -> dict | None:
    """Run benchmark ``name`` (its output passing through) and return its record; None when it printed no JSON."""
    _, argv = BENCHMARKS[name]
    cmd = [sys.executable, str(ROOT / "benchmarks" / argv[0]), *argv[1:]]
    print(f"speed_table: {name}: python benchmarks/{' '.join(argv)}", file=sys.stderr, flush=True)
    load_before = os.getloadavg()[0]
    last = ""
    with subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True) as proc:
        assert proc.stdout is not None
        for line in proc.stdout:
            print(line, end="", file=sys.stderr, flush=True)
            if line.strip():
                last = line
    try:
        result = json.loads(last)
    except ValueError:
        print(f"speed_table: {name} printed no JSON last line (exit {proc.returncode}): not recorded", file=sys.stderr)
        return None
    return {
        "command": f"python benchmarks/{' '.join(argv)}",
        "at": datetime.datetime.now().astimezone().isoformat(timespec="minutes"),
        "load_average_1min": [round(load_before, 1), round(os.getloadavg()[0], 1)],
        "result": result,
    }


def write_blocks(text: str) -> None:
    """The table into the block of README.md and of docs/results.md that starts with :data:`README_MARK`."""
    block = re.compile(re.escape(README_MARK) + r"\n.*?(?=<!-- end -->)", re.S)
    for doc in (ROOT / "README.md", ROOT / "docs" / "results.md"):
        old = doc.read_text()
        if not block.search(old):
            raise SystemExit(f"speed_table: {doc.relative_to(ROOT)} has no block that starts with {README_MARK}")
        doc.write_text(block.sub(lambda _: f"{README_MARK}\n{text}\n", old, count=1))


def table(records: dict[str, dict]) -> tuple[str, list[dict]]:
    """The Markdown table of the recorded benchmarks, in :data:`BENCHMARKS` order, and its rows."""
    lines = [
        "| what a user waits for | now | target (quiet machine) | met | measured (1-min load before-after) |",
        "| --- | --- | --- | --- | --- |",
    ]
    rows = []
    for name, (what, _) in BENCHMARKS.items():
        rec = records.get(name)
        if rec is None:
            lines.append(f"| {what} | not measured | | | |")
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
    ap.add_argument("--measure", action="store_true", help="run the benchmarks, record them, rewrite the tables")
    ap.add_argument("--only", action="append", choices=list(BENCHMARKS), help="with --measure: only these")
    ap.add_argument("--list", action="store_true", help="the benchmarks' names and commands, then exit")
    ap.add_argument("--readme", action="store_true", help="rewrite README.md's and docs/results.md's table")
    args = ap.parse_args()
    if args.only and not args.measure:
        ap.error("--only needs --measure")
    if args.list:
        for name, (what, argv) in BENCHMARKS.items():
            print(f"{name}: {what}: python benchmarks/{' '.join(argv)}")
        return 0
    missed = []
    if args.measure:
        # every benchmark first, then every file: the suite's own docs check must see the old table and files
        done = {name: measure(name) for name in args.only or list(BENCHMARKS)}
        RESULTS.mkdir(parents=True, exist_ok=True)
        for name, record in done.items():
            if record is None:
                missed.append(name)
            else:
                (RESULTS / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    records = {p.stem: json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json")) if p.stem in BENCHMARKS}
    text, rows = table(records)
    if args.measure or args.readme:
        write_blocks(text)
    print(text)
    print(json.dumps({"rows": rows, "not_recorded": missed}))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
