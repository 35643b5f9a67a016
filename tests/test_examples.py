"""``examples/`` runs as written (issue 12): the Python API a researcher uses."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "python_api.py"
TIMEOUT_S = 900  # generous: the machine may be busy


def _run(*args: str) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), *args], cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT_S
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_python_api_example_in_process(tmp_path):
    out = _run("--out", str(tmp_path), "--no-graph")
    for step in ("1. in-process", "2. trajectory.npz: 100 samples", "4. sweep of 4 points"):
        assert step in out, out
    assert (tmp_path / "trajectory.npz").is_file() and (tmp_path / "my_sweep.png").is_file()
    assert (tmp_path / "sweep" / "sweep.csv").is_file()


@pytest.mark.integration
@pytest.mark.slow
def test_python_api_example_with_the_node_graph(tmp_path):
    out = _run("--out", str(tmp_path))
    assert "3. node graph: exit 0, 100 samples from the bag" in out and "bit for bit: True" in out, out
    assert (tmp_path / "graph" / "bag" / "metadata.yaml").is_file()
