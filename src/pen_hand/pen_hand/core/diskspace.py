"""A failed write in one line: the path, the error and the free space left (issue 11, a full disk).

No ROS: the recorder's bag, ``summary.json`` and ``pen-hand bag repair`` all
say a full disk the same way::

    cannot write /tmp/x/bag/bag.mcap: [Errno 28] No space left on device; 0 B free on its file system
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

__all__ = ["FULL_DISK_ERRNOS", "free_bytes", "format_bytes", "write_error_line", "os_error_line"]

#: the errors of a write that found no room: a full file system, a full quota, a file-size limit
FULL_DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
#: the longest path a message repeats whole (a longer one is cut, its length said)
_SAID_MAX = 120


def free_bytes(path: str | Path) -> int | None:
    """Bytes an unprivileged process may still write on the file system of ``path``
    (its nearest existing parent), or None when that cannot be known."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        st = os.statvfs(p)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def format_bytes(n: int | None) -> str:
    """``n`` bytes in words (``0 B``, ``12.0 KiB``, ``3.4 MiB``); ``unknown`` for None."""
    if n is None:
        return "unknown"
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{n} B" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024
    return f"{n} B"  # not reached


def write_error_line(path: str | Path, exc: OSError, *, free_then: int | None = None, then: str = "") -> str:
    """``cannot write PATH: [Errno N] reason; FREE free on its file system``: one line.

    ``free_then``: the free bytes measured when the write failed, if something was
    freed since (said as ``FREE_THEN free on its file system (FREE_NOW <then>)``)."""
    reason = f"[Errno {exc.errno}] {exc.strerror}" if exc.errno is not None else str(exc)
    now = format_bytes(free_bytes(path))
    if free_then is None:
        return f"cannot write {path}: {reason}; {now} free on its file system"
    return f"cannot write {path}: {reason}; {format_bytes(free_then)} free on its file system ({now} {then})"


def _said(path: object) -> str:
    text = os.fsdecode(path) if isinstance(path, (str, bytes, os.PathLike)) else str(path)
    return text if len(text) <= _SAID_MAX else f"{text[: _SAID_MAX // 2]}... ({len(text)} characters)"


def os_error_line(exc: OSError) -> str:
    """An ``OSError`` that reached the command line, in one line: a full disk as :func:`write_error_line`
    says it (with the free space), anything else as ``PATH: reason`` (a path beyond PATH_MAX cut short)."""
    if exc.errno in FULL_DISK_ERRNOS and exc.filename is not None:
        return write_error_line(_said(exc.filename), exc)
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename is None:
        return reason
    extra = f" -> {_said(exc.filename2)}" if exc.filename2 is not None else ""
    return f"{_said(exc.filename)}{extra}: {reason}"
