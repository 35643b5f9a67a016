"""An animation of a run: the pen, the fingertips, the fingers and the wrist over time (no rclpy).

The scene of every frame comes from :func:`pen_common.core.scene.scene_of` (the
one home of the geometry); :mod:`.animation_drawing` only draws it with matplotlib, with
each contact's force on the pen as an arrow pointing at the contact from the
finger's side (green: sticking, orange: sliding; as the viewer's markers draw
it, :mod:`pen_common.core.viewer`), the pen greyed out once lost,
the time stamp, q and θ, and below it q(t), θ(t) and the reference with a
cursor at the frame's time.  GIF is written with Pillow (a matplotlib
dependency, pinned in requirements.txt), MP4 with ffmpeg when it is on the
PATH.

A frame shows the latest sample at or before its time (no interpolation: every
drawn state is one the run had).  Frame times are ``start + i · speed / fps``
for ``i = 0 … n-1``, ``n = ⌊(end - start) · fps / speed⌋ + 1``
(:func:`frame_times`), and one more at the loss of the pen when it falls
after the last of them and within the window (so the loss is always shown).

Used by ``pen-hand animate`` (a run folder) and ``pen-hand drop --animate``.
"""

from __future__ import annotations

import math
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from pen_common.core.scene import Dimensions, scene_of
from pen_hand.core.animation_drawing import COLORS, AnimationSeries, FrameDrawing, palette_image
from pen_hand.core.animation_request import FORMATS, MAX_FPS, MAX_FRAMES, MAX_SPEED, check_animation_request
from pen_sim_node.core.layout import REC

if TYPE_CHECKING:
    from pen_hand.core.trajectory import Trajectory

__all__ = [
    "FORMATS",
    "MAX_SPEED",
    "MAX_FPS",
    "MAX_FRAMES",
    "COLORS",
    "AnimationSeries",
    "Animation",
    "check_animation_request",
    "frame_times",
    "series_of_trajectory",
    "series_of_rows",
    "write_animation",
]


@dataclass(frozen=True)
class Animation:
    """What :func:`write_animation` wrote."""

    path: Path
    frames: int
    fps: int
    speed: float
    start: float
    end: float
    bytes: int


def frame_times(t0: float, t1: float, *, speed: float, fps: int) -> np.ndarray:
    """The simulated time of every frame from ``t0`` to ``t1`` (both [s]): ``speed`` s of run per s of video."""
    step = speed / fps
    n = int(math.floor((t1 - t0) / step + 1e-9)) + 1 if t1 >= t0 else 0
    return t0 + step * np.arange(n)


def series_of_trajectory(traj: Trajectory, dims: Dimensions, *, title: str = "") -> AnimationSeries:
    """The series of a run's trajectory: its fine rows when it has them (an in-process run's plant
    rows, 1 kHz by default), else its samples (100 Hz; a graph run's trajectory)."""
    fine = traj.fine
    if len(fine.get("t", ())) > 1:
        scene = scene_of(fine["t"], fine, dims)
    else:
        scene = scene_of(traj.t, traj.truth, dims)
    q_r = None
    ref = traj.reference.get("q_r")
    if ref is not None and len(ref) == len(traj.t) and len(traj.t):
        q_r = np.interp(scene.t, traj.t, ref)
    return AnimationSeries(scene=scene, q_r=q_r, t_lost=traj.t_lost, lost_reason=traj.lost_reason, title=title)


def series_of_rows(rows: np.ndarray, dims: Dimensions, *, title: str = "", lost_reason: str | None = None):
    """The series of the plant's recorded rows (:data:`pen_sim_node.core.layout.REC_COLUMNS`), e.g. a drop's;
    a lost pen (``lost_reason``) is lost at the last row (the exercise stops there)."""
    cols = {name: rows[:, j] for name, j in REC.items()}
    t_lost = float(cols["t"][-1]) if lost_reason and len(rows) else None
    return AnimationSeries(scene=scene_of(cols["t"], cols, dims), t_lost=t_lost, lost_reason=lost_reason, title=title)


def write_animation(
    series: AnimationSeries,
    *,
    out: str | os.PathLike,
    speed: float = 1.0,
    fps: int = 20,
    start: float | None = None,
    end: float | None = None,
    size_px: int = 360,
    progress: bool = True,
) -> Animation:
    """Draw ``series`` frame by frame into ``out`` (``.gif`` with Pillow, ``.mp4`` with ffmpeg).

    Parameters
    ----------
    series : AnimationSeries
        :func:`series_of_trajectory` or :func:`series_of_rows`.
    out : path
        The file to write (its suffix chooses the format).
    speed : float
        Simulated seconds per second of video (1: real time; 0.2: five times slower).
    fps : int
        Frames per second of video.
    start, end : float, optional
        Simulated time window [s] (default: the whole series).
    size_px : int
        Width of the picture [px] (its height is 1.3 times that).
    progress : bool
        Show a tqdm progress bar of the frames.

    Raises
    ------
    ValueError
        An option not allowed (:func:`check_animation_request`), or a window outside the run.
    """
    path = check_animation_request(out=out, speed=speed, fps=fps, start=start, end=end)
    sc = series.scene
    if len(sc) == 0:
        raise ValueError("the run has no samples to draw")
    t_first, t_last = float(sc.t[0]), float(sc.t[-1])
    t0 = t_first if start is None else float(start)
    t1 = t_last if end is None else min(float(end), t_last)
    if t0 > t_last:
        raise ValueError(f"--start {start!r}: allowed: a time within the run, {t_first:g} .. {t_last:g} s")
    times = frame_times(t0, t1, speed=speed, fps=fps)
    if not len(times):
        raise ValueError(f"--end {end!r}: allowed: a time within the run, {t_first:g} .. {t_last:g} s")
    lost = series.t_lost
    if lost is not None and len(times) and times[-1] < lost <= t1:
        times = np.append(times, lost)  # the loss falls between the last frame and the end: show it
    if len(times) > MAX_FRAMES:
        raise ValueError(
            f"--speed {speed!r} at --fps {fps}: {len(times)} frames; allowed: at most {MAX_FRAMES} "
            "(raise --speed, lower --fps or narrow --start/--end)"
        )
    index = np.clip(np.searchsorted(sc.t, times + 1e-12, side="right") - 1, 0, len(sc) - 1)
    drawing = FrameDrawing(series, dpi=100, size_px=size_px, window=(t0, max(float(times[-1]), t0 + 1e-3)))
    bar = None
    if progress:
        bar = tqdm(total=len(times), unit="frame", desc=f"pen-hand animate {path.name}", leave=False)
    try:
        if path.suffix.lower() == ".gif":
            _write_gif(drawing, times, index, path, fps, bar)
        else:
            _write_mp4(drawing, times, index, path, fps, bar)
    finally:
        if bar is not None:
            bar.close()
        drawing.close()
    return Animation(
        path=path,
        frames=len(times),
        fps=fps,
        speed=speed,
        start=t0,
        end=float(times[-1]),
        bytes=path.stat().st_size,
    )


def _write_gif(drawing: FrameDrawing, times, index, path: Path, fps: int, bar) -> None:
    from PIL import Image  # lazy: as in animation_drawing.palette_image

    frames = []
    palette = None
    for t, i in zip(times, index):
        drawing.show(int(i), float(t))
        rgb = drawing.rgb()
        if palette is None:
            palette = palette_image(rgb)
        frames.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
        if bar is not None:
            bar.update(1)
    tmp = path.with_name(f".{path.name}.part")
    # duration per frame in ms; GIF stores hundredths of a second
    frames[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
        optimize=False,
        disposal=1,
    )
    os.replace(tmp, path)


def _write_mp4(drawing: FrameDrawing, times, index, path: Path, fps: int, bar) -> None:
    """H.264 in an MP4 by ffmpeg, fed raw RGB frames on its standard input."""
    tmp = path.with_name(f".{path.stem}.part.mp4")
    first = True
    proc = None
    try:
        for t, i in zip(times, index):
            drawing.show(int(i), float(t))
            rgb = drawing.rgb()
            if first:
                h, w = rgb.shape[:2]
                cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"]
                cmd += ["-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-an", "-vcodec", "libx264"]
                cmd += ["-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", str(tmp)]
                proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
                first = False
            assert proc is not None and proc.stdin is not None
            proc.stdin.write(rgb.tobytes())
            if bar is not None:
                bar.update(1)
    finally:
        if proc is not None and proc.stdin is not None:
            proc.stdin.close()
    err = proc.stderr.read().decode(errors="replace").strip() if proc is not None and proc.stderr else ""
    if proc is None or proc.wait() != 0:
        raise RuntimeError(f"ffmpeg could not write {path}: {err or 'no frames'}")
    os.replace(tmp, path)
