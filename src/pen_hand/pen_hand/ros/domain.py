"""The ``ROS_DOMAIN_ID`` of a node-graph run, and the environment its processes get.

A run takes a domain no DDS participant on this host uses (so parallel runs
never cross-talk), derived from the orchestrator's pid; ``$PEN_HAND_DOMAIN_ID``
forces one.  The choice is atomic (:func:`reserve_domain_id`): a run holds an
exclusive ``flock`` on ``<runtime dir>/pen-hand/domains/<id>.lock`` for its
whole life, and a domain is taken only when its lock is free *and* its RTPS
ports are (the port check alone races: two runs started 0.36 s apart picked
the same id before either bound a port).  The kernel releases the lock when
the holder exits, even by SIGKILL, so a dead run never keeps a domain.  Discovery is limited to the host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the environment already
says otherwise.  No rclpy.
"""

from __future__ import annotations

import fcntl
import os
import socket
import tempfile
from collections.abc import Mapping
from pathlib import Path

from pen_hand.core.executor import SINGLE_THREADED  # the one home of the one-BLAS-thread rule

__all__ = [
    "FORCE_ENV",
    "SINGLE_THREADED",
    "DomainReservation",
    "lock_dir",
    "domain_in_use",
    "reserve_domain_id",
    "pick_domain_id",
    "graph_environment",
]

#: environment variable that forces the domain id (0..232)
FORCE_ENV = "PEN_HAND_DOMAIN_ID"


def _port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def domain_in_use(domain: int) -> bool:
    """Whether a DDS participant of ``domain`` runs on this host.

    Parameters
    ----------
    domain : int
        A ROS_DOMAIN_ID.

    Returns
    -------
    bool
        True when one of the RTPS well-known unicast discovery ports
        7410 + 250 d + 2 i (i = 0..7) is taken.
    """
    base = 7400 + 250 * domain + 10
    return not all(_port_free(base + 2 * i) for i in range(8))


def lock_dir() -> Path:
    """Where the domain locks live: ``$XDG_RUNTIME_DIR/pen-hand/domains`` (else the temp dir, per user)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime):
        d = Path(runtime) / "pen-hand" / "domains"
    else:
        d = Path(tempfile.gettempdir()) / f"pen-hand-{os.getuid()}" / "domains"
    d.mkdir(parents=True, exist_ok=True, mode=0o700)
    return d


class DomainReservation:
    """One ROS_DOMAIN_ID held by this process: an exclusive ``flock`` on its lock file until :meth:`release`
    (or the process's end).  ``locked`` is False only for a forced id another run holds (used anyway)."""

    def __init__(self, domain: int, fd: int | None):
        self.domain = domain
        self._fd = fd

    @property
    def locked(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> DomainReservation:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _try_lock(domain: int) -> int | None:
    """The descriptor of ``domain``'s lock file, exclusively locked; None when another holds it."""
    path = lock_dir() / f"{domain}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def reserve_domain_id() -> DomainReservation:
    """Reserve a free ROS_DOMAIN_ID in 1..100, derived from the pid (``$PEN_HAND_DOMAIN_ID`` if set).

    A domain is taken when its lock file can be locked exclusively and none
    of its discovery ports is in use (:func:`domain_in_use`); the lock is
    held until the reservation is released or this process ends.  A forced id
    is locked when it can be and used regardless (the user asked for it).

    Raises
    ------
    ValueError
        ``$PEN_HAND_DOMAIN_ID`` is outside 0..232 (or not an integer).
    RuntimeError
        Every domain in 1..100 is reserved or in use on this host.
    """
    forced = os.environ.get(FORCE_ENV)
    if forced:
        value = int(forced)
        if not 0 <= value <= 232:
            raise ValueError(f"{FORCE_ENV} = {forced!r}: allowed: 0..232")
        return DomainReservation(value, _try_lock(value))
    start = os.getpid() % 100
    for i in range(100):
        d = 1 + (start + i) % 100
        fd = _try_lock(d)
        if fd is None:
            continue
        if domain_in_use(d):
            os.close(fd)
            continue
        return DomainReservation(d, fd)
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 on this host")


#: reservations of :func:`pick_domain_id`, held for this process's life
_HELD: list[DomainReservation] = []


def pick_domain_id() -> int:
    """A free ROS_DOMAIN_ID in 1..100, derived from the pid (``$PEN_HAND_DOMAIN_ID`` if set).

    The id is reserved (:func:`reserve_domain_id`) for the rest of this
    process's life; a run that ends before its process should use
    :func:`reserve_domain_id` and release it.

    Returns
    -------
    int
        The forced id, or the first free one from ``1 + pid % 100`` on (wrapping).

    Raises
    ------
    ValueError
        ``$PEN_HAND_DOMAIN_ID`` is outside 0..232 (or not an integer).
    RuntimeError
        Every domain in 1..100 is in use on this host.
    """
    reservation = reserve_domain_id()
    _HELD.append(reservation)
    return reservation.domain


def graph_environment(domain: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of every process of a run on ``domain``.

    Parameters
    ----------
    domain : int
        The run's ROS_DOMAIN_ID.
    base : mapping, optional
        The environment to start from; default ``os.environ``.

    Returns
    -------
    dict
        ``base`` with ``ROS_DOMAIN_ID`` set, ``ROS_AUTOMATIC_DISCOVERY_RANGE``
        defaulted to ``LOCALHOST``, the deprecated ``ROS_LOCALHOST_ONLY``
        removed, ``PYTHONUNBUFFERED=1`` (log lines arrive as they happen) and
        one BLAS/OpenMP thread per process unless the caller set otherwise
        (:data:`SINGLE_THREADED`: five processes each starting a thread per
        core for 3-vectors only compete for the cores the loop needs).
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    for key, value in SINGLE_THREADED.items():
        env.setdefault(key, value)
    return env
