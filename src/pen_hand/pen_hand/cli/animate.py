"""`pen-hand animate`: an animation (GIF or MP4) of a run folder: the pen, the fingertips, the fingers and
the wrist over time, with the contact forces and a time stamp (:mod:`pen_hand.core.animation`)."""

from __future__ import annotations

__all__ = ["ORDER", "EXAMPLE", "register", "main", "add_animation_arguments", "animation_options"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): after run, whose run folders it draws
ORDER = 30

EXAMPLE = """\
pen-hand animate runs/<run> --out run.gif
pen-hand animate runs/<run> --out slow.gif --speed 0.25 --start 1 --end 2"""

DEFAULT_NAME = "animation.gif"


def add_animation_arguments(p, *, out_help: str | None) -> None:
    """``--speed``, ``--fps``, ``--start``, ``--end``, ``--no-progress`` (and ``--out`` unless ``out_help`` is None)."""
    from pen_hand.core.animation_request import MAX_FPS, MAX_SPEED

    if out_help is not None:
        p.add_argument("--out", metavar="FILE.gif|FILE.mp4", default=None, help=out_help)
    p.add_argument(
        "--speed",
        metavar="X",
        default="1",
        help=f"simulated seconds per second of video: 1 real time (default), 0.25 four times slower; "
        f"> 0, <= {MAX_SPEED:g}",
    )
    p.add_argument("--fps", metavar="N", default="20", help=f"frames per second of video, 1..{MAX_FPS} (default 20)")
    p.add_argument("--start", metavar="S", default=None, help="first simulated time drawn [s] (default: the first)")
    p.add_argument("--end", metavar="S", default=None, help="last simulated time drawn [s] (default: the last)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(subparsers) -> None:
    """Add the ``animate`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        "animate",
        help="animate a run folder (GIF or MP4): pen, fingertips, wrist, contact forces over time",
        description="Draw a run (a folder of `pen-hand run`, in-process or graph) frame by frame: the pen "
        "(its length and width from the run's config.yaml), the two fingertips (radius d) on their finger "
        "bodies along the hand's y2 axis, the wrist on z0 with a tick along x2, each contact's force on the "
        "pen as an arrow (green sticking, orange sliding), the time stamp, q and θ, and below them q(t), θ(t) "
        "and the reference with a cursor.  Read from RUN_FOLDER/trajectory.npz (an in-process run's 1 kHz "
        "plant rows when it has them, else the 100 Hz samples), or from RUN_FOLDER/bag when there is no "
        "trajectory.npz.  A frame shows the latest sample at or before its time.  GIF is written with "
        "Pillow; MP4 needs ffmpeg on the PATH.  The finger bodies and the wrist are schematic (the study "
        "gives no shapes for them).",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    p.add_argument("run_folder", metavar="RUN_FOLDER", help="a run folder (trajectory.npz or bag/, and config.yaml)")
    add_animation_arguments(p, out_help=f"the file to write, .gif or .mp4 (default RUN_FOLDER/{DEFAULT_NAME})")
    p.set_defaults(func=main)


def _number(option: str, text, kind=float):
    """``text`` as a number of ``kind``; a ValueError naming ``option`` otherwise."""
    if text is None:
        return None
    try:
        return kind(text)
    except (TypeError, ValueError):
        what = "an integer" if kind is int else "a number"
        raise ValueError(f"{option} {text!r}: not {what}") from None


def animation_options(args, out: str, out_option: str = "--out") -> dict:
    """The keyword arguments of :func:`pen_hand.core.animation.write_animation` from ``args`` (checked)."""
    from pen_hand.core.animation_request import check_animation_request

    opts = {
        "out": out,
        "speed": _number("--speed", args.speed),
        "fps": _number("--fps", args.fps, int),
        "start": _number("--start", args.start),
        "end": _number("--end", args.end),
    }
    check_animation_request(**opts, out_option=out_option)
    opts["progress"] = not args.no_progress
    return opts


def main(args) -> int:
    """Animate the run folder of ``args``; print the file written."""
    from pathlib import Path

    folder = Path(args.run_folder)
    if not folder.is_dir():
        raise ValueError(f"RUN_FOLDER {args.run_folder!r}: not a folder; allowed: a run folder of `pen-hand run`")
    npz, bag, config = folder / "trajectory.npz", folder / "bag", folder / "config.yaml"
    if not npz.is_file() and not bag.is_dir():
        raise ValueError(f"RUN_FOLDER {args.run_folder!r}: holds neither trajectory.npz nor bag/")
    if not config.is_file():
        raise ValueError(f"RUN_FOLDER {args.run_folder!r}: has no config.yaml (the run's dimensions)")
    opts = animation_options(
        args, args.out if args.out is not None else str(folder / DEFAULT_NAME)
    )  # every option checked before anything is read or drawn

    from pen_common.core.params import load_config
    from pen_common.core.scene import Dimensions
    from pen_hand.core.animation import series_of_trajectory, write_animation

    cfg = load_config(config)
    traj, source = _read_run(folder, npz)
    amp, freq = cfg.controller.reference.amplitude, cfg.controller.reference.frequency
    title = f"{folder.name}: A = {amp:g} rad, ω = {freq:g} rad/s"
    anim = write_animation(series_of_trajectory(traj, Dimensions.from_config(cfg), title=title), **opts)
    print(
        f"pen-hand animate: {anim.path} ({anim.frames} frames, {anim.fps} fps, speed {anim.speed:g}, "
        f"t = {anim.start:.3f} .. {anim.end:.3f} s, {anim.bytes / 1024:.0f} kB) from {folder / source}"
    )
    return 0


def _read_run(folder, npz):
    """The run's trajectory, from ``trajectory.npz`` (else its bag), and which it was; a ValueError in one
    line when neither can be read (an empty, zero-byte, random, truncated or half-written file, bad
    metadata, a message the reader does not know): what the reader said, and what would do."""
    if npz.is_file():
        from pen_hand.core.trajectory import Trajectory

        reader, source = (lambda: Trajectory.load(npz)), "trajectory.npz"
    else:
        from pen_hand.ros.bag import trajectory_from_bag

        reader, source = (lambda: trajectory_from_bag(folder)), "bag"
    try:
        return reader(), source
    except (MemoryError, RecursionError):
        raise
    except Exception as exc:  # the readers' errors are of every kind (rosbags, mcap, numpy, zipfile, yaml)
        reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
        repair = ""
        if source == "bag":
            from pen_hand.ros.bag import SampleLoss, UndecodableMessage

            # a repair rebuilds a bag's index, not its content: no advice to repair a bag that opens but does not add up
            if not isinstance(exc, (SampleLoss, UndecodableMessage)):
                repair = f"; or rebuild it: pen-hand bag repair {folder}"
        raise ValueError(
            f"RUN_FOLDER '{folder}': its {source} cannot be read ({reason}); allowed: a run folder "
            f"written by `pen-hand run`{repair}"
        ) from exc
