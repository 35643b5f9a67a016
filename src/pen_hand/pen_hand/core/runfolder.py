"""Run folders: one fresh folder per run, never overwritten (no rclpy).

Used by the in-process runner and the node-graph orchestrator alike.
"""

from __future__ import annotations

import time
from pathlib import Path

__all__ = ["RunFolderError", "new_run_folder"]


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
        ``out`` exists and is not an empty folder.
    """
    if out is not None:
        path = Path(out)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise RunFolderError(
                f"run folder '{out}' exists and is not an empty folder; a run folder is never overwritten"
            )
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # under /proc, a read-only mount or a regular file: one line, before anything runs
            raise RunFolderError(f"run folder '{out}' cannot be created: {exc.strerror or exc}") from None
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
