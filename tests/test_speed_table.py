"""scripts/speed_table.py: each benchmark's last-line JSON becomes its row, judged against its target."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "speed_table.py"


def _module():
    spec = importlib.util.spec_from_file_location("speed_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def _record(result: dict) -> dict:
    return {
        "command": "python benchmarks/x.py",
        "at": "2026-12-24T15:00+00:00",
        "load_average_1min": [1.0, 2.0],
        "result": result,
    }


def test_rows_follow_the_benchmarks_figures_and_their_targets():
    st = _module()
    budget = {"process_start": 0.6, "discovery": 0.3, "stepping": 0.9}
    records = {
        "graph": _record({"command_s": 2.9, "budget_s": budget}),
        "closed_loop": _record({"wall_s": 0.066, "target_s": 0.5, "ok": True}),  # the benchmark's own, older target
        "suite": _record({"phases_s": [356.0, 47.0], "total_s": 403.0, "target_s": 300, "ok": False, "passed": True}),
        "evaluation": _record({"cpu_s_per_eval": 0.98}),
    }
    text, rows = st.table(records)
    by_name = {r["name"]: r for r in rows}
    assert [r["name"] for r in rows] == ["graph", "evaluation", "closed_loop", "suite"]  # the table's order
    assert by_name["graph"]["met"] and by_name["graph"]["now"] == "2.9 s; stepping 0.9 s, start-up 0.9 s"
    assert not by_name["closed_loop"]["met"] and by_name["closed_loop"]["now"] == "0.066 s"
    assert not by_name["evaluation"]["met"] and by_name["suite"]["now"] == "403 s (356 + 47)"
    assert "| 2026-12-24 15:00 (1-2) |" in text.splitlines()[2]
    # a start-up over its target fails the row even when the whole command is within its own
    slow_start = {**budget, "process_start": 1.5}
    _, rows = st.table({"graph": _record({"command_s": 2.9, "budget_s": slow_start})})
    assert not rows[0]["met"]
