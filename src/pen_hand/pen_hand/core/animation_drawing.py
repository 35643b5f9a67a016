"""One frame of an animation drawn with matplotlib: the scene, the forces, the traces below it (no rclpy).

:class:`FrameDrawing` draws the scene of :func:`pen_common.core.scene.scene_of`
at one sample, the contacts' forces as arrows (green: sticking, orange:
sliding), the time, q and θ, and q(t), θ(t) and the reference with a cursor;
:func:`palette_image` fixes the GIF's palette.  :mod:`.animation` picks the
frames and writes the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pen_common.core.scene import Scene

if TYPE_CHECKING:
    pass

__all__ = ["COLORS", "AnimationSeries", "FrameDrawing", "palette_image"]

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
    (a round number of N per 10 mm; the peaks of impacts are drawn longer, up to the cut of :class:`FrameDrawing`)."""
    f = np.linalg.norm(scene.contact_force, axis=-1)[scene.active]
    f = f[np.isfinite(f)]
    typical = float(np.percentile(f, 75)) if f.size else 0.0
    if typical <= 0:
        return 10.0
    per10 = typical * 10.0 / reach_mm  # N drawn as 10 mm
    exp = 10 ** math.floor(math.log10(per10))
    nice = max(m * exp for m in (1, 2, 5) if m * exp <= per10 * (1 + 1e-9))
    return 10.0 / nice


class FrameDrawing:
    """The figure and its artists; :meth:`show` moves them to one instant."""

    def __init__(self, series: AnimationSeries, dpi: int, size_px: int, window: tuple[float, float]):
        import matplotlib  # lazy: matplotlib only when drawing, and its backend chosen before pyplot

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
        import matplotlib.pyplot as plt  # lazy: see __init__

        plt.close(self.fig)


def palette_image(first: np.ndarray):
    """A Pillow palette (≤ 64 colours) made from the first frame and every colour of :data:`COLORS`
    blended with white (anti-aliased edges): frames that show a colour the first one lacks (a sliding
    contact, a lost pen) keep it."""
    from matplotlib.colors import to_rgb  # lazy: matplotlib and PIL only when an animation is written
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
