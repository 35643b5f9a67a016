"""A sweep point through the ROS node graph (the ``point_fn`` of ``pen-hand sweep --graph``)."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["graph_point", "run_graph_trajectory"]


def run_graph_trajectory(cfg, duration: float):
    """One lockstep run of the node graph, read back from its bag as a Trajectory.

    The graph records no high-rate plant rows, so analyses use the 100 Hz
    truth topics (:func:`pen_hand.core.experiments.traces.fine_of`).
    """
    from pen_hand.ros.bag import trajectory_from_bag
    from pen_hand.ros.orchestrator import run_graph

    tmp = Path(tempfile.mkdtemp(prefix="pen_sweep_graph_"))
    try:
        run_dir = tmp / "run"
        rc = run_graph(cfg, duration=float(duration), out=run_dir, quiet=True)
        if rc != 0:
            raise RuntimeError(
                f"node-graph run failed with exit code {rc} at "
                f"ω = {cfg.get('pen_controller.reference.frequency'):g} rad/s (logs: {run_dir / 'logs'})"
            )
        return trajectory_from_bag(run_dir)
    finally:
        if os.environ.get("PEN_HAND_KEEP_GRAPH_RUNS") is None:
            shutil.rmtree(tmp, ignore_errors=True)


def graph_point(cfg, spec, omega: float) -> dict:
    """The sweep row at ω, run through the node graph (see :func:`run_graph_trajectory`)."""
    from pen_hand.core.experiments.sweep import point_config, point_row

    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    traj = run_graph_trajectory(pcfg, spec.duration_at(omega))
    return point_row(traj, spec, omega, pcfg, time.perf_counter() - t0)
