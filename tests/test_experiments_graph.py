"""`pen-hand sweep --graph`: sweep points through the real ROS 2 node graph (no mocks),
run as a user runs them (the CLI in its own process), set beside the same points in-process."""

import json
import os
import subprocess
import sys

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments.sweep import SweepError, SweepSpec, run_sweep


def _sweep(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(
        [sys.executable, "-m", "pen_hand", "sweep", "--no-progress", "--no-plot", *args],
        capture_output=True,
        text=True,
        env=env,
    )


@pytest.mark.integration
@pytest.mark.slow
def test_graph_sweep_keeps_each_run_and_matches_the_in_process_points(tmp_path):
    out = tmp_path / "graph"
    args = ("--graph", "--omegas", "19,58", "--duration", "0.5", "--out", str(out))
    done = _sweep(*args)
    assert done.returncode == 0, done.stdout + done.stderr
    # one line per point as it finishes (no run's JSON summary), naming its kept run folder
    lines = [line for line in done.stdout.splitlines() if line.lstrip().startswith("ω =")]
    assert len(lines) == 2, done.stdout
    assert "{" not in done.stdout, done.stdout
    for omega in (19.0, 58.0):
        row = json.loads((out / "points" / f"omega_{omega:09.4f}.json").read_text())
        run = out / row["run_folder"]
        assert run == out / "runs" / f"omega_{omega:09.4f}"
        line = next(line for line in lines if f"ω = {omega:g} rad/s" in line)
        assert f"q_max {row['q_max']:.3f} rad" in line and "held" in line and str(run) in line
        for kept in ("bag/metadata.yaml", "summary.json", "trajectory.npz", "config.yaml", "logs/pen_sim.log"):
            assert (run / kept).is_file(), kept
        assert json.loads((run / "summary.json").read_text())["duration_sim_s"] == pytest.approx(0.5)

    # the same points in-process: the graph's figures come from the 100 Hz truth topics, the
    # in-process ones from the 1 kHz record (the same run, sampled more coarsely)
    graph = {r["omega"]: r for r in json.loads((out / "sweep.json").read_text())["points"]}
    local = run_sweep(SweepSpec(omegas=(19.0, 58.0), duration=0.5), load_config(), None, jobs=1, plot=False)
    for loc in local.rows:
        g = graph[loc["omega"]]
        assert g["runner"] == "graph" and loc["runner"] == "inprocess"
        assert g["pen_lost"] == loc["pen_lost"]
        assert g["q_max"] == pytest.approx(loc["q_max"], rel=0.02)
        assert g["theta_max"] == pytest.approx(loc["theta_max"], rel=0.02)

    # rerun: both points are kept, nothing runs
    again = _sweep(*args)
    assert again.returncode == 0 and "(0 run, 2 kept" in again.stdout, again.stdout + again.stderr
    # a graph folder is another experiment than an in-process one
    with pytest.raises(SweepError, match="runner"):
        run_sweep(SweepSpec(omegas=(19.0,), duration=0.5), load_config(), out, jobs=1, plot=False)
