"""scripts/rule_over_searches.py: the rule's order, within a bound on the fitted parameters (reads the exports)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rule(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "rule_over_searches.py"), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_bound_keeps_the_rule_s_order_and_leaves_out_only_the_sets_beyond_it():
    every = json.loads(_rule().stdout.splitlines()[-1])["ranking"]
    bounded = json.loads(_rule("--max-fitted", "3").stdout.splitlines()[-1])
    assert bounded["max_fitted"] == 3
    assert [r["id"] for r in bounded["ranking"]] == [r["id"] for r in every if r["n_fitted"] <= 3]
    assert bounded["pick"] == bounded["ranking"][0]["id"] and all(r["n_fitted"] <= 3 for r in bounded["ranking"])
    assert any(r["n_fitted"] > 3 for r in every)  # the bound leaves something out


def test_a_negative_bound_is_refused_naming_it():
    done = _rule("--max-fitted", "-1")
    assert done.returncode == 2 and "--max-fitted -1: must be >= 0" in done.stderr, done.stderr
