"""`pen-hand sweep`: the frequency response of study Figure 6.3 (section 6.2)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pen_hand.cli import add_config_arguments
from pen_lab.cli import add_backend_arguments, add_format_arguments, backend_of

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = ["ORDER", "EXAMPLE", "register", "spec_from_args", "point_line", "main"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): the experiments after run and animate
ORDER = 40

EXAMPLE = """\
pen-hand sweep --out runs/sweep
pen-hand sweep --out runs/quick --omega-min 15 --omega-max 25 --omega-step 2 --duration 2
pen-hand sweep --out runs/bif --settle 3 --periods 30 --omega-min 30
pen-hand sweep --graph --omegas 19,58 --out runs/graph"""


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand to ``subparsers``."""
    from pen_lab.core.experiments import defaults as D

    p = subparsers.add_parser(
        "sweep",
        help="frequency response (Fig 6.3): q_max, θ_max and pen loss against ω",
        description="Follow q_r = A sin(ωt) at each forcing frequency ω for DURATION simulated seconds and "
        "record q_max = max|q|, θ_max = max|θ|, whether and when the pen left the grasp, the "
        "Poincaré period class, the q–q̇ squareness and the eq 6.6 resonance of the mean "
        "penetration.  Points run in parallel in-process; each finished point is kept in "
        "OUT/points/, so rerunning resumes (a folder holding another experiment is refused). "
        "Writes OUT/sweep.csv, OUT/sweep.json and OUT/frequency_response.png.",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    add_config_arguments(p)
    p.add_argument("--out", default="runs/sweep", help="output folder (default runs/sweep)")
    p.add_argument(
        "--amplitude", type=float, default=D.AMPLITUDE, help=f"A [rad] (default {D.AMPLITUDE:g}, section 5.4)"
    )
    p.add_argument("--omega-min", type=float, default=D.OMEGA_MIN, help=f"first ω [rad/s] (default {D.OMEGA_MIN:g})")
    p.add_argument("--omega-max", type=float, default=D.OMEGA_MAX, help=f"last ω [rad/s] (default {D.OMEGA_MAX:g})")
    p.add_argument("--omega-step", type=float, default=D.OMEGA_STEP, help=f"ω step [rad/s] (default {D.OMEGA_STEP:g})")
    p.add_argument("--omegas", help="explicit comma-separated ω list instead of the range, e.g. 19,58")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"simulated seconds per point (default {D.DURATION:g}, section 6.2)",
    )
    p.add_argument(
        "--settle", type=float, default=None, help="instead of --duration: transient seconds before the steady window"
    )
    p.add_argument(
        "--periods", type=int, default=None, help="with --settle: forcing periods 2π/ω simulated after the transient"
    )
    p.add_argument(
        "--record-rate",
        type=float,
        default=D.RECORD_RATE_HZ,
        help=f"high-rate plant record [Hz] (default {D.RECORD_RATE_HZ:g})",
    )
    add_backend_arguments(p)
    p.add_argument(
        "--graph",
        action="store_true",
        help="run each point as a whole run of the ROS node graph (pen_hand.ros.orchestrator) instead of "
        "in-process, one after another; each point's run folder (bag, summary.json, trajectory.npz, logs) "
        "is kept in OUT/runs/omega_<ω>/ and a line per point is printed as it finishes",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plot", action="store_true", help="do not draw frequency_response.png")
    add_format_arguments(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary line at the end")
    p.set_defaults(func=main)


def _refuse_per_point_sets(sets) -> None:
    """A ``--set`` of a key the sweep sets at every point (ω, A, the duration) would be dropped without a word
    (found by a review: ``--set pen_hand.duration=0.5`` ran 5 s): refused, naming the option that sets it."""
    from pen_common.core.params import resolve_key
    from pen_lab.core.experiments.sweep import PER_POINT_KEYS, SweepError

    options = dict(
        zip(
            PER_POINT_KEYS,
            ("--omegas (or --omega-min/--omega-max/--omega-step)", "--amplitude", "--duration (or --settle/--periods)"),
        )
    )
    for item in sets or ():
        key = str(item).partition("=")[0].strip()
        section, name = resolve_key(key)
        full = f"{section}.{name}"
        if full in options:
            raise SweepError(f"--set {item}: the sweep sets {full} at every point; allowed: {options[full]}")


def spec_from_args(args):
    """SweepSpec of the command line (validated; SweepError on bad input)."""
    from pen_lab.core.experiments.defaults import DURATION
    from pen_lab.core.experiments.sweep import SweepSpec, omega_grid, parse_omegas

    omegas = parse_omegas(args.omegas) if args.omegas else omega_grid(args.omega_min, args.omega_max, args.omega_step)
    duration = args.duration
    if args.settle is None and args.periods is None and duration is None:
        duration = DURATION
    return SweepSpec(
        omegas=omegas,
        amplitude=args.amplitude,
        duration=duration,
        settle=args.settle,
        periods=args.periods,
        record_rate_hz=args.record_rate,
        runner="graph" if args.graph else "inprocess",
    ).validate()


def point_line(row: dict, out) -> str:
    """The line ``sweep --graph`` prints as a point finishes: ω, q_max, held or lost, wall time, run folder."""
    from pathlib import Path

    if row.get("fault"):
        state = f"fault ({row['fault']})"
    elif row["pen_lost"]:
        t = row.get("t_lost")
        state = "lost" + (f" at t = {t:.2f} s" if t is not None else "")
    else:
        state = "held"
    where = f"  {Path(out) / row['run_folder']}" if row.get("run_folder") else ""
    return f"  ω = {row['omega']:g} rad/s: q_max {row['q_max']:.3f} rad, {state}, {row['wall_s']:.1f} s wall{where}"


def main(args) -> int:
    """Run (or resume) the sweep of ``args``; prints the peak and the losses."""
    import json
    import math

    from pen_common.core.params import load_config
    from pen_lab.core.experiments.sweep import SweepError, run_sweep

    spec = spec_from_args(args)
    backend = backend_of(args)
    if spec.runner == "graph" and backend.dask:
        raise SweepError(
            "--graph with --scheduler or --workers: the node graph runs on this host, over its own DDS domain; "
            "use --jobs (local processes) or drop --graph"
        )
    cfg = load_config(args.config, args.set)  # first: an unknown or malformed --set is named as such
    _refuse_per_point_sets(args.set)
    point_fn: Callable | None = None
    on_point: Callable[[dict], None] | None = None
    if spec.runner == "graph":
        from pen_lab.ros.graph_point import graph_point as point_fn

        def on_point(row: dict) -> None:
            print(point_line(row, args.out), flush=True)

    res = run_sweep(
        spec,
        cfg,
        args.out,
        jobs=backend,
        progress=not args.no_progress,
        plot=not args.no_plot,
        point_fn=point_fn,
        formats=args.formats,
        on_point=on_point,
    )
    lost = [r["omega"] for r in res.rows if r["pen_lost"] or r.get("fault")]
    held = [r for r in res.rows if not (r["pen_lost"] or r.get("fault"))]
    peak = max(held, key=lambda r: r["q_max"]) if held else None
    print(
        f"sweep: {len(res.rows)} points ({res.ran} run, {res.skipped} kept from {args.out}) in {res.wall_s:.1f} s wall"
    )
    if peak:
        print(f"  q_max peak among held points: {peak['q_max']:.3f} rad at ω = {peak['omega']:g} rad/s")
    print(
        f"  pen lost at {len(lost)} of {len(res.rows)} frequencies"
        + (f": {', '.join(f'{w:g}' for w in lost)}" if lost and len(lost) <= 30 else "")
    )
    fig = ", ".join(f"frequency_response.{f}" for f in args.formats)
    print(
        f"  wrote {args.out}/sweep.csv, sweep.json"
        + ("" if args.no_plot else f", {fig}")
        + (", runs/ (each point's run folder)" if spec.runner == "graph" else "")
    )
    if args.json:
        print(
            json.dumps(
                {
                    "points": len(res.rows),
                    "ran": res.ran,
                    "skipped": res.skipped,
                    "wall_s": round(res.wall_s, 3),
                    "lost": lost,
                    "peak_omega": peak["omega"] if peak else None,
                    "peak_q_max": peak["q_max"] if peak and math.isfinite(peak["q_max"]) else None,
                }
            )
        )
    return 0
