"""make test's two phases together run exactly the suite (tests/conftest.py): every test once, the
``exclusive`` ones (pytest's own ``-m exclusive`` is the check) in the second phase and no other there."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow  # four collections of the whole suite


def _collected(*args: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode in (0, 5), done.stdout[-2000:] + done.stderr[-2000:]
    return [line for line in done.stdout.splitlines() if "::" in line]


def test_the_two_phases_partition_the_suite_and_the_second_holds_the_exclusive_tests():
    everything = _collected()
    shared, alone = _collected("--exclusive=skip"), _collected("--exclusive=only")
    assert len(everything) == len(set(everything)) > 700
    assert not set(shared) & set(alone)
    assert sorted(shared + alone) == sorted(everything)
    assert sorted(alone) == sorted(_collected("-m", "exclusive")) and alone
