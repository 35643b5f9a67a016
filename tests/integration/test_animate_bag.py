"""``pen-hand animate`` of a graph run folder that has only its bag (no trajectory.npz): read through
:func:`pen_hand.ros.bag.trajectory_from_bag`."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # graph runs: not in the fast loop

REPO = Path(__file__).resolve().parents[2]


def test_animate_a_bag_only_run_folder(lockstep, budget, tmp_path):
    folder = tmp_path / "bag-only"
    folder.mkdir()
    shutil.copytree(lockstep["out"] / "bag", folder / "bag")
    shutil.copy(lockstep["out"] / "config.yaml", folder / "config.yaml")
    out = tmp_path / "graph.gif"
    proc = subprocess.run(
        [sys.executable, "-m", "pen_hand", "animate", str(folder), "--out", str(out), "--fps", "5", "--no-progress"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=budget.run(2.0),
    )
    assert proc.returncode == 0, proc.stderr
    assert "from " + str(folder / "bag") in proc.stdout
    from PIL import Image

    # the bag's 100 Hz samples, t = 0 .. 1.99 s: frames every 0.2 s of simulated time
    n = lockstep["summary"]["samples"]
    expected = math.floor((n - 1) * 0.01 * 5 + 1e-9) + 1
    with Image.open(out) as im:
        assert im.n_frames == expected
