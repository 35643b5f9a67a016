"""`pen-hand portraits`: the phase portraits of study Figures 6.4-6.6 (section 6.3)."""

from __future__ import annotations

from pen_hand.cli import add_config_arguments
from pen_lab.cli import add_backend_arguments, add_format_arguments, backend_of

__all__ = ["ORDER", "EXAMPLE", "register", "main"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): after sweep
ORDER = 50

EXAMPLE = """\
pen-hand portraits --out runs/portraits
pen-hand portraits --out runs/portraits --set manipulation.stiffness=0.001"""


def register(subparsers) -> None:
    """Add the ``portraits`` subcommand to ``subparsers``."""
    from pen_lab.core.experiments import defaults as D

    p = subparsers.add_parser(
        "portraits",
        help="phase portraits (Figs 6.4-6.6): q–q̇ at 4/12/20 and 46/52/58 rad/s, q–θ at 58",
        description="Run the closed loop at 4, 12, 20, 46, 52 and 58 rad/s (A sin ωt, DURATION s) and draw q "
        "against q̇ over the last 4π/ω (Figs 6.4, 6.5) and q against θ at 58 rad/s over the last "
        "12π/ω (Fig 6.6), from the high-rate plant record.  Prints each loop's squareness "
        "(loop area / bounding box: an ellipse gives 0.79, a square 1).  Not resumable: every run is "
        "recomputed; OUT may be new, empty or an earlier portraits folder (redrawn), and a folder holding "
        "anything else is refused, never overwritten.",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    add_config_arguments(p)
    p.add_argument(
        "--out",
        default="runs/portraits",
        help="output folder (default runs/portraits): new, empty or an earlier portraits folder",
    )
    p.add_argument("--amplitude", type=float, default=D.AMPLITUDE, help=f"A [rad] (default {D.AMPLITUDE:g})")
    p.add_argument(
        "--duration", type=float, default=D.DURATION, help=f"simulated seconds per run (default {D.DURATION:g})"
    )
    add_backend_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_format_arguments(p)
    p.set_defaults(func=main)


def main(args) -> int:
    """Run the portraits of ``args`` and print each loop's squareness."""
    import math

    from pen_common.core.params import load_config
    from pen_lab.core.experiments.portraits import check_portraits_folder, portrait_summary, run_portraits

    jobs = backend_of(args)
    check_portraits_folder(args.out)  # before anything runs: a folder holding other things is refused
    cfg = load_config(args.config, args.set)
    by = run_portraits(
        cfg,
        args.out,
        amplitude=args.amplitude,
        duration=args.duration,
        jobs=jobs,
        formats=args.formats,
        progress=not args.no_progress,
    )
    for row in portrait_summary(by):
        sq = row["squareness"]
        print(
            f"  ω = {row['omega']:4g} rad/s: "
            + ("pen lost, " if row["lost"] else "")
            + (f"squareness {sq:.2f}" if math.isfinite(sq) else "squareness n/a")
        )
    ext = "{" + ",".join(args.formats) + "}" if len(args.formats) > 1 else "png"
    names = ", ".join(f"{n}.{ext}" for n in ("fig_6_4_portraits_low", "fig_6_5_portraits_high", "fig_6_6_q_theta_58"))
    print(f"wrote {args.out}/{names}")
    return 0
