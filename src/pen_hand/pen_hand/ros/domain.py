"""The ``ROS_DOMAIN_ID`` of a node-graph run, and the environment its processes get.

Why this file is over 300 lines: the domain reservation and the Fast DDS loopback profile are one decision, where the graph talks.

A run takes a domain no DDS participant on this host uses (so parallel runs
never cross-talk), derived from the orchestrator's pid; ``$PEN_HAND_DOMAIN_ID``
forces one (refused when another run holds it).  The choice is atomic (:func:`reserve_domain_id`): a run holds an
exclusive ``flock`` on ``<runtime dir>/pen-hand/domains/<id>.lock`` for its
whole life, and a domain is taken only when its lock is free *and* its RTPS
ports are (the port check alone races: two runs started 0.36 s apart picked
the same id before either bound a port).  The kernel releases the lock when
the holder exits, even by SIGKILL, so a dead run never keeps a domain.

Where the graph talks (issue 11, :data:`NETWORKS`): by default
(``localhost``) every process of a run reads a Fast DDS XML profile the
orchestrator writes into the run folder (:func:`write_loopback_profile`:
UDPv4 on an interface allow-list of 127.0.0.1 plus shared memory, no builtin
transports, discovery by unicast to 127.0.0.1 only), so no socket is bound
beyond loopback and a peer elsewhere, even one naming this host in
``ROS_STATIC_PEERS``, is never heard; ``ROS_STATIC_PEERS`` and the other
settings that would open the graph are dropped (:data:`DROPPED_ON_LOOPBACK`).
``subnet`` is the deliberate opt-in: Fast DDS's defaults (or the user's own
profile), ``ROS_AUTOMATIC_DISCOVERY_RANGE`` as the environment says (else
``SUBNET``), ``ROS_STATIC_PEERS`` honoured.  No rclpy.
"""

from __future__ import annotations

import fcntl
import os
import socket
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

from pen_hand.core.threads import SINGLE_THREADED, single_threaded  # the one home of the one-BLAS-thread rule

__all__ = [
    "FORCE_ENV",
    "NETWORKS",
    "PROFILE_FILE",
    "PROFILES_ENV",
    "DROPPED_ON_LOOPBACK",
    "NETWORK_ENV",
    "LOOPBACK_PARTICIPANTS",
    "HEARTBEAT_PERIOD_S",
    "SINGLE_THREADED",
    "DomainError",
    "DomainReservation",
    "forced_domain_id",
    "lock_dir",
    "domain_in_use",
    "reserve_domain_id",
    "pick_domain_id",
    "graph_environment",
    "loopback_profile_xml",
    "write_loopback_profile",
    "dropped_settings",
    "RMW_ENV",
    "installed_rmws",
    "check_rmw",
]

#: environment variable that forces the domain id (0..232)
FORCE_ENV = "PEN_HAND_DOMAIN_ID"

#: where a run's graph may talk: ``localhost`` (the default: loopback and shared memory only) or ``subnet``
NETWORKS = ("localhost", "subnet")
#: the run folder's Fast DDS profile (``localhost``)
PROFILE_FILE = "fastdds_profile.xml"
#: the variables naming a default XML profile file: Fast DDS 2.x (Jazzy's 2.14) reads the first, 3.x the second
PROFILES_ENV = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
#: settings that would open a ``localhost`` graph beyond loopback: dropped from its environment
#: (static peers, a discovery server and the file Fast DDS watches for one, the deprecated localhost switch)
DROPPED_ON_LOOPBACK = (
    "ROS_STATIC_PEERS",
    "ROS_DISCOVERY_SERVER",
    "ROS_SUPER_CLIENT",
    "FASTDDS_ENVIRONMENT_FILE",
    "ROS_LOCALHOST_ONLY",
)
#: every variable :func:`graph_environment` may set or drop for the network (the orchestrator's own process too)
NETWORK_ENV = (
    *DROPPED_ON_LOOPBACK,
    *PROFILES_ENV,
    "SKIP_DEFAULT_XML_FILE",
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
)
#: a reliable writer's periodic heartbeat in a ``localhost`` graph [s] (Fast DDS's default: 3 s).  A sample
#: lost in transport (a full shared-memory port: a flood of strangers, a starved reader) is sent again only
#: once a heartbeat has told the reader of it, and a lockstep graph waits for each one: bursts into a
#: 4-message port were complete after up to 3.2 s with 3 s, after 0.16-0.36 s with 0.1 s, depending on
#: the machine's load (``pytest -s tests/integration/test_heartbeat_repair.py`` prints them)
HEARTBEAT_PERIOD_S = 0.1
#: participants on one host a loopback participant looks for (RTPS participant ids 0..n-1 on 127.0.0.1):
#: the run's five and room for the ros2 CLI, its daemon and test probes (Fast DDS's default is 4)
LOOPBACK_PARTICIPANTS = 32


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


class DomainError(ValueError):
    """The run's domain cannot be had: a bad or held ``$PEN_HAND_DOMAIN_ID``, or no folder for the locks
    (a ValueError: ``pen-hand`` says it in one line and exits 2, before any process starts)."""


def lock_dir() -> Path:
    """Where the domain locks live: ``$XDG_RUNTIME_DIR/pen-hand/domains`` (else the temp dir, per user).

    Raises
    ------
    DomainError
        The folder cannot be made or written (``XDG_RUNTIME_DIR=/proc``, a read-only temp dir).
    """
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime):
        d = Path(runtime) / "pen-hand" / "domains"
        where = f"XDG_RUNTIME_DIR={runtime}"
    else:
        d = Path(tempfile.gettempdir()) / f"pen-hand-{os.getuid()}" / "domains"
        where = "the temporary folder (TMPDIR)"
    try:
        d.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:
        raise DomainError(
            f"no folder for the domain locks: {d}: {exc.strerror or exc} (under {where}); allowed: "
            "XDG_RUNTIME_DIR (or, unset, TMPDIR) naming a folder this user can write"
        ) from None
    return d


class DomainReservation:
    """One ROS_DOMAIN_ID held by this process: an exclusive ``flock`` on its lock file until :meth:`release`
    (or the process's end)."""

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
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError as exc:
        raise DomainError(f"cannot open the domain lock {path}: {exc.strerror or exc}") from None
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
    is refused when another run holds it (the two would cross-talk).

    Raises
    ------
    DomainError
        ``$PEN_HAND_DOMAIN_ID`` is not an integer in 0..232, or another run holds it; no folder for the
        locks; every domain in 1..100 is reserved or in use on this host.
    """
    forced = os.environ.get(FORCE_ENV)
    if forced:
        value = forced_domain_id(forced)
        fd = _try_lock(value)
        if fd is None:
            raise DomainError(
                f"{FORCE_ENV}={value}: another pen-hand run holds that domain (its lock "
                f"{lock_dir() / f'{value}.lock'}); allowed: a domain no run holds, or unset {FORCE_ENV} "
                "to pick a free one"
            )
        return DomainReservation(value, fd)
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
    raise DomainError("no free ROS_DOMAIN_ID in 1..100 on this host (each is locked by a run or its ports are in use)")


def forced_domain_id(text: str) -> int:
    """``$PEN_HAND_DOMAIN_ID``'s value as a domain id, checked.

    Raises
    ------
    DomainError
        Not an integer in 0..232 (ROS 2's domains on Linux).
    """
    try:
        value = int(text.strip())
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise DomainError(f"{FORCE_ENV}={text!r}: allowed: an integer from 0 to 232 (a ROS_DOMAIN_ID), or unset")
    return value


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
    DomainError
        As :func:`reserve_domain_id`.
    """
    reservation = reserve_domain_id()
    _HELD.append(reservation)
    return reservation.domain


def loopback_profile_xml(participants: int = LOOPBACK_PARTICIPANTS, shm: bool = True) -> str:
    """The Fast DDS XML profile of a ``localhost`` graph (the default participant profile).

    UDPv4 with the interface allow-list ``127.0.0.1`` (every socket, input
    and output, is bound to loopback) and shared memory; no builtin
    transports (``useBuiltinTransports`` false); discovery by unicast only: the
    metatraffic unicast locator is 127.0.0.1 (which also leaves out the
    multicast locator) and the initial peers are 127.0.0.1's first
    ``participants`` RTPS participant ports, so a ros2 CLI started on this host
    with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and no profile is found
    whatever its participant id.  The processes run with
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``: rmw_fastrtps then leaves
    this profile alone (its ``LOCALHOST`` adds an any-address unicast locator,
    for which Fast DDS 2.14 opens output sockets on 0.0.0.0 and on every
    interface despite the allow-list, and appends ``ROS_STATIC_PEERS``).
    Every writer's heartbeat period is :data:`HEARTBEAT_PERIOD_S` (the default
    ``data_writer`` profile; rmw_fastrtps sets only the ROS QoS over it).

    Parameters
    ----------
    participants : int
        ``maxInitialPeersRange`` of the UDPv4 transport.
    shm : bool
        Shared memory too (False: loopback UDP only, the real-time recorder's: a shared-memory reader
        that falls behind holds its writers' buffers and slows them, a UDP one drops instead).

    Returns
    -------
    str
        The XML document.
    """
    lo = "127.0.0.1"
    locator = f"<locator><udpv4><address>{lo}</address></udpv4></locator>"
    shm_descriptor = (
        """
      <transport_descriptor>
        <transport_id>pen_hand_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>"""
        if shm
        else ""
    )
    shm_transport = "\n          <transport_id>pen_hand_shm</transport_id>" if shm else ""
    sec, nanosec = divmod(round(HEARTBEAT_PERIOD_S * 1e9), 1_000_000_000)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by pen-hand run for this run only (network: localhost; pen_hand.ros.domain.loopback_profile_xml) -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>pen_hand_loopback_udpv4</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{int(participants)}</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>{lo}</address>
        </interfaceWhiteList>
      </transport_descriptor>{shm_descriptor}
    </transport_descriptors>
    <participant profile_name="pen_hand_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            {locator}
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            {locator}
          </initialPeersList>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>pen_hand_loopback_udpv4</transport_id>{shm_transport}
        </userTransports>
      </rtps>
    </participant>
    <data_writer profile_name="pen_hand_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>{sec}</sec><nanosec>{nanosec}</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def write_loopback_profile(folder: Path, name: str = PROFILE_FILE, shm: bool = True) -> Path:
    """Write :func:`loopback_profile_xml` (``shm``: with shared memory) to ``folder/name``; returns its path."""
    path = Path(folder) / name
    path.write_text(loopback_profile_xml(shm=shm))
    return path


#: the variable that chooses ROS 2's middleware (rmw) implementation
RMW_ENV = "RMW_IMPLEMENTATION"
#: the implementations a ``localhost`` run can confine to loopback: its profile is Fast DDS XML
FAST_DDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def _library_dirs(environ: Mapping[str, str]) -> list[Path]:
    """Where rmw_implementation looks for ``lib<rmw>.so``: the ament prefixes' ``lib``, the library
    path, and this Python's prefix (the wheels' install)."""
    dirs = [Path(p) / "lib" for p in environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs += [Path(p) for p in environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / "lib")
    return dirs


def installed_rmws(environ: Mapping[str, str] | None = None) -> list[str]:
    """The rmw implementations whose library is installed where ROS 2 looks (``rmw_*_cpp``)."""
    env = os.environ if environ is None else environ
    found: set[str] = set()
    for d in _library_dirs(env):
        try:
            names = [p.name for p in d.glob("librmw_*_cpp.so")]
        except OSError:
            continue
        found.update(n[3:-3] for n in names if not n.endswith(("_shared_cpp.so",)) and "__" not in n)
    found.discard("rmw_dds_common")
    return sorted(found)


def check_rmw(network: str, environ: Mapping[str, str] | None = None) -> None:
    """Refuse an ``$RMW_IMPLEMENTATION`` the run cannot use, before anything starts.

    Raises
    ------
    DomainError
        Its library is not installed (rcl would end every node with a raw exit code 102), or it is not
        Fast DDS on a ``localhost`` run (the run's loopback confinement is a Fast DDS profile).
    """
    env = os.environ if environ is None else environ
    name = env.get(RMW_ENV, "").strip()
    if not name:
        return
    installed = installed_rmws(env)
    if name not in installed:
        raise DomainError(
            f"{RMW_ENV}={name!r}: not installed (no lib{name}.so where ROS 2 looks); allowed: "
            f"{', '.join(installed) or 'none found'}, or unset it"
        )
    if network == "localhost" and name not in FAST_DDS_RMWS:
        raise DomainError(
            f"{RMW_ENV}={name!r}: a localhost run keeps its traffic on loopback with a Fast DDS profile, "
            f"which {name} does not read; allowed: {', '.join(n for n in FAST_DDS_RMWS if n in installed)}, "
            "or --network subnet"
        )


def dropped_settings(network: str, base: Mapping[str, str] | None = None) -> list[str]:
    """The variables of ``base`` (default ``os.environ``) a ``network`` run ignores (to say so), in order."""
    env = os.environ if base is None else base
    if network != "localhost":
        return []
    names = [k for k in DROPPED_ON_LOOPBACK if k in env and k != "ROS_LOCALHOST_ONLY"]
    names += [k for k in PROFILES_ENV if k in env]
    return names


def graph_environment(
    domain: int,
    base: Mapping[str, str] | None = None,
    *,
    network: str = "localhost",
    profile: Path | None = None,
) -> dict[str, str]:
    """The environment of every process of a run on ``domain``.

    Parameters
    ----------
    domain : int
        The run's ROS_DOMAIN_ID.
    base : mapping, optional
        The environment to start from; default ``os.environ``.
    network : str
        ``localhost`` (default) or ``subnet`` (:data:`NETWORKS`).
    profile : Path, optional
        ``localhost``: the run's Fast DDS profile (:func:`write_loopback_profile`).
        Without one, only ROS's ``LOCALHOST`` range limits discovery (sockets
        are still bound beyond loopback).

    Returns
    -------
    dict
        ``base`` with ``ROS_DOMAIN_ID`` set; ``localhost``:
        :data:`DROPPED_ON_LOOPBACK` removed and, with a profile, the profile
        named in :data:`PROFILES_ENV`, ``SKIP_DEFAULT_XML_FILE=1`` (no
        ``DEFAULT_FASTRTPS_PROFILES.xml`` of the working directory) and
        ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (the profile decides;
        :func:`loopback_profile_xml`), without one ``LOCALHOST``; ``subnet``:
        ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaulted to ``SUBNET``, the deprecated
        ``ROS_LOCALHOST_ONLY`` removed, the rest as it is.  Always
        ``PYTHONUNBUFFERED=1`` (log lines arrive as they happen) and
        one BLAS/OpenMP thread per process unless the caller set otherwise
        (:data:`SINGLE_THREADED`: five processes each starting a thread per
        core for 3-vectors only compete for the cores the loop needs).

    Raises
    ------
    ValueError
        ``network`` is not one of :data:`NETWORKS`.
    """
    if network not in NETWORKS:
        raise ValueError(f"network {network!r}: allowed: {', '.join(NETWORKS)}")
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    if network == "localhost":
        for key in DROPPED_ON_LOOPBACK:
            env.pop(key, None)
        if profile is not None:
            for key in PROFILES_ENV:
                env[key] = str(profile)
            env["SKIP_DEFAULT_XML_FILE"] = "1"
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        else:
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
        env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    single_threaded(env)
    return env
