"""`pen-hand bag repair`: make the bag of a crashed run readable again."""

from __future__ import annotations

import argparse

__all__ = ["ORDER", "EXAMPLE", "register", "repair"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): last: a repair tool
ORDER = 80

EXAMPLE = """\
pen-hand bag repair runs/20260101-120000-graph
pen-hand bag repair runs/20260101-120000-graph --summary"""


def register(subparsers) -> None:
    """Add the ``bag`` subcommand (verb ``repair``) to ``subparsers``."""
    p = subparsers.add_parser(
        "bag",
        help="repair the bag of a run whose recorder crashed (SIGKILL, full disk)",
        description="Work on a run's rosbag2 bag.",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
        allow_abbrev=False,
    )
    verbs = p.add_subparsers(dest="verb", metavar="VERB", title="verbs")
    verbs.required = True
    r = verbs.add_parser(
        "repair",
        help="rebuild the index, footer and metadata.yaml from the complete chunks",
        description="Rebuild the MCAP index and footer and metadata.yaml of RUN_FOLDER/bag from whatever "
        "chunks are complete (the recorder writes one at least every 0.5 s, so a crash loses at most the "
        "last second), as `ros2 bag reindex` does.  The repaired bag replaces the old one, which is kept "
        "as RUN_FOLDER/bag.unrepaired; a bag that opens already is left as it is.",
        allow_abbrev=False,
    )
    r.add_argument("run_folder", metavar="RUN_FOLDER", help="the run folder (or a bag folder)")
    r.add_argument(
        "--summary",
        action="store_true",
        help="also rebuild summary.json and trajectory.npz from the repaired bag where they are missing",
    )
    r.add_argument("--force", action="store_true", help="rewrite the bag even if it opens already")
    r.add_argument("--json", action="store_true", help="print the report as JSON")
    # --traceback after the verb too (pen_hand.cli adds it to the subcommand's own parser only)
    from pen_hand.cli import TRACEBACK_HELP

    r.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS, help=TRACEBACK_HELP)
    r.set_defaults(func=repair)


def repair(args) -> int:
    """``pen-hand bag repair RUN_FOLDER``: one line (or JSON) saying what was recovered; exit 0."""
    from pen_hand.ros.bag_repair import repair_bag, report_json

    report = repair_bag(args.run_folder, summary=args.summary, force=args.force)
    print(report_json(report) if args.json else f"pen-hand: {report.line()}")
    return 0
