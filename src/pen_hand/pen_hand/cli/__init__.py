"""``pen-hand``: the one user entry point of the pen-wiggling hand.

Subcommands live in modules ``pen_hand/cli/<name>.py``.  Each exposes

``register(subparsers)``
    adds its parser with ``subparsers.add_parser(name, help=..., ...)`` and sets
    ``func(args) -> int`` on it with ``parser.set_defaults(func=...)``;

``EXAMPLE`` (optional)
    one or more example command lines, shown by ``pen-hand --help``.

A subcommand imports numpy, numba, rclpy and the like inside ``func``, never at
module level, so that ``pen-hand --help`` stays fast.  :data:`SUBCOMMANDS` is the
explicit list of subcommands.

Errors: a :class:`pen_common.core.params.ConfigError` or a ``ValueError`` raised by
input validation prints ``pen-hand: error: <message>`` and exits 2 (``--traceback``
shows the traceback instead); Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType

PROG = "pen-hand"

#: Subcommand module names, in the order ``--help`` lists them.
SUBCOMMANDS = ("drop", "run", "sweep", "portraits", "report", "calibrate")

DESCRIPTION = """\
A bio-inspired robot hand wiggling a pen between two fingertips, simulated as a
ROS 2 Jazzy node graph in Python (plant, sensors, pose estimator, impedance
controller), after the study in docs/model.md.  Parameters come from one file,
config/pen_hand.yaml (or $PEN_HAND_CONFIG); SI units throughout."""


def _load_subcommand(name: str) -> ModuleType:
    """Import the subcommand module ``pen_hand.cli.<name>``."""
    return importlib.import_module(f"pen_hand.cli.{name}")


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the usual ``--config PATH`` and ``--set KEY=VALUE`` options to a subcommand.

    Hand both to ``pen_common.core.params.load_config(args.config, args.set)``;
    ``--config`` defaults to None, meaning ``pen_common.core.params.DEFAULT_CONFIG``.
    """
    parser.add_argument(
        "--config",
        metavar="PATH",
        default=None,
        help="parameter file (default: $PEN_HAND_CONFIG, else config/pen_hand.yaml)",
    )
    parser.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override one parameter, e.g. --set reference.frequency=19.0 (repeatable)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``pen-hand`` parser with every subcommand that exists."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action=_VersionAction)
    parser.add_argument(
        "--traceback", action="store_true", help="on an input error, show the full traceback instead of one line"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    subparsers.required = True
    examples: list[str] = []
    for name in SUBCOMMANDS:
        module = _load_subcommand(name)
        module.register(subparsers)
        examples.extend(f"  {line}" for line in _examples(name, module, subparsers.choices.get(name)))
    parser.epilog = "examples:\n" + "\n".join(examples)
    return parser


def _examples(name: str, module: ModuleType, sub: argparse.ArgumentParser | None) -> list[str]:
    """Example command lines of one subcommand: its ``EXAMPLE``, else an epilog
    of the form ``example: CMD | CMD``, else ``pen-hand NAME --help``."""
    text = getattr(module, "EXAMPLE", None)
    if not text and sub is not None and (sub.epilog or "").lower().startswith("example"):
        text = "\n".join((sub.epilog or "").partition(":")[2].split("|"))
    lines = [line.strip() for line in (text or "").strip().splitlines() if line.strip()]
    return lines or [f"{PROG} {name} --help"]


class _VersionAction(argparse.Action):
    """``--version``, looked up only when asked (importlib.metadata is slow to import)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(
            option_strings, dest, nargs=0, default=default, help=help or "show the installed version and exit"
        )

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            from importlib.metadata import version

            text = version("pen_hand")
        except Exception:  # a bare source tree, not installed
            text = "unknown (not installed)"
        parser.exit(message=f"{PROG} {text}\n")


def main(argv: list[str] | None = None) -> int:
    """Run ``pen-hand``; returns the process exit code."""
    import os

    # one BLAS/OpenMP thread per process (the loop's arrays are tiny; a sweep's workers are the
    # parallelism), unless the user set otherwise; before numpy is imported by a subcommand
    for key in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(key, "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    from pen_common.core.params import ConfigError

    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`pen-hand ... | head`): not an error of ours
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except (ConfigError, ValueError) as exc:
        if args.traceback:
            raise
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
