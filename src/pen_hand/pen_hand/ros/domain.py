"""The ``ROS_DOMAIN_ID`` of a node-graph run, and the environment its processes get.

A run takes a domain no DDS participant on this host uses (so parallel runs
never cross-talk), derived from the orchestrator's pid; ``$PEN_HAND_DOMAIN_ID``
forces one.  Discovery is limited to the host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the environment already
says otherwise.  No rclpy.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping

__all__ = ["FORCE_ENV", "SINGLE_THREADED", "domain_in_use", "pick_domain_id", "graph_environment"]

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


def pick_domain_id() -> int:
    """A free ROS_DOMAIN_ID in 1..100, derived from the pid (``$PEN_HAND_DOMAIN_ID`` if set).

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
    forced = os.environ.get(FORCE_ENV)
    if forced:
        value = int(forced)
        if not 0 <= value <= 232:
            raise ValueError(f"{FORCE_ENV} = {forced!r}: allowed: 0..232")
        return value
    start = os.getpid() % 100
    for i in range(100):
        d = 1 + (start + i) % 100
        if not domain_in_use(d):
            return d
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 on this host")


#: one math-library thread per node process (the nodes do scalar work; extra BLAS threads only spin)
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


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
