"""The figures of a frequency sweep: frequency response, bifurcation diagram, phase portraits, resonance."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from pen_lab.core.experiments.claims import SQUARE_MIN, SUBHARMONIC_MIN
from pen_lab.core.experiments.figure_files import _plt, add_lost_strip, legend_outside, save_figure
from pen_lab.core.experiments.period import CATEGORIES
from pen_lab.core.experiments.resonance import peak

__all__ = ["plot_frequency_response", "plot_bifurcation", "plot_phase_portraits", "plot_q_theta", "plot_resonance"]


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
