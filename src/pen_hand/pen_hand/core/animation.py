"""An animation of a run: the pen, the fingertips, the fingers and the wrist over time (no rclpy).

Why this file is over 300 lines: :class:`_Drawing` (one frame of the scene, 165 lines) and the writer that feeds it belong together.

The scene of every frame comes from :func:`pen_common.core.scene.scene_of` (the
one home of the geometry); this module only draws it with matplotlib, with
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
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from pen_common.core.scene import Dimensions, Scene, scene_of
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

#: the drawing's colours (also the GIF palette's anchors)
COLORS = {
    "pen": "#1f4e9c",
    "pen_edge": "#0b2350",
    "tip": "#8c8c8c",
    "tip_edge": "#3c3c3c",
    "body": "#c8c8c8",
    "wrist": "#e3d3b0",
    "wrist_edge": "#8a7340",
    "stick": "#1a9641",
    "slip": "#f07c00",
    "lost": "#d7191c",
    "pen_lost": "#a0a0a0",
    "q": "#1f4e9c",
    "theta": "#8a7340",
    "ref": "#7f7f7f",
    "text": "#111111",
    "grid": "#eeeeee",
}


@dataclass(frozen=True)
class AnimationSeries:
    """What an animation draws: the scene at every sample, the reference and the loss."""

    scene: Scene
    q_r: np.ndarray | None = None  # the reference at every sample [rad], if the run had one
    t_lost: float | None = None
    lost_reason: str | None = None
    title: str = ""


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


def _view(scene: Scene) -> tuple[float, float, float, float]:
    """Axis limits [mm] holding the hand and the pen (a pen flying away is followed up to 0.1 m)."""
    d = scene.dims
    pts = [scene.bodies.reshape(-1, 2), np.clip(scene.pen.reshape(-1, 2), -0.1, 0.1)]
    allp = np.concatenate(pts) * 1e3
    pad = 4.0
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    half = max(hi[0] - lo[0], hi[1] - lo[1], 2e3 * (d.pen_length / 2 + d.tip_radius)) / 2
    cx, cy = (lo + hi) / 2
    return cx - half, cx + half, cy - half, cy + half


def _force_scale(scene: Scene, reach_mm: float) -> float:
    """mm of arrow per N: a force of the contacts' 75th percentile is drawn at least ``reach_mm`` long
    (a round number of N per 10 mm; the peaks of impacts are drawn longer, up to the cut of :class:`_Drawing`)."""
    f = np.linalg.norm(scene.contact_force, axis=-1)[scene.active]
    f = f[np.isfinite(f)]
    typical = float(np.percentile(f, 75)) if f.size else 0.0
    if typical <= 0:
        return 10.0
    per10 = typical * 10.0 / reach_mm  # N drawn as 10 mm
    exp = 10 ** math.floor(math.log10(per10))
    nice = max(m * exp for m in (1, 2, 5) if m * exp <= per10 * (1 + 1e-9))
    return 10.0 / nice


class _Drawing:
    """The figure and its artists; :meth:`show` moves them to one instant."""

    def __init__(self, series: AnimationSeries, dpi: int, size_px: int, window: tuple[float, float]):
        import matplotlib  # here: matplotlib only when drawing, and its backend chosen before pyplot

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle, FancyArrow, Polygon

        self._FancyArrow = FancyArrow
        s = self.series = series
        sc = s.scene
        d = sc.dims
        inch = size_px / dpi
        self.fig = fig = plt.figure(figsize=(inch, inch * 1.3), dpi=dpi)
        ax = self.ax = fig.add_axes((0.14, 0.29, 0.82, 0.64))
        x0, x1, y0, y1 = _view(sc)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]", fontsize=8, labelpad=1)
        ax.set_ylabel("y [mm]", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7, length=2)
        ax.grid(True, color=COLORS["grid"], lw=0.6)
        ax.set_axisbelow(True)
        self.fig.suptitle(s.title or "pen-hand", fontsize=9, y=0.985)
        mm = 1e3
        # the wrist sits on z0 behind the pen: drawn as an outline over it, with a tick along the hand's x2
        self.wrist = Circle((0, 0), d.wrist_radius * mm, fc="none", ec=COLORS["wrist_edge"], lw=1.3, zorder=4.6)
        ax.add_patch(self.wrist)
        (self.wrist_mark,) = ax.plot([], [], color=COLORS["wrist_edge"], lw=1.3, zorder=4.6)
        self.bodies = [
            ax.plot([], [], color=COLORS["body"], lw=1e3 * d.tip_radius * self._pt_per_mm(), zorder=2)[0]
            for _ in range(2)
        ]
        self.tips = [
            Circle((0, 0), d.tip_radius * mm, fc=COLORS["tip"], ec=COLORS["tip_edge"], lw=0.8, zorder=3)
            for _ in range(2)
        ]
        for c in self.tips:
            ax.add_patch(c)
        self.pen = Polygon(np.zeros((4, 2)), closed=True, fc=COLORS["pen"], ec=COLORS["pen_edge"], lw=0.6, zorder=4)
        ax.add_patch(self.pen)
        (self.pen_dot,) = ax.plot([], [], "o", ms=2.5, color="white", zorder=4.5)
        self.arrows: list[Any] = []
        self.scale = _force_scale(sc, reach_mm=0.1 * (x1 - x0))
        self.max_arrow = 0.35 * (x1 - x0)  # mm: an impact's peak is cut there
        self.stamp = ax.text(
            0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=8, family="monospace", zorder=6
        )
        self.lost = ax.text(
            0.5,
            0.06,
            "",
            transform=ax.transAxes,
            ha="center",
            fontsize=9,
            color=COLORS["lost"],
            weight="bold",
            zorder=6,
        )
        n_per10 = 10.0 / self.scale
        ax.text(
            0.98,
            0.98,
            f"force on the pen: 10 mm = {n_per10:g} N\n(cut at {self.max_arrow:.0f} mm)",
            transform=ax.transAxes,
            va="top",
            ha="right",
            fontsize=6.5,
            zorder=6,
        )
        ax.text(0.98, 0.89, "sticking", color=COLORS["stick"], transform=ax.transAxes, ha="right", va="top", fontsize=7)
        ax.text(0.98, 0.845, "sliding", color=COLORS["slip"], transform=ax.transAxes, ha="right", va="top", fontsize=7)
        # q(t), θ(t), q_r(t) below, with a cursor
        tax = self.tax = fig.add_axes((0.14, 0.06, 0.82, 0.15))
        t = sc.t
        tax.plot(t, sc.pen_angle, color=COLORS["q"], lw=0.9, label="q")
        tax.plot(t, sc.wrist_angle, color=COLORS["theta"], lw=0.9, label="θ")
        if s.q_r is not None:
            tax.plot(t, s.q_r, color=COLORS["ref"], lw=0.7, ls="--", label="q_r")
        tax.set_xlim(*window)
        lim = float(np.nanmax(np.abs(np.concatenate([sc.pen_angle, sc.wrist_angle])))) if len(t) else 1.0
        lim = min(max(lim * 1.1, 0.05), 4.0)
        tax.set_ylim(-lim, lim)
        tax.set_ylabel("rad", fontsize=7, labelpad=1)
        tax.set_xlabel("t [s]", fontsize=7, labelpad=1)
        tax.tick_params(labelsize=6, length=2)
        tax.legend(
            fontsize=6, loc="lower left", bbox_to_anchor=(0.0, 0.97), ncol=3, frameon=False, handlelength=1.5,
            borderaxespad=0.0,
        )  # fmt: skip
        self.cursor = tax.axvline(window[0], color=COLORS["text"], lw=0.7)
        # blitting: everything that does not move is drawn once, then each frame only the moving artists
        self.moving = [
            *self.bodies, *self.tips, self.pen, self.pen_dot, self.wrist, self.wrist_mark, self.stamp, self.lost,
        ]  # fmt: skip
        for a in (*self.moving, self.cursor):
            a.set_animated(True)
        canvas: Any = self.fig.canvas  # Agg (matplotlib.use above): it can copy and restore regions
        canvas.draw()
        self.background = canvas.copy_from_bbox(self.fig.bbox)

    def _pt_per_mm(self) -> float:
        """Points per data mm in the scene axes (line widths drawn to scale)."""
        self.fig.canvas.draw()
        bbox = self.ax.get_window_extent()
        x0, x1 = self.ax.get_xlim()
        return bbox.width / (x1 - x0) * 72.0 / self.fig.dpi

    def show(self, i: int, t: float) -> None:
        """Move every artist to sample ``i``; the stamp says time ``t``."""
        sc, mm = self.series.scene, 1e3
        e1 = np.array([sc.e2[i, 1], -sc.e2[i, 0]]) * sc.dims.wrist_radius * mm
        self.wrist_mark.set_data([0.0, 1.6 * e1[0]], [0.0, 1.6 * e1[1]])
        for k in range(2):
            seg = sc.bodies[i, k] * mm
            self.bodies[k].set_data(seg[:, 0], seg[:, 1])
            self.tips[k].center = tuple(sc.tips[i, k] * mm)
        self.pen.set_xy(sc.pen[i] * mm)
        self.pen_dot.set_data([sc.pen_centre[i, 0] * mm], [sc.pen_centre[i, 1] * mm])
        for a in self.arrows:
            a.remove()
        self.arrows = []
        for k in range(2):
            if not sc.active[i, k]:
                continue
            p = sc.contact_point[i, k] * mm
            f = sc.contact_force[i, k] * self.scale
            length = math.hypot(*f)
            if not math.isfinite(length) or length < 0.3:
                continue
            if length > self.max_arrow:
                f = f * (self.max_arrow / length)
            color = COLORS["stick"] if sc.sticking[i, k] else COLORS["slip"]
            arrow = self._FancyArrow(
                p[0] - f[0], p[1] - f[1], f[0], f[1], width=0.5, head_width=2.2, head_length=2.2,
                length_includes_head=True, color=color, zorder=5,
            )  # fmt: skip
            self.ax.add_patch(arrow)
            arrow.set_animated(True)
            self.arrows.append(arrow)
        self.stamp.set_text(f"t = {sc.t[i]:6.3f} s\nq = {sc.pen_angle[i]:+.3f} rad\nθ = {sc.wrist_angle[i]:+.3f} rad")
        s = self.series
        # lost from t_lost on; a run that stopped at the loss shows it on its last sample too
        if s.t_lost is not None and (t >= s.t_lost or i == len(sc) - 1):
            self.lost.set_text(f"pen LOST at t = {s.t_lost:.3f} s")
            self.pen.set_facecolor(COLORS["pen_lost"])
        self.cursor.set_xdata([t, t])

    def rgb(self) -> np.ndarray:
        """The frame as an (H, W, 3) uint8 array: the still background, then the moving artists over it."""
        canvas: Any = self.fig.canvas
        canvas.restore_region(self.background)
        for a in (*self.moving, *self.arrows):
            self.ax.draw_artist(a)
        self.tax.draw_artist(self.cursor)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        import matplotlib.pyplot as plt  # here: see __init__

        plt.close(self.fig)


def _palette_image(first: np.ndarray):
    """A Pillow palette (≤ 64 colours) made from the first frame and every colour of :data:`COLORS`
    blended with white (anti-aliased edges): frames that show a colour the first one lacks (a sliding
    contact, a lost pen) keep it."""
    from matplotlib.colors import to_rgb  # here: matplotlib and PIL only when an animation is written
    from PIL import Image

    swatch = []
    for c in COLORS.values():
        rgb = np.array(to_rgb(c)) * 255
        for a in (1.0, 0.75, 0.5, 0.25):
            swatch.append(a * rgb + (1 - a) * 255)
    strip = np.repeat(np.array(swatch, dtype=np.uint8)[None, :, :], 8, axis=0)
    strip = np.repeat(strip, max(1, first.shape[1] // len(swatch)), axis=1)[:, : first.shape[1]]
    if strip.shape[1] < first.shape[1]:
        strip = np.pad(strip, ((0, 0), (0, first.shape[1] - strip.shape[1]), (0, 0)), constant_values=255)
    # the swatch weighs as much as the frame in the palette's choice
    reps = max(1, first.shape[0] // strip.shape[0] // 2)
    img = Image.fromarray(np.concatenate([first, np.tile(strip, (reps, 1, 1))], axis=0))
    return img.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)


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
    drawing = _Drawing(series, dpi=100, size_px=size_px, window=(t0, max(float(times[-1]), t0 + 1e-3)))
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


def _write_gif(drawing: _Drawing, times, index, path: Path, fps: int, bar) -> None:
    from PIL import Image  # here: as in _palette

    frames = []
    palette = None
    for t, i in zip(times, index):
        drawing.show(int(i), float(t))
        rgb = drawing.rgb()
        if palette is None:
            palette = _palette_image(rgb)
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


def _write_mp4(drawing: _Drawing, times, index, path: Path, fps: int, bar) -> None:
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
