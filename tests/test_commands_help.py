"""Every script and benchmark answers ``--help`` (argparse) instead of running: a benchmark's work can
take minutes (``compile_speed.py --help`` once ran the whole cold compile)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the programs: a file of scripts/ or benchmarks/ that runs as ``__main__`` (a helper module does not)
PROGRAMS = sorted(
    p.relative_to(ROOT).as_posix()
    for folder in ("scripts", "benchmarks")
    for p in (ROOT / folder).glob("*.py")
    if 'if __name__ == "__main__"' in p.read_text()
)


def test_the_programs_are_found():
    assert "benchmarks/compile_speed.py" in PROGRAMS and "scripts/timing_table.py" in PROGRAMS


@pytest.mark.parametrize("program", PROGRAMS)
def test_every_program_parses_its_arguments_with_argparse(program):
    # read, not run: starting each of them would cost the fast tier half a minute of CPU
    text = (ROOT / program).read_text()
    parses = "ArgumentParser(" in text or "from pen_hand.cli import main" in text  # its own parser, or pen-hand's
    assert parses, f"{program}: no argparse, so --help would run it"


def test_the_compile_benchmark_answers_help_at_once_and_refuses_an_unknown_option():
    shown = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "compile_speed.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert shown.returncode == 0 and shown.stdout.startswith("usage: compile_speed.py"), shown.stdout + shown.stderr
    assert "numba kernels: [" not in shown.stdout + shown.stderr  # no compile's progress line: nothing compiled
    bad = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "compile_speed.py"), "--fast"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "unrecognized arguments: --fast" in bad.stderr, bad.stderr
