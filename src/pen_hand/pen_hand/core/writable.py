"""Whether a file or a folder can be written where the user asked, checked before any work (no numpy).

``os.access`` is not the test: root passes every access check, and ``/proc``,
``/sys`` or a read-only mount refuse a new file all the same.  The one sure
test is to create one: :func:`check_writable_file` and
:func:`check_writable_folder` make (and remove) a hidden empty file there and
raise a ``ValueError`` (``pen-hand`` prints it in one line, exit 2) naming the
option, the path and the reason.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["PATH_MAX", "said", "check_writable_file", "check_writable_folder"]

#: the longest path the kernel takes (Linux PATH_MAX, bytes with the terminating NUL)
PATH_MAX = os.pathconf("/", "PC_PATH_MAX") if hasattr(os, "pathconf") else 4096
#: the longest path an error message repeats whole (a longer one is cut, its length said)
_SAID_MAX = 120


def said(path: str | os.PathLike) -> str:
    """``path`` as an error message shows it: quoted, cut in the middle when longer than 120 characters."""
    text = str(path)
    if len(text) <= _SAID_MAX:
        return repr(text)
    return repr(f"{text[: _SAID_MAX // 2]}...") + f" ({len(text)} characters)"


def _too_long(path: Path, option: str) -> None:
    if len(os.fsencode(path.absolute())) >= PATH_MAX:
        raise ValueError(f"{option} {said(path)}: longer than the system's limit of {PATH_MAX - 1} bytes (PATH_MAX)")


def _probe(folder: Path, option: str, path: str | os.PathLike) -> None:
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".pen-hand-write-test-"):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {said(path)}: cannot write in '{folder}': {exc.strerror or exc}") from None


def check_writable_file(path: str | os.PathLike, option: str, example: str) -> Path:
    """The file ``path`` once a file can be written there (its folder must exist); else a ValueError
    naming ``option`` (``example``: a file name that would do, for the message)."""
    target = Path(path)
    _too_long(target, option)
    parent = target.parent if str(target.parent) else Path(".")
    try:
        if target.is_dir():
            raise ValueError(f"{option} {said(path)} is a directory; allowed: a file name such as {example}")
        if not parent.is_dir():
            raise ValueError(f"{option} {said(path)}: folder '{parent}' does not exist (or is not a folder)")
        if target.exists() and not os.access(target, os.W_OK):
            raise ValueError(f"{option} {said(path)}: the file cannot be overwritten (permission denied)")
    except OSError as exc:  # a name component too long, a loop of links
        raise ValueError(f"{option} {said(path)}: {exc.strerror or exc}") from None
    _probe(parent, option, path)
    return target


def check_writable_folder(path: str | os.PathLike, option: str) -> Path:
    """The folder ``path`` once files can be written in it (made when missing, with its parents);
    else a ValueError naming ``option``."""
    target = Path(path)
    _too_long(target, option)
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{option} {said(path)}: cannot be made: {exc.strerror or exc}") from None
    _probe(target, option, path)
    return target
