"""make test's two phases together run exactly the suite (tests/conftest.py): every test once, the
``exclusive`` ones in the second phase and no other there.

Three collections of the whole suite: a plain one (the reference), then one per phase; in each, the
plugin ``tests/phase_report.py`` records what was found before any selection and what was kept.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow  # three collections of the whole suite


def _collected(tmp_path: Path, phase: str) -> dict:
    report = tmp_path / f"{phase}.json"
    pythonpath = os.pathsep.join(p for p in (str(REPO / "tests"), os.environ.get("PYTHONPATH")) if p)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "-p", "phase_report"]
        + [f"--exclusive={phase}"],
        cwd=REPO,
        env=dict(os.environ, PHASE_REPORT=str(report), PYTHONPATH=pythonpath),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode in (0, 5), done.stdout[-2000:] + done.stderr[-2000:]
    printed = [line for line in done.stdout.splitlines() if "::" in line]
    got = json.loads(report.read_text())
    assert printed == got["kept"], "the plugin's record is not what pytest collected"
    return got


def test_the_two_phases_partition_the_suite_and_the_second_holds_the_exclusive_tests(tmp_path):
    plain = _collected(tmp_path, "include")
    everything = plain["kept"]
    assert len(everything) == len(set(everything)) > 700
    skip, only = _collected(tmp_path, "skip"), _collected(tmp_path, "only")
    assert sorted(skip["found"]) == sorted(everything)
    # the second phase imports only the modules that name the marker (tests/conftest.py); what it keeps is
    # checked against every marked test of the plain collection below
    assert set(only["found"]) < set(everything)
    shared, alone = skip["kept"], only["kept"]
    assert not set(shared) & set(alone)
    assert sorted(shared + alone) == sorted(everything)
    marked = [nodeid for nodeid, names in plain["markers"].items() if "exclusive" in names]
    assert alone and sorted(alone) == sorted(marked)
