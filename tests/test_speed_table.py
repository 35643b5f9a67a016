"""scripts/speed_table.py: each benchmark's last-line JSON becomes its row, judged against its target."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "speed_table.py"


def _module():
    """scripts/speed_table.py as a module (scripts/ is no package)."""
    spec = importlib.util.spec_from_file_location("speed_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def _record(result: dict) -> dict:
    """A results file's content around a benchmark's last line ``result``."""
    return {
        "command": "python benchmarks/x.py",
        "at": "2026-12-24T15:00+00:00",
        "load_average_1min": [1.0, 2.0],
        "result": result,
    }


def test_rows_follow_the_benchmarks_figures_and_their_targets():
    st = _module()
    graph = {
        "command_s": 2.9,
        "startup_s": 0.9,
        "budget_s": {"stepping": 0.9},
        "command_target_s": 3.0,
        "stepping_target_s": 1.0,
        "startup_target_s": 1.0,
        "ok": True,
    }
    records = {
        "graph": _record(graph),
        "closed_loop": _record({"wall_s": 0.066, "target_s": 0.05, "ok": False}),
        "suite": _record({"phases_s": [356.0, 47.0], "total_s": 403.0, "target_s": 300, "ok": False, "passed": True}),
        "fast_tier": _record({"phases_s": [20.0, 5.0], "total_s": 25.0, "target_s": 30, "ok": False, "passed": False}),
        "evaluation": _record({"cpu_s_per_eval": 0.98, "target_cpu_s_per_eval": 0.35}),
    }
    text, rows = st.table(records)
    by_name = {r["name"]: r for r in rows}
    # the table's order; compile not measured: a row that says so
    assert [r["name"] for r in rows] == ["graph", "evaluation", "closed_loop", "fast_tier", "suite"]
    assert "| first run's numba compile, paid at set-up | not measured | | | |" in text.splitlines()
    assert by_name["graph"]["met"] and by_name["graph"]["now"] == "2.9 s; stepping 0.90 s, start-up 0.90 s"
    assert by_name["graph"]["target"] == "≤ 3 s; stepping ≤ 1 s, start-up ≤ 1 s"  # as the benchmark printed them
    assert not by_name["closed_loop"]["met"] and by_name["closed_loop"]["target"] == "≤ 0.05 s"
    assert not by_name["evaluation"]["met"] and by_name["suite"]["now"] == "403 s (356 + 47)"
    # within its time but a test failed: said, and not met (the benchmark's ok)
    assert by_name["fast_tier"]["now"] == "25 s (20 + 5, a test FAILED)" and not by_name["fast_tier"]["met"]
    assert "| 2026-12-24 15:00 (1-2) |" in text.splitlines()[2]
