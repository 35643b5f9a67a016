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
input validation prints ``pen-hand: error: <message>`` and exits 2 (``--traceback``,
before or after the subcommand, shows the traceback instead); Ctrl-C exits 130.  A
misspelled subcommand gets a "did you mean" and exit 2; no parser takes abbreviated
options (``--realtim`` is refused, not read as ``--realtime``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pen_hand.core.executor import Backend

PROG = "pen-hand"

#: Subcommand module names, in the order ``--help`` lists them.
SUBCOMMANDS = ("drop", "run", "animate", "sweep", "portraits", "report", "calibrate", "bag")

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


def add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--scheduler URL`` and ``--workers N`` (mutually exclusive) to a subcommand with ``--jobs``.

    :func:`backend_of` combines them with ``--jobs`` into the
    :class:`pen_hand.core.executor.Backend` that the experiment functions take
    as ``jobs``.  Neither given: ``--jobs`` local processes, no scheduler.
    """
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--scheduler",
        metavar="URL",
        default=None,
        help="send the work to an existing Dask scheduler, e.g. tcp://HOST:8786 (started with `dask scheduler`; "
        "its workers, `dask worker tcp://HOST:8786 --nthreads 1`, need this repository's venv); "
        "--jobs is then unused; results are the same as on local processes",
    )
    group.add_argument(
        "--workers",
        metavar="N",
        type=int,
        default=None,
        help="start a local Dask cluster of N single-threaded worker processes for this command, with its "
        "dashboard (link printed at the start; closed at the end); --jobs is then unused",
    )


def backend_of(args: argparse.Namespace) -> Backend:
    """The :class:`pen_hand.core.executor.Backend` of ``--jobs``, ``--scheduler`` and ``--workers``.

    Raises
    ------
    pen_hand.core.executor.BackendError
        (a ``ValueError``: exit 2) a value not allowed, named by its flag; before anything runs.
    """
    from pen_hand.core.executor import Backend, check_backend

    jobs, scheduler, workers = (getattr(args, k, None) for k in ("jobs", "scheduler", "workers"))
    check_backend(
        jobs, scheduler, workers, names={"jobs": "--jobs", "scheduler": "--scheduler", "workers": "--workers"}
    )
    return Backend(jobs=jobs, scheduler=scheduler, workers=workers)


def build_parser() -> argparse.ArgumentParser:
    """The ``pen-hand`` parser with every subcommand that exists."""
    parser = _Parser(
        prog=PROG, description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    parser.add_argument("--version", action=_VersionAction)
    parser.add_argument("--traceback", action="store_true", help=TRACEBACK_HELP)
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", title="commands", parser_class=argparse.ArgumentParser
    )
    subparsers.required = True
    parser.commands = subparsers.choices
    examples: list[str] = []
    for name in SUBCOMMANDS:
        module = _load_subcommand(name)
        module.register(subparsers)
        examples.extend(f"  {line}" for line in _examples(name, module, subparsers.choices.get(name)))
    for sub in subparsers.choices.values():
        # argparse reads allow_abbrev when parsing: --realtim is a typo in every subcommand, not an abbreviation
        sub.allow_abbrev = False
        if "--traceback" not in sub._option_string_actions:
            # also after the subcommand; SUPPRESS keeps the top-level value when not given here
            sub.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS, help=TRACEBACK_HELP)
    parser.epilog = "examples:\n" + "\n".join(examples)
    return parser


TRACEBACK_HELP = "on an input error, show the full traceback instead of one line"


class _Parser(argparse.ArgumentParser):
    """The top-level parser: a misspelled subcommand gets a "did you mean" (exit 2), not the list of all."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        #: the subcommands' parsers by name (set by :func:`build_parser`)
        self.commands: dict[str, argparse.ArgumentParser] = {}

    def parse_known_args(self, args=None, namespace=None):
        argv = list(sys.argv[1:] if args is None else args)
        # the top-level options take no value: the first word that is not an option is the subcommand
        word = next((a for a in argv if not a.startswith("-")), None)
        if word is not None and self.commands and word not in self.commands:
            import difflib

            close = difflib.get_close_matches(word, list(self.commands), n=1)
            hint = f"did you mean '{close[0]}'?" if close else "choose from " + ", ".join(self.commands)
            self.error(f"unknown command '{word}'; {hint}")
        return super().parse_known_args(argv, namespace)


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
        print(f"{PROG} {text}")  # to stdout, as python --version and most tools do
        parser.exit()


def add_format_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--format FMT[,FMT...]`` (repeatable) to a figure-drawing command.

    ``args.formats`` is a tuple such as ``("png", "svg")``: always ``png`` first (report.md
    embeds the PNGs), then each other format asked for once; default ``("png",)``.  Hand it to
    the experiment functions' ``formats`` keyword.  An unknown format exits 2 with a message
    naming it and what is allowed (:data:`pen_hand.core.experiments.figures.FIGURE_FORMATS`).
    """
    parser.add_argument(
        "--format",
        dest="formats",
        metavar="FMT[,FMT]",
        action=_FormatsAction,
        default=("png",),
        help="figure file formats: png (always written), svg, pdf; comma-separated or repeated, "
        "e.g. --format png,svg,pdf (default png)",
    )


class _FormatsAction(argparse.Action):
    """``--format``: validated at parse time, accumulated over repeats."""

    def __call__(self, parser, namespace, values, option_string=None):
        from pen_hand.core.experiments.figures import parse_formats

        try:
            new = parse_formats(values)
        except ValueError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        setattr(namespace, self.dest, parse_formats([*getattr(namespace, self.dest, ()), *new]))


def main(argv: list[str] | None = None) -> int:
    """Run ``pen-hand``; returns the process exit code."""
    import os

    from pen_hand.core.executor import SINGLE_THREADED

    # one BLAS/OpenMP thread per process (the loop's arrays are tiny; a sweep's workers are the
    # parallelism), unless the user set otherwise; before numpy is imported by a subcommand
    for key, value in SINGLE_THREADED.items():
        os.environ.setdefault(key, value)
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
