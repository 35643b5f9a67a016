"""The lab's ``pen-hand`` verbs (``drop``, ``sweep``, ``portraits``, ``report``, ``calibrate``), found by
``pen-hand`` through the entry-point group ``pen_hand.verbs`` (pen_lab's setup.py), and the options they share
besides ``--config``/``--set`` (:func:`pen_hand.cli.add_config_arguments`): the backend of the experiments
(``--jobs``, ``--scheduler``, ``--workers``) and the figure formats (``--format``).

As every verb module, this one imports nothing heavy at module level (``pen-hand --help`` stays fast).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pen_lab.core.executor import Backend

__all__ = ["add_backend_arguments", "backend_of", "add_format_arguments"]


def add_backend_arguments(
    parser: argparse.ArgumentParser,
    *,
    jobs_default: int | None = None,
    jobs_help: str = "local worker processes (default: all cores; 1: in this process)",
) -> None:
    """Add ``--jobs N`` and ``--scheduler URL`` / ``--workers N`` (mutually exclusive) to an experiment's verb.

    :func:`backend_of` combines them into the :class:`pen_lab.core.executor.Backend`
    that the experiment functions take as ``jobs``.  Neither ``--scheduler`` nor
    ``--workers`` given: ``--jobs`` local processes (``jobs_default``: None, every core).
    """
    parser.add_argument("--jobs", "-j", type=int, default=jobs_default, help=jobs_help)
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
    """The :class:`pen_lab.core.executor.Backend` of ``--jobs``, ``--scheduler`` and ``--workers``.

    Raises
    ------
    pen_lab.core.executor.BackendError
        (a ``ValueError``: exit 2) a value not allowed, named by its flag; before anything runs.
    """
    from pen_lab.core.executor import Backend, check_backend

    jobs, scheduler, workers = (getattr(args, k, None) for k in ("jobs", "scheduler", "workers"))
    check_backend(
        jobs, scheduler, workers, names={"jobs": "--jobs", "scheduler": "--scheduler", "workers": "--workers"}
    )
    return Backend(jobs=jobs, scheduler=scheduler, workers=workers)


def add_format_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--format FMT[,FMT...]`` (repeatable) to a figure-drawing command.

    ``args.formats`` is a tuple such as ``("png", "svg")``: always ``png`` first (report.md
    embeds the PNGs), then each other format asked for once; default ``("png",)``.  Hand it to
    the experiment functions' ``formats`` keyword.  An unknown format exits 2 with a message
    naming it and what is allowed (:data:`pen_lab.core.experiments.figures.FIGURE_FORMATS`).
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
        from pen_lab.core.experiments.figures import parse_formats

        try:
            new = parse_formats(values)
        except ValueError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        setattr(namespace, self.dest, parse_formats([*getattr(namespace, self.dest, ()), *new]))
