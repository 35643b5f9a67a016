"""What an animation is asked for, checked before anything is drawn (no numpy: ``pen-hand --help`` reads it).

:mod:`pen_hand.core.animation` draws; this module holds its limits and the one check of a request, so
that a command line is refused at once, naming the option, its value and what is allowed.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

from pen_hand.core.writable import check_writable_file

__all__ = ["FORMATS", "MAX_SPEED", "MAX_FPS", "MAX_FRAMES", "check_animation_request"]

#: file suffix -> what writes it
FORMATS = {".gif": "Pillow", ".mp4": "ffmpeg"}
MAX_SPEED = 100.0
MAX_FPS = 60
#: a guard against a request that would take hours (10 min of 20 fps video)
MAX_FRAMES = 12000


def check_animation_request(
    *,
    out: str | os.PathLike,
    speed: float,
    fps: int,
    start: float | None = None,
    end: float | None = None,
    out_option: str = "--out",
) -> Path:
    """The output path, once every option is allowed; a ``ValueError`` naming the option otherwise
    (the file's as ``out_option``).

    Arithmetic and the file system only (no matplotlib), so a command line is refused at once.
    """
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(
            f"{out_option} {str(out)!r}: unknown format {suffix or '(no suffix)'!r}; allowed: FILE.gif, FILE.mp4"
        )
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(
            f"{out_option} {str(out)!r}: an MP4 needs ffmpeg on the PATH, and there is none; "
            f"allowed here: {out_option} FILE.gif (Pillow), or install ffmpeg (apt-get install ffmpeg)"
        )
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0 < speed <= MAX_SPEED):
        raise ValueError(f"--speed {speed!r}: allowed: a number > 0 and <= {MAX_SPEED:g} (1 = real time)")
    if not (isinstance(fps, int) and 1 <= fps <= MAX_FPS):
        raise ValueError(f"--fps {fps!r}: allowed: an integer from 1 to {MAX_FPS}")
    for name, v in (("--start", start), ("--end", end)):
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} {v!r}: allowed: a number >= 0 [s of simulated time]")
    if start is not None and end is not None and end <= start:
        raise ValueError(f"--end {end!r}: allowed: a time after --start {start!r} [s]")
    check_writable_file(path, out_option, "run.gif")  # /proc, a read-only mount, a name beyond PATH_MAX
    return path
