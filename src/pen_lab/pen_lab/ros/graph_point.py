"""A sweep point through the ROS node graph (the ``point_fn`` of ``pen-hand sweep --graph``).

Each point is one whole run of the node graph (:func:`pen_hand.ros.orchestrator.run_graph`).
:func:`pen_lab.core.experiments.sweep.run_sweep` hands the point its run folder,
``OUT/runs/omega_<ω>/``, where the run is kept as ``pen-hand run`` keeps it (bag,
``summary.json``, ``trajectory.npz``, ``config.yaml``, ``logs/``); without a sweep
folder (``out=None``) the run goes to a temporary folder, deleted afterwards
unless ``$PEN_HAND_KEEP_GRAPH_RUNS`` is set.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

from pen_hand.core.trajectory import Trajectory
from pen_hand.ros.bag import trajectory_from_bag
from pen_hand.ros.orchestrator import run_graph
from pen_lab.core.experiments.sweep import point_config, point_row

__all__ = ["graph_point", "run_graph_trajectory"]


def run_graph_trajectory(cfg, duration: float, *, run_dir: str | Path | None = None):
    """One lockstep run of the node graph, read back as a Trajectory.

    The run's ``trajectory.npz`` (rebuilt from the recorded messages by the
    orchestrator) is read, else its bag.  The graph records no high-rate plant
    rows, so analyses use the 100 Hz truth topics
    (:func:`pen_lab.core.experiments.traces.fine_of`).

    Parameters
    ----------
    run_dir : path, optional
        Where the run is kept.  A folder left there by an unfinished earlier
        attempt (a sweep point that has no ``points/`` file) is replaced.
        None: a temporary folder, deleted afterwards unless ``$PEN_HAND_KEEP_GRAPH_RUNS`` is set.

    Raises
    ------
    RuntimeError
        The run failed (its exit code and its logs folder in the message).
    """
    tmp = None
    if run_dir is None:
        tmp = Path(tempfile.mkdtemp(prefix="pen_sweep_graph_"))
        run_dir = tmp / "run"
    run_dir = Path(run_dir)
    if run_dir.exists():
        shutil.rmtree(run_dir)
    try:
        rc = run_graph(cfg, duration=float(duration), out=run_dir, quiet=True, print_summary=False)
        if rc != 0:
            raise RuntimeError(
                f"node-graph run failed with exit code {rc} at "
                f"ω = {cfg.get('pen_controller.reference.frequency'):g} rad/s (logs: {run_dir / 'logs'})"
            )
        npz = run_dir / "trajectory.npz"
        return Trajectory.load(npz) if npz.is_file() else trajectory_from_bag(run_dir)
    finally:
        if tmp is not None and os.environ.get("PEN_HAND_KEEP_GRAPH_RUNS") is None:
            shutil.rmtree(tmp, ignore_errors=True)


def graph_point(cfg, spec, omega: float, run_dir: str | Path | None = None) -> dict:
    """The sweep row at ω, run through the node graph and kept in ``run_dir`` (see :func:`run_graph_trajectory`)."""
    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    traj = run_graph_trajectory(pcfg, spec.duration_at(omega), run_dir=run_dir)
    return point_row(traj, spec, omega, pcfg, time.perf_counter() - t0)
