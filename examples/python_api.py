"""What a researcher does from Python (issue 12): the core API of docs/architecture.md in one script.

    .venv/bin/python examples/python_api.py [--out DIR] [--no-graph]

1. run the closed loop in-process with overrides and read its summary;
2. save the :class:`~pen_hand.core.trajectory.Trajectory` and read it back (what
   ``pen-hand run`` writes as ``trajectory.npz``, for both runners);
3. run the same configuration through the ROS 2 node graph (four processes,
   about 10 s; ``--no-graph`` skips it), read its bag back with
   ``summary_from_bag`` / ``trajectory_from_bag`` and compare with step 1;
4. run a small frequency sweep (four points, in parallel) and plot q_max and
   θ_max against ω.

Everything goes into ``--out`` (default: a new temporary folder, printed).
``tests/test_examples.py`` runs this script.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=None, help="folder for the outputs (default: a temporary one)")
    ap.add_argument("--no-graph", action="store_true", help="skip step 3 (the ROS 2 node graph)")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="pen_hand_example_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"outputs in {out}")

    # 1. the closed loop in one process, with overrides (any key of config/pen_hand.yaml)
    from pen_common.core.params import load_config
    from pen_hand.core.inprocess import run

    cfg = load_config(overrides={"reference.frequency": 12.0, "reference.amplitude": 0.5})
    traj = run(cfg, duration=1.0)
    s = traj.summary()
    print(f"1. in-process, ω = 12 rad/s, A = 0.5 rad, 1 s: q_max = {s['q_max']:.3f} rad, pen lost: {s['pen_lost']}")

    # 2. a Trajectory on disk and back: time series by group and field
    from pen_hand.core.trajectory import Trajectory

    traj.save(out / "trajectory.npz")
    back = Trajectory.load(out / "trajectory.npz")
    q, q_hat = back.truth["pen_angle"], back.estimate["angle"]  # fields: pen_hand.core.trajectory.*_FIELDS
    print(
        f"2. trajectory.npz: {len(back.t)} samples of truth, perception, estimate, command, reference; "
        f"rms |q̂ - q| = {float(np.sqrt(np.mean((q_hat - q) ** 2))):.2e} rad"
    )

    # 3. the same configuration through the node graph, read back from its bag
    if not args.no_graph:
        from pen_hand.ros.bag import summary_from_bag, trajectory_from_bag
        from pen_hand.ros.orchestrator import run_graph

        with contextlib.redirect_stdout(io.StringIO()):  # quiet=True prints only the JSON summary: not here
            code = run_graph(cfg, duration=1.0, out=out / "graph", quiet=True)
        from_bag = summary_from_bag(out / "graph")
        graph_traj = trajectory_from_bag(out / "graph")
        local = run(cfg, duration=1.0, record_rate_hz=None)  # the bag holds the 100 Hz samples only
        same = np.array_equal(graph_traj.truth["pen_angle"], local.truth["pen_angle"])
        print(
            f"3. node graph: exit {code}, {from_bag['samples']} samples from the bag, "
            f"q_max = {from_bag['q_max']:.3f} rad; same pen angle as in-process, bit for bit: {same}"
        )
        if code != 0 or not same:
            return 1

    # 4. a small sweep (the study's Fig 6.3 at four frequencies) and a plot of it
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_lab.core.experiments.sweep import SweepSpec, run_sweep

    result = run_sweep(SweepSpec(omegas=(4.0, 12.0, 19.0, 30.0)), load_config(), out / "sweep")  # 5 s each
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(result.omegas, result.column("q_max"), "o-", label="q_max (pen)")
    ax.plot(result.omegas, result.column("theta_max"), "s-", label="θ_max (wrist)")
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("[rad]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "my_sweep.png", dpi=100)
    print(
        f"4. sweep of {len(result.rows)} points in {result.wall_s:.1f} s: lost at ω = "
        f"{[float(w) for w, lost in zip(result.omegas, result.lost) if lost] or 'none'}; plot {out / 'my_sweep.png'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
