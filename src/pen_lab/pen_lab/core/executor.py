"""One way to run many independent tasks: serially, on local processes, or on Dask (no rclpy).

Why this file is over 300 lines: the three backends (serial, processes, Dask) and Dask's local cluster implement one contract.

Every experiment that runs many closed loops (sweeps, portraits, calibration)
goes through :func:`executor`, so a backend is chosen in one place and the
experiments never see it: this process (``jobs=1``), local worker processes
(``jobs=N``, the default: every core, no scheduler to start), or a Dask
cluster (:class:`Backend` with ``scheduler="tcp://HOST:8786"`` for an existing
one, ``workers=N`` for a local one with its dashboard).  Every backend yields
the same ``(index, result)`` pairs; only their order (completion order) and
the wall time differ.

>>> with executor(2) as ex:
...     for i, result in ex.imap_unordered(pow, [(2, 3), (3, 2)]):
...         pass

Dask is imported only when a Dask backend is asked for (``import pen_lab``
stays fast).  The shared arguments of a sweep or a calibration (the
configuration: about 3.4 kB pickled) travel inside each task: scattering them
once measured no faster at 40, 2 000 and 20 000 tasks on a LocalCluster, so
they are not scattered.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import socket
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any
from uuid import uuid4

from pen_hand.core.threads import SINGLE_THREADED  # the one home of the one-BLAS-thread rule

__all__ = [
    "Backend",
    "BackendError",
    "DASK_SCHEMES",
    "Executor",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "executor",
    "as_backend",
    "check_backend",
    "shared_backend",
    "local_cluster",
    "connect_timeout_s",
    "DASHBOARD_PORT",
    "default_jobs",
]


#: address schemes of a Dask scheduler (``scheme://HOST:PORT``; ``inproc://`` has no port)
DASK_SCHEMES = ("tcp", "tls", "ucx", "inproc")
_HOST_PORT = re.compile(r"(?P<scheme>tcp|tls|ucx)://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(?P<port>\d{1,5})")
_INPROC = re.compile(r"inproc://\S+")
#: the Dask dashboard's usual port (another one is picked when it is taken)
DASHBOARD_PORT = 8787
#: where the local cluster's dashboard and scheduler listen: loopback only (the dashboard shows the
#: tasks and offers a profiler to anyone who reaches it; Dask's own default is every interface)
LOCAL_HOST = "127.0.0.1"
#: environment variable: seconds a Dask connection (``--scheduler``) may take before it is given up
CONNECT_TIMEOUT_ENV = "PEN_HAND_DASK_TIMEOUT"
#: its default [s]: Dask's own connect time-out is 30 s, and a listener that accepts the connection
#: but never answers kept a sweep waiting past 240 s; a scheduler on a LAN answers in milliseconds
CONNECT_TIMEOUT_S = 10.0


def connect_timeout_s() -> float:
    """``$PEN_HAND_DASK_TIMEOUT`` (a number > 0), else :data:`CONNECT_TIMEOUT_S`.

    Raises
    ------
    BackendError
        Not a number > 0.
    """
    text = os.environ.get(CONNECT_TIMEOUT_ENV)
    if not text:
        return CONNECT_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and math.isfinite(value)):
        raise BackendError(f"{CONNECT_TIMEOUT_ENV}={text!r}: allowed: a number of seconds > 0")
    return value


class BackendError(ValueError):
    """A backend that cannot be used: bad arguments (raised before anything runs), or no
    Dask scheduler answering at the address."""


def _check_host(scheduler: str | None) -> None:
    """Refuse a scheduler address whose host name does not resolve (e.g. the placeholder ``HOST``)."""
    m = _HOST_PORT.fullmatch(scheduler or "")
    if m is None:  # inproc://
        return
    host = m["host"].strip("[]")
    try:
        socket.getaddrinfo(host, int(m["port"]), type=socket.SOCK_STREAM)
    except OSError as exc:  # socket.gaierror: unknown name
        raise BackendError(
            f"scheduler = {scheduler!r}: host {host!r} is not known ({exc}); allowed: the address of a "
            "running Dask scheduler, tcp://HOST:PORT with HOST its machine's name or IP address"
        ) from None


def _scheduler_problem(scheduler: object) -> bool:
    if not isinstance(scheduler, str):
        return True
    m = _HOST_PORT.fullmatch(scheduler)
    if m:
        return not 1 <= int(m["port"]) <= 65535
    return _INPROC.fullmatch(scheduler) is None


def check_backend(
    jobs: object = None, scheduler: object = None, workers: object = None, names: Mapping[str, str] | None = None
) -> None:
    """Raise :class:`BackendError` unless the three make a backend.

    ``names`` maps ``jobs``, ``scheduler``, ``workers`` to what the message
    calls them (a CLI passes its flags); default: the argument names.
    """
    n = {"jobs": "jobs", "scheduler": "scheduler", "workers": "workers"} | dict(names or {})

    def whole(v: object) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= 1

    if jobs is not None and not whole(jobs):
        raise BackendError(f"{n['jobs']} = {jobs!r}: allowed: an integer >= 1 (local worker processes)")
    if scheduler is not None and _scheduler_problem(scheduler):
        raise BackendError(
            f"{n['scheduler']} = {scheduler!r}: allowed: a Dask scheduler address tcp://HOST:PORT "
            "(or tls://HOST:PORT, ucx://HOST:PORT, inproc://...), e.g. tcp://192.168.1.10:8786"
        )
    if workers is not None and not whole(workers):
        raise BackendError(f"{n['workers']} = {workers!r}: allowed: an integer >= 1 (local Dask worker processes)")
    if scheduler is not None and workers is not None:
        raise BackendError(
            f"{n['scheduler']} = {scheduler!r} and {n['workers']} = {workers!r}: give one of them "
            f"({n['scheduler']} sends the work to an existing Dask cluster, {n['workers']} starts a local one)"
        )


@dataclass(frozen=True)
class Backend:
    """Where :func:`executor` runs the tasks.

    Parameters
    ----------
    jobs : int, optional
        Without ``scheduler`` and ``workers``: local worker processes (default:
        every core; 1 runs serially in this process).  Unused on Dask.
    scheduler : str, optional
        Address of an existing Dask scheduler, ``tcp://HOST:PORT`` (or ``tls://``,
        ``ucx://``, ``inproc://``); its workers run the tasks.  The cluster is
        never closed by us.
    workers : int, optional
        Start a local Dask cluster of this many single-threaded worker
        processes (with its dashboard) for the tasks, closed afterwards.

    Raises
    ------
    BackendError
        A value not allowed, or both ``scheduler`` and ``workers``.
    """

    jobs: int | None = None
    scheduler: str | None = None
    workers: int | None = None

    def __post_init__(self) -> None:
        check_backend(self.jobs, self.scheduler, self.workers)

    @property
    def dask(self) -> bool:
        """Whether the tasks run on Dask."""
        return self.scheduler is not None or self.workers is not None

    def describe(self) -> str:
        """One line for people: ``Dask scheduler tcp://...``, ``local Dask cluster of 2 workers``, ``2 local processes``."""
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        if self.workers is not None:
            return f"local Dask cluster of {self.workers} worker process(es)"
        jobs = self.jobs or default_jobs()
        return "this process" if jobs == 1 else f"{jobs} local processes"


def as_backend(spec: int | Backend | None) -> Backend:
    """``spec`` as a :class:`Backend`: an integer is ``Backend(jobs=spec)``, None ``Backend()``.

    Raises
    ------
    BackendError
        ``spec`` is neither (``jobs = ...: allowed: an integer >= 1``).
    """
    return spec if isinstance(spec, Backend) else Backend(jobs=spec)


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

    def abort(self) -> None:
        """Release the workers at once, the tasks still running lost (Ctrl-C); default: :meth:`close`."""
        self.close()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, kind, *exc) -> None:
        if kind is not None and issubclass(kind, KeyboardInterrupt):
            self.abort()  # Ctrl-C: no wait for the running tasks (a pool let them finish, then lost them)
        else:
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

    def abort(self) -> None:
        # the running tasks' processes ended now (the pool's own shutdown would wait for them); ``_processes``
        # is the pool's table of its workers (CPython 3.8-3.13)
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(timeout=5.0)


class DaskExecutor(Executor):
    """The workers of a Dask cluster: an existing one (``scheduler``) or a local one started here (``workers``).

    A task whose worker dies (killed, out of memory, machine lost) is rerun by
    the scheduler on another worker (up to ``distributed.scheduler.allowed-failures``
    deaths, 3 by default; then its result raises ``KilledWorker``); an
    exception raised by the task itself propagates, not retried.
    """

    def __init__(self, backend: Backend, tasks: int | None = None):
        import distributed  # lazy: Dask only for a Dask backend (a serial or pool run never loads it)

        if not backend.dask:
            raise BackendError(f"backend = {backend!r}: allowed: one with scheduler or workers")
        self.backend = backend
        self._cluster: Any = None
        self._client: Any = None
        if backend.workers is not None:
            n = backend.workers if tasks is None else max(1, min(backend.workers, tasks))
            self._cluster = local_cluster(n)
            try:
                self._client = distributed.Client(self._cluster, set_as_default=False)
            except BaseException:
                self._cluster.close()
                raise
        else:
            _check_host(backend.scheduler)  # an unknown host name is said at once, not after a time-out
            self._client = _connect(distributed, str(backend.scheduler))
        self._client.register_plugin(_switch_interval_plugin())
        # workers known now (an existing cluster may still be adding some)
        self.workers = max(1, sum(self._client.nthreads().values()))

    def submit(self, fn: Callable, *args: Any) -> Any:
        """A ``distributed.Future`` of ``fn(*args)`` (a unique key: never deduplicated)."""
        return self._client.submit(fn, *args, pure=False)

    def imap_unordered(self, fn: Callable, arg_tuples: Iterable[Sequence]) -> Iterator[tuple[int, Any]]:
        """``(index, fn(*args))`` in completion order (``distributed.as_completed``).

        When the consumer stops early or an exception propagates, the tasks not
        yet done are cancelled (a running one finishes on its worker, unheard).
        """
        from distributed import as_completed  # lazy: see __init__

        tag = f"{getattr(fn, '__name__', 'task')}-{uuid4().hex[:8]}"  # readable on the dashboard
        pending: dict[Any, tuple[int, Any]] = {}
        try:
            for i, args in enumerate(arg_tuples):
                fut = self._client.submit(fn, *args, key=f"{tag}-{i}")
                pending[fut.key] = (i, fut)
            # on our client's event loop (not the default client's: ours is never made the default)
            for fut in as_completed([f for _, f in pending.values()], loop=self._client.loop):
                i, _ = pending[fut.key]
                result = fut.result()  # a task's exception: raised here, its future cancelled below
                del pending[fut.key]
                fut.release()
                yield i, result
        finally:
            if pending:
                self._client.cancel([f for _, f in pending.values()])

    def close(self) -> None:
        """Close the client; close the cluster only if it was started here."""
        client, self._client = self._client, None
        if client is not None:
            client.close()
        cluster, self._cluster = self._cluster, None
        if cluster is not None:
            cluster.close()


def _connect(distributed: Any, scheduler: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``scheduler``, within :func:`connect_timeout_s`.

    Dask bounds the TCP connect but not the handshake after it (each side writes its own, then
    reads the other's with no time-out), so a listener that accepts and stays silent would hold
    the client for ever: a ``tcp://`` scheduler is first asked for its handshake's first byte
    (:func:`_probe`).  An ``inproc://`` address exists only inside the process that made it.

    Raises
    ------
    BackendError
        Nothing answered in time, the connection was refused, or what answered is no Dask
        scheduler: one line naming the address.
    """
    import dask  # lazy: Dask only for a Dask backend

    timeout = connect_timeout_s()
    hint = f"allowed: the address of a running Dask scheduler (time-out {timeout:g} s: {CONNECT_TIMEOUT_ENV})"
    if scheduler.startswith("inproc://"):
        from distributed.comm.inproc import global_manager  # lazy: as above

        try:
            listener = global_manager.get_listener_for(scheduler[len("inproc://") :])
        except Exception:  # not of the form IP/PID/N, or another process's
            listener = None
        if listener is None:
            raise BackendError(
                f"scheduler = {scheduler!r}: no Dask scheduler of this process there (an inproc:// address "
                f"lives inside the process that made it); {hint}, tcp://HOST:PORT"
            )
    m = _HOST_PORT.fullmatch(scheduler)
    if m is not None and m.group("scheme") == "tcp":
        _probe(m.group("host").strip("[]"), int(m.group("port")), timeout, scheduler, hint)
    client = distributed.Client.__new__(distributed.Client)
    try:
        with dask.config.set({"distributed.comm.timeouts.connect": f"{timeout}s"}):
            client.__init__(scheduler, timeout=timeout, set_as_default=False)
        return client
    except (OSError, TimeoutError) as exc:  # refused, or no answer in time
        _discard(client)
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BackendError(f"scheduler = {scheduler!r}: no Dask scheduler answered there ({reason}); {hint}") from None
    except Exception as exc:  # what answered is not a scheduler (Dask's own errors are of every kind)
        _discard(client)
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
        raise BackendError(f"scheduler = {scheduler!r}: not a Dask scheduler ({reason}); {hint}") from None


def _probe(host: str, port: int, timeout: float, scheduler: str, hint: str) -> None:
    """Connect to ``host:port`` and wait up to ``timeout`` for the first byte a Dask scheduler sends
    (its handshake, written at once on every connection); a BackendError otherwise."""
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            first = sock.recv(1)
    except TimeoutError:
        raise BackendError(
            f"scheduler = {scheduler!r}: something listens there but said nothing in {timeout:g} s "
            f"(a Dask scheduler answers at once); {hint}"
        ) from None
    except OSError as exc:
        raise BackendError(
            f"scheduler = {scheduler!r}: no Dask scheduler answered there ({exc.strerror or exc}); {hint}"
        ) from None
    if not first:
        raise BackendError(f"scheduler = {scheduler!r}: the listener there closed the connection at once; {hint}")


def _discard(client: Any) -> None:
    """Close a client whose start failed, at once: left to its ``__del__``, it waits 20 s for a
    scheduler that never was, then prints a traceback."""
    try:
        client.close(timeout=1)
    except Exception:
        pass
    client._Client__loop = None  # its __del__ then has nothing to close


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the dashboard's server binds
        try:
            s.bind((LOCAL_HOST, port))
        except OSError:
            return False
    return True


#: the GIL switch interval of a Dask worker process [s] (CPython's default: 0.005).  A worker
#: runs each task in a thread beside its event loop; every 5 ms the task thread handed the GIL
#: over to the loop's periodic callbacks, and for this GIL-bound loop that cost a lone worker
#: 25-45 % against a local process (one batch of 14 evaluations: 22.0 s in a worker thread, 18.0 s
#: with 0.1 s, 17.0 s in a plain process; benchmarks/scale_speed.py).  The loop still runs at
#: least every WORKER_SWITCH_INTERVAL, far inside Dask's heartbeat and time-outs (seconds).
WORKER_SWITCH_INTERVAL = 0.05


def _switch_interval_plugin() -> Any:
    """A worker plugin that sets :data:`WORKER_SWITCH_INTERVAL` on every worker, present and future.

    On an existing cluster (``--scheduler``) it changes that cluster's workers too (only their
    thread scheduling, never a result); defined here so that ``distributed`` stays a lazy import.
    """
    from distributed.diagnostics.plugin import WorkerPlugin  # lazy: see the docstring

    class SwitchInterval(WorkerPlugin):
        name = "pen-hand-switch-interval"

        def setup(self, worker) -> None:
            sys.setswitchinterval(WORKER_SWITCH_INTERVAL)

    return SwitchInterval()


def local_cluster(workers: int) -> Any:
    """Start a ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes.

    One BLAS/OpenMP thread per worker (:data:`SINGLE_THREADED`, unless set in
    the environment); scheduler and dashboard on loopback (:data:`LOCAL_HOST`), the
    dashboard on port :data:`DASHBOARD_PORT` if free,
    else on any port, its link printed to stderr.  The caller closes it.
    """
    import dask  # lazy: Dask only for a Dask backend
    import distributed

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {}) | SINGLE_THREADED
    port = DASHBOARD_PORT if _port_free(DASHBOARD_PORT) else 0
    # the worker's statistical profiler samples the task thread's stack every 10 ms, and
    # for this GIL-bound Python loop that stole a third of a lone worker's time (measured by
    # benchmarks/scale_speed.py: +50 % against a local process with 1 worker); off
    settings = {"distributed.nanny.pre-spawn-environ": env, "distributed.worker.profile.enabled": False}
    with dask.config.set(settings):
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host=LOCAL_HOST,
            dashboard_address=f"{LOCAL_HOST}:{port}",
        )
    link = cluster.dashboard_link
    note = ""
    if importlib.util.find_spec("bokeh") is None:
        base = link.rsplit("/", 1)[0]
        note = f" (its graphs need bokeh >= 3.1, not installed; the tables: {base}/info/main/workers.html)"
    size = f"{workers} worker{'s' if workers > 1 else ''}"
    print(f"Dask dashboard of the local cluster ({size}): {link}{note}", file=sys.stderr, flush=True)
    return cluster


@contextmanager
def shared_backend(spec: int | Backend | None) -> Iterator[int | Backend | None]:
    """One local Dask cluster for several :func:`executor` calls in a row.

    For ``Backend(workers=N)`` starts the cluster once (and prints its
    dashboard once), yields ``Backend(scheduler=<its address>)`` for the
    calls, and closes it on exit; any other ``spec`` is yielded unchanged.
    """
    backend = as_backend(spec)
    if backend.workers is None:
        yield spec
        return
    cluster = local_cluster(backend.workers)
    try:
        yield Backend(scheduler=cluster.scheduler_address)
    finally:
        cluster.close()


def executor(spec: int | Backend | None = None, tasks: int | None = None) -> Executor:
    """The executor of ``spec`` (default: every core, local processes).

    Parameters
    ----------
    spec : int or Backend, optional
        An integer is local worker processes (1 runs serially in this
        process); a :class:`Backend` may also name a Dask scheduler or ask for
        a local Dask cluster.
    tasks : int, optional
        How many tasks will be submitted: never more local workers than tasks
        (and with no task at all, no cluster is started or reached).

    Raises
    ------
    BackendError
        (a ``ValueError``) ``spec`` is not an integer >= 1 or a Backend; or no
        Dask scheduler answers at ``spec.scheduler``.
    """
    backend = as_backend(spec)
    if backend.dask:
        return SerialExecutor() if tasks == 0 else DaskExecutor(backend, tasks)
    jobs = backend.jobs or default_jobs()
    if tasks is not None:
        jobs = max(1, min(jobs, tasks))
    return SerialExecutor() if jobs == 1 else ProcessExecutor(jobs)
