"""The numbers the docs quote are what their commands print today.

A document quotes a command's output between two markers::

    <!-- from: pen-hand drop -->
    ```console
    $ pen-hand drop
    section 4.3 drop: gap 16 mm, pen centre 20 mm off-axis, 1 s
      first contact, lower finger : 28.6 ms  (free fall predicts 28.6 ms)
    ```
    <!-- end -->

and this test runs the command afresh and compares:

* every text line of the block (code fences and ``$`` prompt lines aside) must be
  a line of the output; a block may leave out lines (a wall time), never change one;
* a Markdown table of the block is compared by column name: its columns must be
  columns of the output's table with the same header, the rows are matched by
  their first two cells, and every row the command printed must be in the block
  with the same cells (a block may leave out a column such as ``wall [s]``).

Every marked command must be one :data:`COMMANDS` knows how to run: in-process
runs only (no graph), so the fast checks take seconds; the whole timing table is
marked slow.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "reference").glob("*.md"))]
BLOCK = re.compile(r"<!-- from: (?P<cmd>[^>]+?) -->\n(?P<body>.*?)<!-- end -->", re.S)


def blocks() -> list[tuple[str, str, str]]:
    """(document, command, body) of every marked block."""
    out = []
    for doc in DOCS:
        for m in BLOCK.finditer(doc.read_text()):
            out.append((str(doc.relative_to(ROOT)), m["cmd"].strip(), m["body"]))
    return out


def _pen_hand(argv: list[str]) -> str:
    """``pen-hand ARGV``'s standard output, run in this process (the numba cache is warm here)."""
    from pen_hand.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv)
    assert code == 0, (argv, code, buf.getvalue())
    return buf.getvalue()


def _script(argv: list[str]) -> str:
    """``python SCRIPT ARGS``'s standard output, run in this process (no second start-up of numba and numpy)."""
    import runpy

    buf = io.StringIO()
    saved = sys.argv
    sys.argv = [str(ROOT / argv[0]), *argv[1:]]
    try:
        with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as done:
            runpy.run_path(str(ROOT / argv[0]), run_name="__main__")
    finally:
        sys.argv = saved
    assert done.value.code in (0, None), (argv, done.value.code, buf.getvalue())
    return buf.getvalue()


def run_drop(tmp: Path) -> str:
    return _pen_hand(["drop"])


def run_drop_r14_000773(tmp: Path) -> str:
    """The drop with the set that loses the pen (its overrides file, as ``$(sed 's/^/--set /' FILE)`` gives them)."""
    lines = (ROOT / "docs/report/front/overrides/r14-000773.txt").read_text().split()
    return _pen_hand(["drop", *[a for line in lines for a in ("--set", line)]])


def run_inprocess(tmp: Path) -> str:
    return _pen_hand(["run", "--in-process", "--out", str(tmp / "run")])


def run_convergence_table(tmp: Path) -> str:
    """The convergence table from the saved studies (the studies themselves take minutes: scripts/convergence_study.py)."""
    return _script(
        [
            "scripts/convergence_study.py",
            "--table",
            "docs/analysis/convergence_study.txt",
            "docs/analysis/convergence_study_unlocated.txt",
        ]
    )


def run_front_readings_table(tmp: Path) -> str:
    """The readings search's tables from its committed summary (the search itself takes hours)."""
    return _script(["scripts/front_readings_table.py", "docs/report/front_readings/front_summary.json"])


def run_front_servo_table(tmp: Path) -> str:
    """The servo reading's search tables from its committed summary (the search itself takes half an hour)."""
    return _script(["scripts/front_readings_table.py", "docs/report/front_servo/front_summary.json"])


def run_grip_mechanism(tmp: Path) -> str:
    """The grip's numbers of collocated-wrist at the 19 scoring frequencies (19 closed loops of 5 s, about 3 s of CPU)."""
    return _script(["scripts/grip_mechanism.py"])


def run_grip_mechanism_changes(tmp: Path) -> str:
    """The same for its 20 ±10 % changes at 11 frequencies (231 closed loops, about 15 s of CPU)."""
    return _script(["scripts/grip_mechanism.py", "--changes"])


def run_servo_grid_table(tmp: Path) -> str:
    """The focused servo grid's tables from its committed summary (the grid itself takes about 10 CPU-minutes)."""
    return _script(["scripts/servo_grid.py", "--table", "docs/report/servo_grid/servo_grid.json"])


def run_servo_grid_fine_table(tmp: Path) -> str:
    """The fine slice of the servo grid around the hand-placed servo, from its committed summary."""
    return _script(["scripts/servo_grid.py", "--table", "docs/report/servo_grid/servo_grid_fine.json"])


def run_rule_over_searches(tmp: Path) -> str:
    """The rule over the three committed searches' strict checks (runs nothing: reads their exports)."""
    return _script(["scripts/rule_over_searches.py"])


def run_speed_table(tmp: Path) -> str:
    """The README's speed table, from the recorded benchmark results (runs no benchmark)."""
    return _script(["scripts/speed_table.py"])


def run_rule_within_the_target(tmp: Path) -> str:
    """The same rule among the sets with at most 3 fitted parameters (issue 20's target)."""
    return _script(["scripts/rule_over_searches.py", "--max-fitted", "3"])


def run_timing_100hz(tmp: Path) -> str:
    # --jobs 1: the same rows; two runs of 0.1 s gain nothing from worker processes
    return _script(["scripts/timing_table.py", "--no-margin", "--rate", "100 Hz", "--jobs", "1"])


def run_timing_table(tmp: Path) -> str:
    return _script(["scripts/timing_table.py"])


#: command as the docs write it -> (how to run it here, slow); the 100 Hz rows are the cheap check
#: of the timing table, whose block names the whole script
COMMANDS = {
    "pen-hand drop": (run_drop, False),
    "pen-hand drop $(sed 's/^/--set /' docs/report/front/overrides/r14-000773.txt)": (run_drop_r14_000773, False),
    "pen-hand run --in-process": (run_inprocess, False),
    "python scripts/convergence_study.py --table docs/analysis/convergence_study.txt "
    "docs/analysis/convergence_study_unlocated.txt": (run_convergence_table, False),
    "python scripts/front_readings_table.py docs/report/front_readings/front_summary.json": (
        run_front_readings_table,
        False,
    ),
    "python scripts/front_readings_table.py docs/report/front_servo/front_summary.json": (run_front_servo_table, False),
    "python scripts/grip_mechanism.py": (run_grip_mechanism, False),
    "python scripts/grip_mechanism.py --changes": (run_grip_mechanism_changes, True),
    "python scripts/servo_grid.py --table docs/report/servo_grid/servo_grid.json": (run_servo_grid_table, False),
    "python scripts/servo_grid.py --table docs/report/servo_grid/servo_grid_fine.json": (
        run_servo_grid_fine_table,
        False,
    ),
    "python scripts/rule_over_searches.py": (run_rule_over_searches, False),
    "python scripts/rule_over_searches.py --max-fitted 3": (run_rule_within_the_target, False),
    "python scripts/speed_table.py": (run_speed_table, False),
    "python scripts/timing_table.py": (run_timing_table, True),
}
#: the slow commands with no test of their own (the timing table has two: its 100 Hz rows, and the whole)
_SLOW_OTHERS = [c for c, (_, slow) in COMMANDS.items() if slow and c != "python scripts/timing_table.py"]


def text_lines(body: str) -> list[str]:
    keep = []
    for line in body.splitlines():
        s = line.rstrip()
        if not s.strip() or s.startswith("```") or s.startswith("$ ") or s.startswith("|"):
            continue
        keep.append(s)
    return keep


def tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table of ``text``: rows of stripped cells, the header first, the rule dropped."""
    out, current = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= {"-", ":"} and c for c in cells):
                current.append(cells)
        elif current:
            out.append(current)
            current = []
    return out


def _unbold(cell: str) -> str:
    return cell.replace("**", "").replace(" (default)", "").strip()


def compare(doc: str, cmd: str, body: str, output: str, *, subset: bool = False) -> None:
    """Fail, naming the line or cell, where the block and the fresh output differ.

    ``subset``: the command was run for part of what the block quotes (some rows of a table):
    only what it printed is compared.
    """
    out_lines = {line.rstrip() for line in output.splitlines()}
    for line in [] if subset else text_lines(body):
        assert line in out_lines, f"{doc}, block from `{cmd}`: {line!r} is no longer printed:\n{output}"
    out_tables = {tuple(t[0]): t for t in tables(output)}
    for table in tables(body):
        header = table[0]
        match = [h for h in out_tables if set(header) <= set(h)]
        if subset and not match:
            continue
        assert match, f"{doc}, block from `{cmd}`: no printed table has the columns {header}"
        out_header, *out_rows = out_tables[match[0]]
        col = [out_header.index(h) for h in header]
        # rows are matched by their first cell, or their first two where the first repeats
        unique = (
            len({r[col[0]] for r in out_rows}) == len(out_rows) and len({r[0] for r in table[1:]}) == len(table) - 1
        )
        width = 1 if unique else 2
        doc_rows = {tuple(_unbold(c) for c in r[:width]): r for r in table[1:]}
        for row in out_rows:
            key = tuple(_unbold(row[i]) for i in col[:width])
            assert key in doc_rows, f"{doc}, block from `{cmd}`: row {key} is printed but not quoted"
            quoted = [_unbold(c) for c in doc_rows[key]]
            fresh = [_unbold(row[i]) for i in col]
            assert quoted == fresh, f"{doc}, block from `{cmd}`, row {key}: quoted {quoted}, printed {fresh}"
        if not subset:
            assert len(doc_rows) == len(out_rows), f"{doc}, block from `{cmd}`: {len(doc_rows)} rows quoted"


def test_every_marked_block_names_a_command_this_test_runs():
    found = blocks()
    assert {cmd for _, cmd, _ in found} >= set(COMMANDS), "a checked command is no longer quoted in the docs"
    unknown = [(doc, cmd) for doc, cmd, _ in found if cmd not in COMMANDS]
    assert not unknown, f"blocks whose command this test cannot run (add it to COMMANDS): {unknown}"


@pytest.mark.parametrize("cmd", [c for c, (_, slow) in COMMANDS.items() if not slow])
def test_quoted_output_is_the_commands_output(cmd, tmp_path):
    run, _ = COMMANDS[cmd]
    output = run(tmp_path)
    for doc, c, body in blocks():
        if c == cmd:
            compare(doc, c, body, output)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", _SLOW_OTHERS)
def test_slow_quoted_output_is_the_commands_output(cmd, tmp_path):
    run, _ = COMMANDS[cmd]
    output = run(tmp_path)
    for doc, c, body in blocks():
        if c == cmd:
            compare(doc, c, body, output)


def test_the_timing_table_s_100_hz_rows_are_the_script_s(tmp_path):
    output = run_timing_100hz(tmp_path)
    quoted = [(doc, body) for doc, c, body in blocks() if c == "python scripts/timing_table.py"]
    assert quoted
    for doc, body in quoted:
        compare(doc, "python scripts/timing_table.py --rate '100 Hz'", body, output, subset=True)


@pytest.mark.slow
def test_the_whole_timing_table_is_the_script_s(tmp_path):
    output = run_timing_table(tmp_path)
    for doc, c, body in blocks():
        if c == "python scripts/timing_table.py":
            compare(doc, c, body, output)
