"""`pen-hand report`: regenerate every figure of the study and the claim-by-claim report."""

from __future__ import annotations

from pen_hand.cli import add_config_arguments
from pen_lab.cli import add_backend_arguments, add_format_arguments, backend_of

__all__ = ["ORDER", "EXAMPLE", "register", "main"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): after portraits
ORDER = 60

EXAMPLE = """\
pen-hand report --out docs/report
pen-hand report --out runs/report-quick --quick"""


def register(subparsers) -> None:
    """Add the ``report`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        "report",
        help="regenerate Figs 4.3-4.4, 5.1, 6.3-6.6, the bifurcation diagram and report.md",
        description="Run every experiment of the study (frequency sweep, bifurcation sweep, phase portraits, "
        "drop exercise with the estimator, controller action, the imposed-wrist diagnostic) and "
        "write the figures and OUT/report.md, whose table sets each claim of the study beside "
        "this simulation's result.  Sweeps are kept in OUT/data and resumed on a rerun.",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    add_config_arguments(p)
    p.add_argument("--out", default="docs/report", help="output folder (default docs/report)")
    add_backend_arguments(p)
    p.add_argument("--quick", action="store_true", help="3 frequencies, 1 s runs: checks the pipeline, not the study")
    p.add_argument(
        "--replace",
        action="store_true",
        help="delete and rerun the sweeps under --out/data that hold another experiment or configuration "
        "(without it such a report is refused before it runs)",
    )
    p.add_argument("--no-progress", action="store_true")
    add_format_arguments(p)
    p.set_defaults(func=main)


def main(args) -> int:
    """Build the report of ``args`` and print the claims' verdicts."""
    import json
    import sys

    from pen_common.core.params import load_config
    from pen_hand.core.writable import check_writable_folder
    from pen_lab.core.executor import shared_backend
    from pen_lab.core.experiments.report import build_report

    backend = backend_of(args)
    cfg = load_config(args.config, args.set)
    check_writable_folder(args.out, "--out")  # before the experiments run, not after them
    from pen_lab.core.experiments.report import sweeps_replaced

    replaced = sweeps_replaced(cfg, args.out, args.quick)
    if replaced and not args.replace:
        # a --quick report into the default docs/report deleted the full study's sweeps without a word
        raise ValueError(
            f"--out {args.out!r}: {', '.join(replaced)} hold(s) the sweeps of another experiment or configuration, "
            "which this report would delete; allowed: another --out, or --replace to delete and rerun them"
        )
    cmd = "pen-hand report " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["report"] else "pen-hand report"
    with shared_backend(backend) as jobs:  # --workers N: one local cluster for every experiment
        out = build_report(
            cfg,
            args.out,
            jobs=jobs,
            progress=not args.no_progress,
            quick=args.quick,
            command=cmd.strip(),
            formats=args.formats,
        )
    summary = json.loads((out / "data" / "report.json").read_text())
    for k, c in summary["claims"].items():
        print(f"  ({k}) {c['verdict']:10s} {c['detail']}")
    strict = summary.get("total_strict", summary["total"])  # (e) by its stricter reading (doubling_band)
    print(
        f"claims score {strict:.2f} / 6 ((e) at 58 rad/s alone: {summary['total']:.2f}); wrote {out}/report.md "
        f"and figures in {summary['wall_s']:.0f} s"
    )
    return 0
