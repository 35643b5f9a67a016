"""`pen-hand drop`: the study's section 4.3 exercise (fingers still, pen released)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from pen_hand.cli import add_config_arguments
from pen_lab.cli import add_format_arguments

__all__ = ["ORDER", "register", "main", "plot_drop", "check_writable"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): first: the first thing to run
ORDER = 10


def register(subparsers) -> None:
    """Add the ``drop`` subcommand to ``subparsers``."""
    from pen_lab.core.drop import DROP_DURATION, DROP_GAP, DROP_OFFSET

    p = subparsers.add_parser(
        "drop",
        help=f"section 4.3: fingers held still, pen dropped {DROP_OFFSET * 1e3:g} mm off-centre",
        description="Run the study's section 4.3 exercise: the hand is locked, the fingertip surfaces "
        "are GAP apart, the pen is released horizontally with its centre OFFSET to the side. "
        "Prints the contact times, the time it comes to rest and the final pose.",
        epilog="example: pen-hand drop --json   |   pen-hand drop --gap 0.010 --set contact.restitution=0.5",
    )
    add_config_arguments(p, example="friction.mu_static=0.8")
    p.add_argument("--gap", type=float, default=DROP_GAP, help=f"fingertip surface gap [m] (default {DROP_GAP})")
    p.add_argument(
        "--offset", type=float, default=DROP_OFFSET, help=f"initial x of the pen centre [m] (default {DROP_OFFSET})"
    )
    p.add_argument(
        "--duration", type=float, default=DROP_DURATION, help=f"simulated time [s] (default {DROP_DURATION})"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--plot", metavar="PNG", help="also draw y, q and contact forces against time (as PNG, plus --format's)"
    )
    add_format_arguments(p)
    p.add_argument(
        "--animate",
        metavar="FILE.gif|FILE.mp4",
        default=None,
        help="also draw the drop frame by frame (pen-hand animate's drawing); with --speed, --fps, --start, --end",
    )
    from pen_hand.cli.animate import add_animation_arguments

    add_animation_arguments(p, out_help=None)
    p.set_defaults(func=main)


def main(args) -> int:
    """Run the drop of ``args``; print its events (or JSON) and optionally plot them."""
    import json

    from pen_lab.core.drop import check_drop_inputs

    # the arguments first, by arithmetic alone; then the configuration; the kernel (numba) only in run_drop
    check_drop_inputs(args.gap, args.offset, args.duration)
    from pen_common.core.params import load_config
    from pen_lab.core.drop import run_drop

    base = load_config(args.config, args.set)
    if args.plot:
        check_writable(args.plot)  # before simulating, not after
    anim_opts = None
    if args.animate:
        from pen_hand.cli.animate import animation_options

        anim_opts = animation_options(args, args.animate, out_option="--animate")  # before simulating, not after
    res = run_drop(args.gap, args.offset, args.duration, base=base)
    summary = res.summary()
    if args.plot:
        written = plot_drop(res, args.plot, formats=args.formats)
        summary["plot"] = str(written[0])  # the PNG written (a name without .png gets it added)
        summary["plot_files"] = [str(f) for f in written]
    if anim_opts is not None and res.rows is not None:
        from pen_common.core.scene import Dimensions
        from pen_hand.core.animation import series_of_rows, write_animation

        title = f"section 4.3 drop: gap {res.gap * 1e3:g} mm, pen {res.offset * 1e3:g} mm off-centre"
        series = series_of_rows(res.rows, Dimensions.from_config(base), title=title, lost_reason=res.lost_reason)
        anim = write_animation(series, **anim_opts)
        summary["animation"] = str(anim.path)
        summary["animation_frames"] = anim.frames
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0

    def ms(v):
        return "never" if v is None else f"{v * 1e3:.1f} ms"

    print(
        f"section 4.3 drop: gap {res.gap * 1e3:g} mm, pen centre {res.offset * 1e3:g} mm off-axis, {res.duration:g} s"
    )
    print(f"  first contact, lower finger : {ms(res.t_contact_lower)}  (free fall predicts {ms(res.t_free_fall)})")
    print(f"  first contact, upper finger : {ms(res.t_contact_upper)}  (study: about 110 ms)")
    print(f"  at rest from                : {ms(res.t_rest)}")
    print(
        f"  final pose                  : x = {res.final_x * 1e3:.2f} mm, y = {res.final_y * 1e3:.2f} mm, "
        f"q = {res.final_angle:.4f} rad"
    )
    if res.lost_reason:
        print(f"  pen lost: {res.lost_reason}")
    return 0


def check_writable(path: str) -> None:
    """ValueError (exit 2, one line) when a file cannot be written at ``path``: checked before any work."""
    from pen_hand.core.writable import check_writable_file

    check_writable_file(path, "--plot", "drop.png")


def plot_drop(res, path: str, formats: Iterable[str] = ("png",)) -> list[Path]:
    """Pen centre, angle and normal forces of a drop against time, to the PNG ``path`` (and
    .svg/.pdf beside it as ``formats`` asks; :func:`pen_lab.core.experiments.figures.save_figure`).

    Returns the files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_lab.core.experiments.figures import legend_outside, parse_formats, save_figure
    from pen_sim_node.core import kernel as K

    formats = parse_formats(formats)

    r = res.rows
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    ax[0].plot(r[:, K.REC["t"]], r[:, K.REC["pen_x"]] * 1e3, label="x")
    ax[0].plot(r[:, K.REC["t"]], r[:, K.REC["pen_y"]] * 1e3, label="y")
    ax[0].set_ylabel("pen centre [mm]")
    ax[1].plot(r[:, K.REC["t"]], r[:, K.REC["pen_angle"]], label="q")
    ax[1].set_ylabel("q [rad]")
    ax[2].plot(r[:, K.REC["t"]], r[:, K.REC["contact_upper_normal_force"]], label="F_n upper")
    ax[2].plot(r[:, K.REC["t"]], r[:, K.REC["contact_lower_normal_force"]], label="F_n lower")
    ax[2].set_ylabel("normal force [N]")
    ax[2].set_xlabel("t [s]")
    events = ((res.t_contact_lower, "k", "lower finger"), (res.t_contact_upper, "r", "upper finger"))
    for a in ax:
        for tv, c, name in events:
            if tv is not None:
                a.axvline(tv, color=c, lw=0.8, ls="--", label=f"first contact, {name}: {tv * 1e3:.1f} ms")
    for a in ax:
        handles, labels = a.get_legend_handles_labels()
        keep = [i for i, lab in enumerate(labels) if a is ax[1] or not lab.startswith("first contact")]
        legend_outside(a, [handles[i] for i in keep], [labels[i] for i in keep], fontsize=8)
    fig.suptitle(f"section 4.3 drop (gap {res.gap * 1e3:g} mm)")
    fig.tight_layout()
    return save_figure(fig, path, formats)
