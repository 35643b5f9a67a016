"""The test suite's wall time in ``make test``'s two phases, and on one process for comparison.

    python benchmarks/suite_speed.py [--tier fast|all] [--jobs N] [--serial]

Runs the suite's two phases as the Makefile's ``test`` target does (tests/conftest.py): the tests
that may share the machine on ``--jobs`` pytest-xdist workers, then the ``exclusive`` ones alone;
``--serial`` also runs the same tests on one process, before, for the ratio measured in the same
minutes.  ``--tier fast`` is the fast tier (``-m "not slow"``, target :data:`TARGET_FAST_S`);
``all`` everything ``make test`` proves (target :data:`TARGET_ALL_S`).  Lint and set-up are not
included.  Wall time on a machine shared with other work: quote the load average (printed).

Last line JSON: tier, jobs, phases_s, total_s, target_s, ok, serial_s and serial_passed (or null),
ratio (or null), passed (every phase passed), load_average_1min, pythondontwritebytecode (whether
that variable was set).  Exit code 1 when a phase failed or the target
was missed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: the issue's targets [s] on this 2-core machine kind, quiet
TARGET_FAST_S, TARGET_ALL_S = 30.0, 300.0
#: pytest's exit codes that are no failure of a phase: passed, or nothing selected in it
NO_FAILURE = (0, 5)
#: pytest's exit code of a run interrupted (Ctrl-C)
INTERRUPTED = 2


def make_test_jobs() -> int:
    """The Makefile's default ``TEST_JOBS`` (its one home): the workers of ``make test``'s first phase."""
    found = re.search(r"^TEST_JOBS \?= (\d+)$", (REPO / "Makefile").read_text(), re.M)
    if found is None:
        raise SystemExit("suite_speed: no 'TEST_JOBS ?= N' line in the Makefile")
    return int(found[1])


def _pytest(args: list[str]) -> tuple[float, int]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    t0 = time.monotonic()
    code = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args], cwd=REPO, env=env
    ).returncode
    return time.monotonic() - t0, code


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tier", choices=("fast", "all"), default="fast", help="the fast tier or all (default fast)")
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="workers of the first phase (default: the Makefile's TEST_JOBS, as make test, for either tier)",
    )
    parser.add_argument("--serial", action="store_true", help="also run the same tests on one process, first")
    args = parser.parse_args(argv)
    if args.jobs is None:
        args.jobs = make_test_jobs()
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: allowed: 1 or more")
    select = ["-m", "not slow"] if args.tier == "fast" else []
    target = TARGET_FAST_S if args.tier == "fast" else TARGET_ALL_S
    load = [os.getloadavg()[0]]
    serial_s, serial_passed = None, None
    if args.serial:
        print(f"suite_speed: the {args.tier} tier on one process", flush=True)
        serial_s, code = _pytest(select)
        serial_passed = code in NO_FAILURE
        if not serial_passed:
            print(f"suite_speed: the serial run failed (pytest exit {code})", file=sys.stderr)
    phases, codes = [], []
    for name, extra in (
        ("shared", ["-n", str(args.jobs), "--dist", "loadscope", "--exclusive=skip"]),
        ("alone", ["--exclusive=only", "-n", "0"]),
    ):
        print(f"suite_speed: phase {name}", flush=True)
        seconds, code = _pytest([*select, *extra])
        phases.append(round(seconds, 1))
        codes.append(code)
        if code == INTERRUPTED:  # as make test: an interrupted first phase ends the run
            print("suite_speed: interrupted", file=sys.stderr)
            return 2
    load.append(os.getloadavg()[0])
    total = round(sum(phases), 1)
    passed = all(c in NO_FAILURE for c in codes) and not all(c == 5 for c in codes)
    ok = passed and total <= target
    print(
        f"suite_speed: {args.tier} tier, {total:.1f} s on {args.jobs} worker(s) then alone "
        f"(target {target:.0f} s: {'met' if total <= target else 'not met'})"
        + (f"; one process {serial_s:.1f} s, ratio {total / serial_s:.2f}" if serial_s else "")
        + f"; load {load[0]:.1f}-{load[1]:.1f}"
    )
    out = {
        "tier": args.tier,
        "jobs": args.jobs,
        "phases_s": phases,
        "total_s": total,
        "target_s": target,
        "ok": ok,
        "serial_s": None if serial_s is None else round(serial_s, 1),
        "serial_passed": serial_passed,
        "ratio": None if not serial_s else round(total / serial_s, 3),
        "passed": passed,
        "load_average_1min": [round(x, 2) for x in load],
        # set, it stops pytest caching its rewritten test modules: each collection costs about twice
        "pythondontwritebytecode": bool(os.environ.get("PYTHONDONTWRITEBYTECODE")),
    }
    print(json.dumps(out))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
