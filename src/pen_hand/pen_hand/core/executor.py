"""One way to run many independent tasks: serially, or on a local process pool (no rclpy).

Every experiment that runs many closed loops (sweeps, portraits, calibration)
goes through :func:`executor`, so a backend (today: this process, or local
worker processes) is chosen in one place and the experiments never see it.

>>> with executor(jobs=2) as ex:
...     for i, result in ex.imap_unordered(pow, [(2, 3), (3, 2)]):
...         pass
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "executor", "default_jobs"]


def default_jobs() -> int:
    """Worker processes when none is asked for: every core."""
    return os.cpu_count() or 1


class Executor:
    """Runs ``fn(*args)`` for many argument tuples; results as they complete.

    Subclasses implement :meth:`submit`; :meth:`imap_unordered` and
    :meth:`map` are built on it.  Use as a context manager.
    """

    workers: int = 1

    def submit(self, fn: Callable, *args: Any) -> Future:
        raise NotImplementedError

    def imap_unordered(self, fn: Callable, arg_tuples: Iterable[Sequence]) -> Iterator[tuple[int, Any]]:
        """``(index, fn(*args))`` for each argument tuple, in completion order.

        On an exception (or when the consumer stops early) the tasks not yet
        started are cancelled and the exception propagates.
        """
        pending: dict[Future, int] = {self.submit(fn, *args): i for i, args in enumerate(arg_tuples)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    yield i, fut.result()
        finally:
            for fut in pending:
                fut.cancel()

    def map(self, fn: Callable, arg_tuples: Iterable[Sequence]) -> list:
        """``[fn(*args) ...]`` in the order of ``arg_tuples``."""
        tasks = list(arg_tuples)
        out: list = [None] * len(tasks)
        for i, value in self.imap_unordered(fn, tasks):
            out[i] = value
        return out

    def close(self) -> None:
        """Release the workers."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(Executor):
    """Runs each task at once, in this process (``jobs=1``: no pickling, exact tracebacks)."""

    def submit(self, fn: Callable, *args: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # delivered by result(), as a pool would
            fut.set_exception(exc)
        return fut

    def imap_unordered(self, fn: Callable, arg_tuples: Iterable[Sequence]) -> Iterator[tuple[int, Any]]:
        # lazily, one task at a time: a consumer that stops early runs no more
        for i, args in enumerate(arg_tuples):
            yield i, fn(*args)


class ProcessExecutor(Executor):
    """Local worker processes (``concurrent.futures.ProcessPoolExecutor``)."""

    def __init__(self, workers: int):
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers)

    def submit(self, fn: Callable, *args: Any) -> Future:
        return self._pool.submit(fn, *args)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def executor(jobs: int | None = None, tasks: int | None = None) -> Executor:
    """The executor for ``jobs`` workers (default: every core).

    Parameters
    ----------
    jobs : int, optional
        Worker processes; 1 runs serially in this process.
    tasks : int, optional
        How many tasks will be submitted: never more workers than tasks.

    Raises
    ------
    ValueError
        ``jobs`` is not an integer >= 1.
    """
    if jobs is None:
        jobs = default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs = {jobs!r}: allowed: an integer >= 1")
    if tasks is not None:
        jobs = max(1, min(jobs, tasks))
    return SerialExecutor() if jobs == 1 else ProcessExecutor(jobs)
