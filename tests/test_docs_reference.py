"""The reference documents say what the code does, and point at what exists.

* docs/reference/environment.md is :func:`pen_common.core.environment.markdown_table`,
  and every environment variable name the code of ``src/`` uses is declared there;
* every test the Faults table (docs/reference/faults.md) names exists;
* the user-facing documents hold no issue numbers, and their relative links resolve;
* the README is one screenful, and its ``pen-hand calibrate`` lines are the ones
  ``pen-hand calibrate --help`` gives.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from pen_common.core import environment

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
REFERENCE = DOCS / "reference"
#: the documents a user reads (docs/report is written by `pen-hand report`: its text lives in the lab's code)
USER_DOCS = [
    ROOT / "README.md",
    DOCS / "guide.md",
    DOCS / "results.md",
    DOCS / "model.md",
    DOCS / "architecture.md",
    *sorted(REFERENCE.glob("*.md")),
    *sorted((DOCS / "analysis").glob("*.md")),
]

#: upper-case strings in files that touch the environment which are not variable names
NOT_VARIABLES = {
    "SYSTEM_DEFAULT": "a value of ROS_AUTOMATIC_DISCOVERY_RANGE",
    "SCHED_RESET_ON_FORK": "a flag of os.sched_setscheduler",
}
VARIABLE_NAME = re.compile(r"^[A-Z][A-Z0-9]*(_[A-Z0-9]+)+$")


def _module_names(tree: ast.Module) -> set[str]:
    """Names a module defines or exports (``__all__``): constants such as ``FORCE_ENV`` are not variables."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            out.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.alias):
            out.add(node.asname or node.name.split(".")[-1])
        elif isinstance(node, ast.Attribute):
            out.add(node.attr)
    return out


def variables_used_in_src() -> dict[str, set[str]]:
    """Every upper-case ``NAME_LIKE_THIS`` string literal in a src file that touches the environment."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / "src").rglob("*.py")):
        text = path.read_text()
        if not re.search(r"environ|getenv|\benv\b", text):
            continue
        tree = ast.parse(text)
        defined = _module_names(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and VARIABLE_NAME.match(node.value):
                if node.value not in defined and node.value not in NOT_VARIABLES:
                    found.setdefault(node.value, set()).add(str(path.relative_to(ROOT)))
    return found


def test_the_environment_reference_is_generated_from_the_declarations():
    doc = REFERENCE / "environment.md"
    assert doc.read_text() == environment.markdown_table(), (
        f"{doc} differs from the declarations: regenerate it with "
        "`.venv/bin/python -m pen_common.core.environment > docs/reference/environment.md`"
    )


def test_every_environment_variable_the_code_uses_is_declared():
    used = variables_used_in_src()
    assert "PEN_HAND_DOMAIN_ID" in used and "OMP_NUM_THREADS" in used  # the scan sees constants and dicts
    missing = {name: sorted(files) for name, files in used.items() if name not in environment.names()}
    assert not missing, f"declare these in pen_common/core/environment.py: {missing}"


def test_every_declared_variable_is_used_by_the_code():
    used = variables_used_in_src()
    stale = [name for name in environment.names() if name not in used]
    assert not stale, f"declared but read nowhere in src/: {stale}"
    assert len(set(environment.names())) == len(environment.VARIABLES), "a variable is declared twice"


TEST_REF = re.compile(r"`(tests/[\w/]+\.py)((?:::\w+)?)`|`::(\w+)`")


def test_every_test_the_faults_table_names_exists():
    text = (REFERENCE / "faults.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| ---")]
    assert len(rows) > 10, "the Faults table has lost its rows"
    header, *rows = rows
    assert header.split("|")[-2].strip() == "proved by", header
    for row in rows:
        proved_by = row.split("|")[-2]
        refs = TEST_REF.findall(proved_by)
        assert refs, f"a Faults row names no test: {row[:120]}"
        last_file = None
        for file, name, bare in refs:
            if file:
                last_file = ROOT / file
                assert last_file.is_file(), f"{file} named in docs/reference/faults.md does not exist"
            name = (name or "").lstrip(":") or bare
            if name:
                assert last_file is not None, f"`::{name}` follows no file in: {row[:120]}"
                defs = re.findall(r"^(?:async )?def (\w+)", last_file.read_text(), re.M)
                assert name in defs, f"{last_file.relative_to(ROOT)}::{name} named in docs/reference/faults.md"


ISSUE_NUMBER = re.compile(r"\bissues? ?#?\d+|\bissue-\d+|(?<![\w&])#\d+\b", re.I)


@pytest.mark.parametrize("doc", USER_DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_user_facing_docs_hold_no_issue_numbers(doc):
    hits = [
        f"{i}: {line.strip()[:100]}"
        for i, line in enumerate(doc.read_text().splitlines(), 1)
        if ISSUE_NUMBER.search(line)
    ]
    assert not hits, f"{doc.relative_to(ROOT)} names issues (say what, not which ticket): {hits}"


LINK = re.compile(r"\]\(([^)\s]*)\)")


def anchors(doc: Path) -> set[str]:
    """The anchors of a Markdown file as GitHub makes them: each heading's slug, and every ``<a id>``."""
    text = doc.read_text()
    out = set(re.findall(r'<a id="([^"]+)"', text))
    for heading in re.findall(r"^#+ (.+)$", text, re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        out.add(slug)
    return out


@pytest.mark.parametrize("doc", USER_DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc):
    for link in LINK.findall(doc.read_text()):
        target, _, anchor = link.partition("#")
        if "://" in target or target.startswith("mailto:"):
            continue
        path = (doc.parent / target).resolve() if target else doc
        assert path.exists(), f"{doc.relative_to(ROOT)} links to {target}, which does not exist"
        if anchor and path.suffix == ".md":
            assert anchor in anchors(path), f"{doc.relative_to(ROOT)} links to {link}: no such heading"


def test_every_pinned_package_is_explained():
    pins = []
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            pins.append(re.split(r"[\[=<>~!;\s]", line, maxsplit=1)[0])
    text = (REFERENCE / "dependencies.md").read_text()
    assert pins
    missing = [p for p in pins if f"`{p}`" not in text and f"`{p}[" not in text]
    assert not missing, f"docs/reference/dependencies.md does not say why these are pinned: {missing}"


def test_the_readme_is_one_screenful():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 100, (
        f"README.md has {len(lines)} lines (one screenful: at most 100); move the detail to docs/guide.md"
    )


def _normalized(text: str) -> str:
    """Whitespace collapsed, and the help's line breaks after a hyphen (``front-`` / ``admissible``) undone."""
    return re.sub(r"(?<=\w)- (?=\w)", "-", " ".join(text.split()))


def test_the_docs_calibrate_examples_are_the_help_s():
    """Each ``pen-hand calibrate`` command line of the README and the guide is one ``--help`` gives."""
    helptext = subprocess.run(
        [sys.executable, "-m", "pen_hand", "calibrate", "--help"], capture_output=True, text=True, check=True
    ).stdout
    examples = [_normalized(e) for e in _normalized(helptext).split("example:", 1)[1].split("|")]
    quoted = []
    for doc in (ROOT / "README.md", DOCS / "guide.md"):
        for line in doc.read_text().splitlines():
            m = re.search(r"(pen-hand calibrate (?:--(?!help)[^#`]*))", line)
            if m:
                quoted.append(_normalized(m.group(1)))
    assert quoted, "the docs quote no pen-hand calibrate line"
    for q in quoted:
        assert q in examples, f"{q!r} is not an example of `pen-hand calibrate --help`: {examples}"


def test_the_help_gives_the_commands_that_made_the_committed_front():
    """The committed front (docs/report/front) records its command; ``--help`` shows the same steps."""
    import json

    recorded = json.loads((DOCS / "report" / "front" / "front_summary.json").read_text())["command"]
    helptext = subprocess.run(
        [sys.executable, "-m", "pen_hand", "calibrate", "--help"], capture_output=True, text=True, check=True
    ).stdout
    examples = [_normalized(e) for e in _normalized(helptext).split("example:", 1)[1].split("|")]
    for step in recorded.split("&&"):
        assert _normalized(step) in examples, (step, examples)
