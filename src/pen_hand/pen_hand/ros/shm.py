"""Fast DDS shared-memory files a run's dead node processes leave in ``/dev/shm`` (issue 11).

Fast DDS's shared-memory transport keeps, per participant, a segment
(``fastrtps_<16 hex>`` and its lock ``fastrtps_<16 hex>_el``) and a port per
listening locator (``fastrtps_port<N>``, its lock ``fastrtps_port<N>_el`` or
``_sl``, and its semaphore ``sem.fastrtps_port<N>_mutex``).  A participant
deleted cleanly removes its own; a SIGKILLed process leaves them (about 0.5 MB a
segment), and so does every node here, whose participant outlives its end
(docs/architecture.md, "Stops").  The lock file of each is ``flock``-ed by its owner for as long as
the owner lives, so the kernel frees the lock when the owner dies: that is
``fastdds shm clean``'s rule for a zombie, and it is the rule here, restricted
to the run's own files:

1. while the run is on, :func:`owned_by` notes, for each node process, the
   files whose lock it holds open (``/proc/<pid>/fd``): its own segment and
   ports, never the ones of other participants it merely maps;
2. once every node has ended, :func:`remove_dead` removes a noted file only
   if its lock file is still there and can be locked now (no live process
   holds it: a port number taken over by another participant meanwhile is
   locked by it and kept), holding that lock while it unlinks.

Files of other runs, of the ros2 CLI or of any live process are never
touched.  No rclpy.
"""

from __future__ import annotations

import fcntl
import os
import re
from collections.abc import Iterable
from pathlib import Path

__all__ = ["SHM_DIR", "owned_by", "files_of", "remove_dead"]

#: where Fast DDS keeps its shared-memory files on Linux
SHM_DIR = Path("/dev/shm")

#: a lock file Fast DDS holds open for a segment or a port it owns
_LOCK = re.compile(r"^(fastrtps_(?:[0-9a-z]{16}|port\d{1,5}))_(el|sl)$")


def owned_by(pid: int, shm_dir: Path = SHM_DIR) -> set[str]:
    """The Fast DDS segments and ports (base names) whose lock process ``pid`` holds open.

    Parameters
    ----------
    pid : int
        A live process (gone or unreadable: an empty set).
    shm_dir : Path
        The shared-memory directory.

    Returns
    -------
    set of str
        ``fastrtps_<hex>`` and ``fastrtps_port<N>`` names.
    """
    fd_dir = Path(f"/proc/{pid}/fd")
    bases: set[str] = set()
    try:
        fds = os.listdir(fd_dir)
    except OSError:
        return bases
    prefix = str(shm_dir).rstrip("/") + "/"
    for fd in fds:
        try:
            target = os.readlink(fd_dir / fd)
        except OSError:
            continue
        if not target.startswith(prefix) or target.endswith(" (deleted)"):
            continue
        m = _LOCK.match(target[len(prefix) :])
        if m:
            bases.add(m.group(1))
    return bases


def files_of(base: str) -> tuple[list[str], list[str]]:
    """The lock files and the other files of a segment or port ``base`` (names in the shared-memory directory)."""
    locks = [f"{base}_el", f"{base}_sl"]
    others = [base] + ([f"sem.{base}_mutex"] if base.startswith("fastrtps_port") else [])
    return locks, others


def _lock_free(path: Path) -> int | None:
    """A descriptor holding an exclusive lock on ``path``; None when it is missing or another process holds it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def remove_dead(bases: Iterable[str], shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the files of every segment or port in ``bases`` whose owner is gone.

    A base is removed only when one of its lock files exists and every one of
    them that exists can be locked exclusively now; the locks are held while
    its files are unlinked.  A base whose lock is held, or with no lock file
    left, is kept.

    Parameters
    ----------
    bases : iterable of str
        Names noted by :func:`owned_by` for the run's processes, all ended.
    shm_dir : Path
        The shared-memory directory.

    Returns
    -------
    list of str
        The file names removed.
    """
    removed: list[str] = []
    for base in sorted(set(bases)):
        if not _LOCK.match(f"{base}_el"):
            continue  # not a Fast DDS name: never touched
        locks, others = files_of(base)
        present = [shm_dir / name for name in locks if (shm_dir / name).exists()]
        if not present:
            continue
        held: list[int] = []
        try:
            for path in present:
                fd = _lock_free(path)
                if fd is None:
                    break
                held.append(fd)
            else:
                for name in others + [p.name for p in present]:
                    try:
                        os.unlink(shm_dir / name)
                        removed.append(name)
                    except FileNotFoundError:
                        pass
                    except OSError:
                        pass
        finally:
            for fd in held:
                os.close(fd)
    return removed
