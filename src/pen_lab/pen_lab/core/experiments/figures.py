"""The experiments' figures (matplotlib, Agg backend; PNG, plus SVG and/or PDF on request).

Each function takes already computed data and a path; none runs a simulation.
Figure numbers are the study's.  Every figure is written by :func:`save_figure`
(the PNG always, since report.md embeds it; ``formats`` adds SVG and PDF beside
it), keeps its legend outside the axes (:func:`legend_outside`) so that it never
covers data, and draws lost points in a strip of their own below the axes
(:func:`add_lost_strip`) instead of on the curves.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from pen_lab.core.experiments.claims import SQUARE_MIN, SUBHARMONIC_MIN
from pen_lab.core.experiments.period import CATEGORIES
from pen_lab.core.experiments.resonance import peak

__all__ = [
    "FIGURE_FORMATS",
    "parse_formats",
    "figure_paths",
    "save_figure",
    "legend_outside",
    "add_lost_strip",
    "plot_frequency_response",
    "plot_bifurcation",
    "plot_phase_portraits",
    "plot_q_theta",
    "plot_resonance",
    "plot_controller_action",
    "plot_estimator_accel",
    "plot_estimator_position",
    "ensure_dir",
]


def _plt():
    import matplotlib  # here: matplotlib only when drawing, and its backend chosen before pyplot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: the file formats a figure can be written in (``png`` is always written)
FIGURE_FORMATS = ("png", "svg", "pdf")
#: the PNG's resolution [dots per inch]
PNG_DPI = 110


def parse_formats(value: str | Iterable[str] | None) -> tuple[str, ...]:
    """Figure formats from ``"png,svg"``, ``["png", "pdf"]`` or None, PNG first, no repeats.

    The PNG is always included (report.md embeds it); case and a leading dot are ignored.

    Raises
    ------
    ValueError
        A format that is not one of :data:`FIGURE_FORMATS`, naming it and what is allowed.
    """
    items = [value] if isinstance(value, str) else list(value or ())
    out = ["png"]
    for item in items:
        if not isinstance(item, str):
            raise ValueError(f"figure format {item!r}: allowed: {', '.join(FIGURE_FORMATS)}")
        names = [n.strip().lower().lstrip(".") for n in item.split(",")]
        if not any(names):
            raise ValueError(f"figure format {item!r}: allowed: {', '.join(FIGURE_FORMATS)}, comma-separated")
        for name in names:
            if name not in FIGURE_FORMATS:
                raise ValueError(
                    f"figure format {name!r}: allowed: {', '.join(FIGURE_FORMATS)} (comma-separated, e.g. png,svg)"
                )
            if name not in out:
                out.append(name)
    return tuple(out)


def figure_paths(path, formats: str | Iterable[str] | None = ("png",)) -> list[Path]:
    """The files :func:`save_figure` writes for ``path``: one per format, PNG first.

    A ``.png``, ``.svg`` or ``.pdf`` suffix of ``path`` is replaced by each format's (and counts
    as asked for); any other name gets the format's suffix appended.
    """
    p = Path(path)
    suffix = p.suffix.lower().lstrip(".")
    fmts = parse_formats([*([suffix] if suffix in FIGURE_FORMATS else []), *parse_formats(formats)])
    stem = p.with_suffix("") if suffix in FIGURE_FORMATS else p
    return [stem.with_name(f"{stem.name}.{f}") for f in fmts]


def save_figure(fig, path, formats: str | Iterable[str] | None = ("png",)) -> list[Path]:
    """Write ``fig`` in each of ``formats`` (the PNG always) at :func:`figure_paths`, close it.

    The PNG at :data:`PNG_DPI`; SVG and PDF are vector, with TrueType (not Type 3) fonts in the
    PDF and no creation date in either, so that the same figure gives the same bytes.

    Returns
    -------
    list of Path
        The files written, PNG first.

    Raises
    ------
    ValueError
        An unknown format (before anything is written; the figure is closed all the same).
    """
    import matplotlib  # here: see _plt

    plt = _plt()
    try:
        paths = figure_paths(path, formats)
        with matplotlib.rc_context({"pdf.fonttype": 42, "svg.hashsalt": "pen-hand"}):
            for p in paths:
                meta = {"CreationDate": None} if p.suffix == ".pdf" else {"Date": None} if p.suffix == ".svg" else {}
                fig.savefig(p, dpi=PNG_DPI, metadata=meta)
    finally:
        plt.close(fig)
    return paths


def legend_outside(ax, handles=None, labels=None, fontsize: float = 7, **kwargs):
    """A legend to the right of ``ax``, outside it, so that it cannot cover data.

    ``fig.tight_layout()`` afterwards makes room for it.  ``handles``/``labels`` default to the
    axes' own; extra keyword arguments go to ``ax.legend``.  Returns the legend.
    """
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    kw = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": fontsize}
    kw.update(kwargs)
    return ax.legend(handles, labels, **kw)


def add_lost_strip(
    ax,
    x_lost: Sequence[float] | np.ndarray,
    label: str = "pen lost",
    height: float = 0.09,
    marker: str = "x",
    color: str = "k",
):
    """Draw the points where the pen was lost in a thin strip of their own below ``ax``.

    The strip shares ``ax``'s x axis and takes over its x label and tick labels, and its y
    label is ``label``; so a lost point never sits on a curve of ``ax``.  Call it after the
    x label is set, before ``fig.tight_layout()`` and before ``ax.twinx()`` (a twin made
    earlier would not follow ``ax`` when it shrinks).

    Parameters
    ----------
    ax : matplotlib Axes
        A subplot (made by ``plt.subplots`` or ``fig.add_subplot``).
    x_lost : sequence of float
        The x values (forcing frequencies) of the lost points; nothing is drawn if empty.
    height : float
        The strip's height as a fraction of the subplot's.

    Returns
    -------
    matplotlib Axes or None
        The strip, or None when ``x_lost`` is empty.
    """
    xs = np.asarray(x_lost, dtype=float).ravel()
    if xs.size == 0:
        return None
    fig = ax.figure
    gs = ax.get_subplotspec().subgridspec(2, 1, height_ratios=[1.0 - height, height], hspace=0.06)
    ax.set_subplotspec(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    strip.plot(xs, np.full(xs.size, 0.5), ls="none", marker=marker, color=color, ms=6, mew=1.4)
    strip.set_ylim(0.0, 1.0)
    strip.set_yticks([])
    strip.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)
    strip.grid(alpha=0.3, axis="x")
    strip.set_xlabel(ax.get_xlabel())
    ax.set_xlabel("")
    ax.tick_params(labelbottom=False)
    return strip


def plot_frequency_response(
    result, path, study_bands: bool = True, title: str | None = None, formats: Iterable[str] = ("png",)
) -> None:
    """Figure 6.3: q_max (blue) and θ_max (red) against ω; crosses in the "pen lost" strip below
    where the pen escaped; the study's bands and 19 rad/s labelled in the legend (outside the axes)."""
    plt = _plt()
    w = result.omegas
    q = result.column("q_max")
    th = result.column("theta_max")
    lost = result.lost
    fig, ax = plt.subplots(figsize=(9.5, 4.4))
    if study_bands:
        ax.axvspan(4, 25, color="tab:blue", alpha=0.06, lw=0, label="study: pen oscillates (4-25 rad/s)")
        ax.axvspan(25, 45, color="k", alpha=0.05, lw=0, label="study: pen escapes (> 25 rad/s)")
        ax.axvspan(45, 58, color="tab:red", alpha=0.06, lw=0, label="study: held again, θ > q\n(45-58 rad/s)")
        ax.axvline(19, color="tab:blue", ls=":", lw=1, label=r"study: $q_{max}$ peak near 19 rad/s")
    ax.plot(w, q, "-", color="tab:blue", marker=".", label=r"$q_{max}$ (pen)")
    ax.plot(w, th, "-", color="tab:red", marker=".", label=r"$\theta_{max}$ (wrist)")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    ax.set_ylabel("max |angle| over the run [rad]")
    add_lost_strip(ax, w[lost], label="pen lost")
    s = result.spec
    dur = f"{s.duration:g} s" if s.duration is not None else f"{s.settle:g} s + {s.periods} periods"
    ax.set_title(title or f"Frequency response (Fig 6.3): A = {s.amplitude:g} rad, {dur} per point")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    order = [len(labels) - 2, len(labels) - 1, *range(len(labels) - 2)]  # the curves first
    legend_outside(ax, [handles[i] for i in order], [labels[i] for i in order])
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_bifurcation(result, path, title: str | None = None, formats: Iterable[str] = ("png",)) -> None:
    """Bifurcation diagram, period doubling seen two ways.

    Top: the Poincaré samples of q (one per forcing period, after transients)
    against ω, coloured by the drift-tolerant period class
    (:func:`.period.classify_period` with ``drift``); a ring marks the points
    the plain return test classes otherwise.  Bottom: the spectral measure,
    the amplitude of q at ω/2 against ω (:func:`.period.subharmonic_ratio`),
    with its threshold labelled.  Lost points sit in a strip of their own.
    """
    plt = _plt()
    colours = {
        "period-1": "tab:blue",
        "period-2": "tab:orange",
        "higher": "tab:green",
        "aperiodic": "tab:purple",
        "lost": "k",
        "undetermined": "0.6",
    }
    fig, (ax, axs) = plt.subplots(2, 1, figsize=(8, 6.2), sharex=True, gridspec_kw={"height_ratios": [2.2, 1.0]})
    seen = set()
    lost, w_sub, r_sub, disagree = [], [], [], False
    for r in result.rows:
        plain = (r.get("period") or {}).get("category", "undetermined")
        cat = (r.get("period_drift") or r.get("period") or {}).get("category", "undetermined")
        w = r["omega"]
        if plain == "lost" or cat == "lost":
            lost.append(w)
            continue
        qs = np.asarray(r.get("poincare_q") or [], dtype=float)
        if qs.size:
            lab = f"{cat} (drift-tolerant)" if cat not in seen else None
            ax.plot(np.full(qs.size, w), qs, ".", ms=3, color=colours[cat], label=lab)
            seen.add(cat)
            if plain != cat:
                ax.plot(
                    [w],
                    [float(np.max(qs)) + 0.04],
                    "o",
                    ms=6,
                    mfc="none",
                    mec="0.3",
                    mew=0.8,
                    label=None if disagree else "plain return test differs",
                )
                disagree = True
        ratio = r.get("subharmonic_ratio")
        if ratio is not None and math.isfinite(float(ratio)):
            w_sub.append(w)
            r_sub.append(float(ratio))
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(
        range(len(labels)),
        key=lambda i: CATEGORIES.index(labels[i].split(" ")[0]) if labels[i].split(" ")[0] in CATEGORIES else 99,
    )
    legend_outside(ax, [handles[i] for i in order], [labels[i] for i in order])
    ax.set_ylabel(r"$q$ at $t_n = 2\pi n/\omega$ [rad]")
    ax.set_title(title or "Bifurcation diagram: stroboscopic Poincaré section of the pen angle", fontsize=10)
    ax.grid(alpha=0.3)
    axs.semilogy(w_sub, np.maximum(r_sub, 1e-3), "o-", ms=3, lw=0.8, color="tab:red", label="held runs")
    axs.axhline(
        SUBHARMONIC_MIN, color="0.4", ls="--", lw=1, label=f"{SUBHARMONIC_MIN:g}: as much motion at ω/2 as at ω"
    )
    axs.set_ylabel("amplitude of q\nat ω/2 : at ω")
    axs.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    axs.grid(alpha=0.3, which="both")
    legend_outside(axs)
    add_lost_strip(axs, lost)
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_phase_portraits(portraits, path, title: str, formats: Iterable[str] = ("png",)) -> None:
    """Figures 6.4/6.5: q against q̇, one curve per ω, each over 4π/ω after transients; the
    legend (outside the axes) gives each loop's squareness and the claim's threshold."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5))
    for p in portraits:
        lab = f"ω = {p['omega']:g} rad/s"
        if p.get("lost"):
            lab += " (pen lost)"
        elif p.get("squareness") is not None and np.isfinite(p["squareness"]):
            lab += f", squareness {p['squareness']:.2f}"
        ax.plot(p["q"], p["q_rate"], lw=1.2, label=lab)
    ax.set_xlabel(r"$q$ [rad]")
    ax.set_ylabel(r"$\dot q$ [rad/s]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(
        ax,
        fontsize=8,
        title=f"squareness: loop area / bounding box\n(ellipse 0.79, square 1; ≥ {SQUARE_MIN:g}\ncounts as square, claim f)",
        title_fontsize=7,
        alignment="left",
    )
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_q_theta(portrait, path, title: str, formats: Iterable[str] = ("png",)) -> None:
    """Figure 6.6: q against θ at one ω over 12π/ω (6 forcing cycles), with the labelled q = θ line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    ax.plot(portrait["theta"], portrait["q"], lw=1.0, color="tab:purple", label="simulated, 6 forcing cycles")
    lim = max(np.nanmax(np.abs(portrait["theta"])), np.nanmax(np.abs(portrait["q"]))) if len(portrait["q"]) else 1
    ax.plot([-lim, lim], [-lim, lim], "k:", lw=0.8, label=r"$q = \theta$ (no rolling)")
    ax.set_xlabel(r"$\theta$ (wrist) [rad]")
    ax.set_ylabel(r"$q$ (pen) [rad]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax, fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_resonance(result, omega_r, band, path, formats: Iterable[str] = ("png",)) -> None:
    """eq 6.6 from the simulated mean penetration, beside the simulated q_max peak; the band,
    the peak and ω_r = ω labelled in the legend (outside the axes), lost points in a strip below."""
    plt = _plt()
    w = result.omegas
    q = result.column("q_max")
    held = ~result.lost
    fig, ax1 = plt.subplots(figsize=(10, 4.4))
    ax1.plot(w, q, "-", color="tab:blue", marker=".", label=r"$q_{max}$ (simulated)")
    wp, qp = peak(w, q, held)
    if math.isfinite(wp):
        ax1.axvline(wp, color="tab:blue", ls="--", lw=1, label=f"simulated peak (held): {wp:g} rad/s")
    ax1.axvspan(*band, color="tab:green", alpha=0.12, label=f"study eq 6.6 band {band[0]:.1f}-{band[1]:.1f} rad/s")
    ax1.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    ax1.set_ylabel(r"$q_{max}$ [rad]")
    add_lost_strip(ax1, w[~held], label="pen lost")
    ax2 = ax1.twinx()
    ax2.plot(w, omega_r, "s", color="tab:green", ms=3, label=r"eq 6.6 $\omega_r(\bar\delta(\omega))$")
    ax2.plot(w, w, "k:", lw=0.8, label=r"$\omega_r = \omega$")
    ax2.set_ylabel(r"$\omega_r$ of eq 6.6 [rad/s]")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    # outside the right-hand axis and its label
    legend_outside(ax2, h1 + h2, l1 + l2, bbox_to_anchor=(1.1, 1.0))
    ax1.grid(alpha=0.3)
    ax1.set_title("Resonance: eq 6.6 at the simulated mean penetration vs the simulated peak")
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_controller_action(
    t, torque, force_upper, force_lower, path, title: str, formats: Iterable[str] = ("png",)
) -> None:
    """Figure 5.1: wrist torque T and finger forces F, F' against t (legends outside the axes)."""
    plt = _plt()
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(9, 5))
    ax[0].plot(t, torque, color="tab:purple", lw=0.9, label="T (wrist, eq 5.10)")
    ax[0].set_ylabel("T [N m]\n(+ anticlockwise)")
    ax[1].plot(t, force_upper, lw=0.9, label="F (upper)")
    ax[1].plot(t, force_lower, lw=0.9, label="F' (lower)")
    ax[1].set_ylabel("finger force [N]\n(+ opens)")
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        legend_outside(a, fontsize=8)
    ax[0].set_title(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, formats)


def _events(ax, t_contact, label=True):
    """Vertical lines at contact events: a time, or a list of (time, name)."""
    if t_contact is None:
        return
    evs = t_contact if isinstance(t_contact, (list, tuple)) else [(t_contact, "first contact")]
    for (tv, name), ls in zip(evs, ("-", "--", ":")):
        if tv is not None:
            ax.axvline(tv, color="k", lw=1, ls=ls, label=f"{name} {tv * 1e3:.0f} ms" if label else None)


def plot_estimator_accel(
    t, accel_true, t_est, accel_est, t_contact, path, t_midpoint=None, formats: Iterable[str] = ("png",)
) -> None:
    """Figure 4.3: estimated (eq 4.3) against true pen angular acceleration, in both readings.

    The study reads eq 4.3 as q̈ at t_k (``t_est``: drawn held until the next sample); the
    midpoint reading as q̈ at t_k - T_s/2 (``t_midpoint``, optional: the same values drawn
    there, as dots), the instant the backward difference is centred on.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.5, 3.8))
    ax.plot(t, accel_true, lw=0.8, color="k", alpha=0.7, label=r"true $\ddot q$")
    ax.plot(
        t_est,
        accel_est,
        lw=1.0,
        color="tab:red",
        drawstyle="steps-post",
        label=r"$\ddot{\hat q}$ (eq 4.3) at $t_k$" + "\n(the study's reading)",
    )
    if t_midpoint is not None:
        ax.plot(
            t_midpoint,
            accel_est,
            ".-",
            ms=3,
            lw=0.7,
            color="tab:green",
            label=r"the same at $t_k - T_s/2$" + "\n(midpoint reading)",
        )
    _events(ax, t_contact)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"pen angular acceleration [rad/s$^2$]")
    ax.set_title("Estimator validation (Fig 4.3): drop exercise, hand locked", fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax, fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, formats)


def plot_estimator_position(
    t, x, y, t_est, x_est, y_est, t_contact, path, midpoint=None, formats: Iterable[str] = ("png",)
) -> None:
    """Figure 4.4: estimated (eqs 4.4-4.18) against true pen position (left) and the error
    |p̂ - p| (right), in the study's reading and, given ``midpoint`` = (x̂, ŷ) at ``t_est``,
    in the midpoint reading with the offset held (``pen_estimator.acceleration_instant``)."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.8))
    readings = [("study's reading", "--", "tab:red", x_est, y_est)]
    if midpoint is not None:
        readings.append(("midpoint reading", ":", "tab:green", *midpoint))
    ax[0].plot(t, np.asarray(x) * 1e3, lw=0.9, color="tab:blue", label="x true")
    ax[0].plot(t, np.asarray(y) * 1e3, lw=0.9, color="tab:orange", label="y true")
    xi = np.interp(t_est, t, x)
    yi = np.interp(t_est, t, y)
    for name, ls, color, xe, ye in readings:
        xe, ye = np.asarray(xe), np.asarray(ye)
        ax[0].plot(t_est, xe * 1e3, ls, lw=1.1, color="tab:blue", label=rf"$\hat x$, {name}")
        ax[0].plot(t_est, ye * 1e3, ls, lw=1.1, color="tab:orange", label=rf"$\hat y$, {name}")
        ax[1].plot(t_est, np.hypot(xe - xi, ye - yi) * 1e3, lw=1.0, color=color, label=name)
    ax[0].set_ylabel("pen centre [mm]")
    ax[1].set_ylabel(r"position error $|\hat p - p|$ [mm]")
    for a in ax:
        _events(a, t_contact, label=a is ax[1])
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
        legend_outside(a, fontsize=7)
    fig.suptitle("Estimator validation (Fig 4.4): drop exercise, hand locked", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, formats)


def ensure_dir(path) -> Path:
    """``path`` as a Path, created with its parents if missing."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
