"""Run folders: one fresh folder per run, never overwritten (no rclpy).

Used by the in-process runner and the node-graph orchestrator alike.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from pen_hand.core.diskspace import write_error_line

__all__ = ["RunFolderError", "new_run_folder", "write_first_file", "CLAIM_FILE"]

#: the file whose exclusive creation (``O_EXCL``) makes a folder one run's: the run's ``config.yaml``,
#: written over later (two runs given the same ``--out`` at once: one gets it, the other is refused)
CLAIM_FILE = "config.yaml"
#: the longest folder name said in an error (a name longer than PATH_MAX is shortened in the message)
_SAID_MAX = 120


def _short(out: str | Path) -> str:
    text = str(out)
    return text if len(text) <= _SAID_MAX else f"{text[: _SAID_MAX // 2]}...({len(text)} characters)"


def _claim(path: Path, out: str | Path) -> None:
    """Make the folder this run's: create its :data:`CLAIM_FILE` exclusively, atomic where
    check-then-make is not (two runs started at once both saw the folder empty)."""
    try:
        fd = os.open(path / CLAIM_FILE, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        raise RunFolderError(
            f"run folder '{_short(out)}' was just taken by another run; a run folder is never shared"
        ) from None
    os.close(fd)


class RunFolderError(ValueError):
    """The requested run folder exists and is not empty, or cannot be created."""


def new_run_folder(out: str | Path | None, kind: str, root: str | Path = "runs") -> Path:
    """A fresh run folder.

    Parameters
    ----------
    out : path-like or None
        The folder to use; it may exist only as an empty folder.  None: a new
        ``<root>/<YYYYmmdd-HHMMSS>-<kind>[-n]``.
    kind : str
        What runs in it (``inprocess``, ``graph``), the suffix of a generated name.
    root : path-like
        Parent of generated folders.

    Raises
    ------
    RunFolderError
        ``out`` exists and is not an empty folder, another run took it at the same moment
        (its :data:`CLAIM_FILE` is created exclusively), or it cannot be made.
    """
    if out is not None:
        path = Path(out)
        try:
            if path.exists() and (not path.is_dir() or any(path.iterdir())):
                raise RunFolderError(
                    f"run folder '{_short(out)}' exists and is not an empty folder; a run folder is never overwritten"
                )
            path.parent.mkdir(parents=True, exist_ok=True)
            try:
                os.mkdir(path)
            except FileExistsError:
                pass  # an empty folder the user made: claimed below
            _claim(path, out)
        except OSError as exc:  # under /proc, a read-only mount, a regular file, a name too long: one line
            raise RunFolderError(
                f"run folder '{_short(out)}' cannot be created: {exc.strerror or exc}; allowed: a folder this "
                "user can create, or an empty one"
            ) from None
        return path
    stem = Path(root) / f"{time.strftime('%Y%m%d-%H%M%S')}-{kind}"
    path, n = stem, 1
    while True:
        try:
            path.mkdir(parents=True, exist_ok=False)
            return path
        except FileExistsError:
            path = stem.with_name(f"{stem.name}-{n}")
            n += 1
        except OSError as exc:
            raise RunFolderError(f"run folder '{path}' cannot be created: {exc.strerror or exc}") from None


def write_first_file(folder: Path, name: str, write) -> None:
    """Write the run's first file (``write(folder / name)``) before anything runs: a disk already full
    is then refused as bad input (a RunFolderError, one line with the free space), not found after
    the run."""
    try:
        write(folder / name)
    except OSError as exc:
        raise RunFolderError(f"run folder '{_short(folder)}': {write_error_line(folder / name, exc)}") from None
