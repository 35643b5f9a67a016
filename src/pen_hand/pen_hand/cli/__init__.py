"""``pen-hand``: the one user entry point of the pen-wiggling hand.

Its commands (verbs) are found, as ros2cli finds its verbs, through the entry-point
group :data:`VERB_GROUP` (``pen_hand.verbs``): each installed package lists
``name = package.cli.module`` in its setup.py (pen_hand: ``run``, ``animate``,
``bag``; pen_lab: ``drop``, ``sweep``, ``portraits``, ``report``, ``calibrate``).
A verb module exposes

``register(subparsers)``
    adds its parser with ``subparsers.add_parser(name, help=..., ...)`` and sets
    ``func(args) -> int`` on it with ``parser.set_defaults(func=...)``;

``EXAMPLE`` (optional)
    one or more example command lines, shown by ``pen-hand --help``;

``ORDER`` (optional)
    its place in ``pen-hand --help`` (smaller first, then by name; default
    :data:`DEFAULT_ORDER`): what to run first comes first.

A verb imports numpy, numba, rclpy and the like inside ``func``, never at module
level, so that ``pen-hand --help`` stays fast.  A verb whose module does not
import (a package half installed) is left out with a one-line warning; the
others still work.

Errors: a :class:`pen_common.core.params.ConfigError` or a ``ValueError`` raised by
input validation prints ``pen-hand: error: <message>`` and exits 2 (``--traceback``,
before or after the subcommand, shows the traceback instead); an ``OSError`` (a path
the system refuses) is said in one line too, exit 2 (1 for a full disk, with the
free space); running out of memory (a small ``ulimit -v``) is one line, exit 1;
Ctrl-C exits 130.  A
misspelled subcommand gets a "did you mean" and exit 2; no parser takes abbreviated
options (``--realtim`` is refused, not read as ``--realtime``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType

PROG = "pen-hand"

#: the entry-point group every package registers its ``pen-hand`` verbs in (``name = package.cli.module``)
VERB_GROUP = "pen_hand.verbs"
#: the ``--help`` place of a verb module without ``ORDER``
DEFAULT_ORDER = 100

DESCRIPTION = """\
A bio-inspired robot hand wiggling a pen between two fingertips, simulated as a
ROS 2 Jazzy node graph in Python (plant, sensors, pose estimator, impedance
controller), after the study in docs/model.md.  Parameters come from one file,
config/pen_hand.yaml (or $PEN_HAND_CONFIG); SI units throughout."""


def verb_modules() -> dict[str, str]:
    """Every registered verb: ``{name: module}`` from the installed packages' entry points
    (group :data:`VERB_GROUP`); a name registered twice keeps its first module."""
    from importlib.metadata import entry_points

    out: dict[str, str] = {}
    for ep in entry_points(group=VERB_GROUP):
        out.setdefault(ep.name, ep.value)
    return out


def _load_verbs(verbs: dict[str, str]) -> list[tuple[str, ModuleType]]:
    """The verb modules that import and have ``register``, in ``--help`` order; one warning line for each other."""
    loaded = []
    for name, target in verbs.items():
        try:
            module = importlib.import_module(target)
            if not callable(getattr(module, "register", None)):
                raise AttributeError(f"module {target} has no register(subparsers)")
        except Exception as exc:  # a broken plugin must not take the other verbs down
            _warn(f"command '{name}' ({target}) is not available: {type(exc).__name__}: {exc}")
            continue
        loaded.append((name, module))
    return sorted(loaded, key=lambda nm: (getattr(nm[1], "ORDER", DEFAULT_ORDER), nm[0]))


def _warn(message: str) -> None:
    print(f"{PROG}: warning: {' '.join(message.split())}", file=sys.stderr)


def add_config_arguments(parser: argparse.ArgumentParser, example: str = "reference.frequency=19.0") -> None:
    """Add the usual ``--config PATH`` and ``--set KEY=VALUE`` options to a subcommand (every verb's one
    declaration of them; ``example`` is the override its help shows).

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
        help=f"override one parameter, e.g. --set {example} (repeatable)",
    )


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
    for name, module in _load_verbs(verb_modules()):
        try:
            module.register(subparsers)
        except Exception as exc:  # as a module that does not import: one line, the other verbs stay
            _warn(f"command '{name}' ({module.__name__}) is not available: {type(exc).__name__}: {exc}")
            continue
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


#: the smallest address-space limit (``ulimit -v``, KiB) a command is started under.  Measured on
#: this machine (``pen-hand run --duration 0.2``, graph and in-process): 1.5 GiB runs; 1.1 GiB ends a
#: node in a segmentation fault, 0.6 GiB in ``std::bad_alloc`` (abort), 0.2 GiB in llvmlite's
#: "could not load libllvmlite.so": none of them a message that names the limit
MIN_ADDRESS_SPACE_KIB = 1536 * 1024


def address_space_problem() -> str | None:
    """One line when ``ulimit -v`` is below :data:`MIN_ADDRESS_SPACE_KIB`, else None."""
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY or soft >= MIN_ADDRESS_SPACE_KIB * 1024:
        return None
    return (
        f"the address-space limit (`ulimit -v`) is {soft // 1024} KiB; allowed: {MIN_ADDRESS_SPACE_KIB} KiB "
        "(1.5 GiB) or more, or unlimited (numpy, numba and the ROS 2 middleware map that much; "
        "less ends a node in a crash)"
    )


#: what an allocation that failed says, in the messages of the libraries a command loads
_NO_MEMORY = ("cannot allocate memory", "failed to map segment", "out of memory", "std::bad_alloc", "memoryerror")


def out_of_memory_line(exc: BaseException) -> str | None:
    """One line for an error that is the process running out of (address-space) memory, else None.

    Under a small ``ulimit -v`` numpy, numba, llvmlite and rclpy fail as a MemoryError, an
    ImportError ("failed to map segment from shared object") or a RuntimeError ("std::bad_alloc").
    """
    text = f"{type(exc).__name__}: {exc}"
    if not isinstance(exc, MemoryError) and not any(m in text.lower() for m in _NO_MEMORY):
        return None
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    limit = "unlimited" if soft == resource.RLIM_INFINITY else f"{soft // 1024} KiB"
    first = " ".join(text.split())[:200]
    return (
        f"out of memory ({first}); the address-space limit (`ulimit -v`) is {limit}; allowed: "
        f"{MIN_ADDRESS_SPACE_KIB} KiB (1.5 GiB) or more, or `ulimit -v unlimited`"
    )


def main(argv: list[str] | None = None) -> int:
    """Run ``pen-hand``; returns the process exit code."""
    import os

    from pen_hand.core.threads import single_threaded

    # one BLAS/OpenMP thread per process (the loop's arrays are tiny; a sweep's workers are the
    # parallelism), unless the user set otherwise; before numpy is imported by a subcommand
    single_threaded(os.environ)
    parser = build_parser()
    args = parser.parse_args(argv)
    from pen_common.core.params import ConfigError

    func = getattr(args, "func", None)
    if func is None:  # a verb whose register() failed half way (warned above)
        parser.error(f"command '{args.command}' is not available")
    memory = address_space_problem()
    if memory is not None:  # before numpy, numba or rclpy is loaded: they fail below it with no useful word
        print(f"{PROG}: error: {memory}", file=sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt as exc:
        print(f"{PROG}: {str(exc) or 'interrupted'}", file=sys.stderr)  # a sweep's says what it kept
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
    except OSError as exc:  # a path the system refuses, a full disk: one line, not a traceback
        if args.traceback:
            raise
        from pen_hand.core.diskspace import FULL_DISK_ERRNOS, os_error_line

        print(f"{PROG}: error: {os_error_line(exc)}", file=sys.stderr)
        return 1 if exc.errno in FULL_DISK_ERRNOS else 2
    except (MemoryError, ImportError, RuntimeError) as exc:
        # out of memory (a small `ulimit -v`) shows as any of these, from numpy, numba, llvmlite or rclpy
        line = out_of_memory_line(exc)
        if line is None or args.traceback:
            raise
        print(f"{PROG}: error: {line}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
