"""JSON output of the experiments: NaN-free, numpy-free values and atomic file writes."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

__all__ = ["json_safe", "atomic_write"]


def json_safe(obj):
    """A copy of ``obj`` that :func:`json.dumps` writes as strict JSON.

    Parameters
    ----------
    obj : object
        Nested dicts, lists and tuples of numbers, strings, booleans and None,
        numpy scalars included.

    Returns
    -------
    object
        The same structure with tuples as lists, numpy scalars as Python
        ones and non-finite floats (NaN, ±inf) as None.
    """
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename.

    A reader (or a resumed run after a kill) sees the old file or the new
    one, never half of it.
    """
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)
