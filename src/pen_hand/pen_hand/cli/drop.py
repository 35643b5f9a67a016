"""`pen-hand drop`: the study's section 4.3 exercise (fingers still, pen released)."""

from __future__ import annotations

__all__ = ["register", "main", "plot_drop"]


def register(subparsers) -> None:
    """Add the ``drop`` subcommand to ``subparsers``."""
    from pen_sim_node.core.drop import DROP_DURATION, DROP_GAP, DROP_OFFSET

    p = subparsers.add_parser(
        "drop",
        help=f"section 4.3: fingers held still, pen dropped {DROP_OFFSET * 1e3:g} mm off-centre",
        description="Run the study's section 4.3 exercise: the hand is locked, the fingertip surfaces "
        "are GAP apart, the pen is released horizontally with its centre OFFSET to the side. "
        "Prints the contact times, the time it comes to rest and the final pose.",
        epilog="example: pen-hand drop --json   |   pen-hand drop --gap 0.010 --set contact.restitution=0.5",
    )
    p.add_argument("--config", help="parameter YAML (default: config/pen_hand.yaml)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter, e.g. --set friction.mu_static=0.8 (repeatable)",
    )
    p.add_argument("--gap", type=float, default=DROP_GAP, help=f"fingertip surface gap [m] (default {DROP_GAP})")
    p.add_argument(
        "--offset", type=float, default=DROP_OFFSET, help=f"initial x of the pen centre [m] (default {DROP_OFFSET})"
    )
    p.add_argument(
        "--duration", type=float, default=DROP_DURATION, help=f"simulated time [s] (default {DROP_DURATION})"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", metavar="PNG", help="also draw y, q and contact forces against time")
    p.set_defaults(func=main)


def main(args) -> int:
    """Run the drop of ``args``; print its events (or JSON) and optionally plot them."""
    import json

    from pen_common.core.params import load_config
    from pen_sim_node.core.drop import run_drop

    base = load_config(args.config, args.overrides)
    res = run_drop(args.gap, args.offset, args.duration, base=base)
    summary = res.summary()
    if args.plot:
        plot_drop(res, args.plot)
        summary["plot"] = args.plot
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


def plot_drop(res, path: str) -> None:
    """Pen centre, angle and normal forces of a drop against time, to the PNG ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_sim_node.core import kernel as K

    r = res.rows
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
    ax[0].plot(r[:, K.REC["t"]], r[:, K.REC["pen_x"]] * 1e3, label="x")
    ax[0].plot(r[:, K.REC["t"]], r[:, K.REC["pen_y"]] * 1e3, label="y")
    ax[0].set_ylabel("pen centre [mm]")
    ax[0].legend()
    ax[1].plot(r[:, K.REC["t"]], r[:, K.REC["pen_angle"]])
    ax[1].set_ylabel("q [rad]")
    ax[2].plot(r[:, K.REC["t"]], r[:, K.REC["contact_upper_normal_force"]], label="F_n upper")
    ax[2].plot(r[:, K.REC["t"]], r[:, K.REC["contact_lower_normal_force"]], label="F_n lower")
    ax[2].set_ylabel("normal force [N]")
    ax[2].set_xlabel("t [s]")
    ax[2].legend()
    for a in ax:
        for tv, c in ((res.t_contact_lower, "k"), (res.t_contact_upper, "r")):
            if tv is not None:
                a.axvline(tv, color=c, lw=0.8, ls="--")
    fig.suptitle(f"section 4.3 drop (gap {res.gap * 1e3:g} mm)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
