"""The experiments' figures (matplotlib, Agg backend, PNG).

Each function takes already computed data and a path; none runs a simulation.
Figure numbers are the study's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = [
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_frequency_response(result, path, study_bands: bool = True, title: str | None = None) -> None:
    """Figure 6.3: q_max (blue) and θ_max (red) against ω; black crosses where the pen escaped."""
    plt = _plt()
    w = result.omegas
    q = result.column("q_max")
    th = result.column("theta_max")
    lost = result.lost
    fig, ax = plt.subplots(figsize=(8, 4.2))
    if study_bands:
        ax.axvspan(4, 25, color="tab:blue", alpha=0.06, lw=0, label="study: pen oscillates (4-25)")
        ax.axvspan(25, 45, color="k", alpha=0.05, lw=0, label="study: pen escapes (>25)")
        ax.axvspan(45, 58, color="tab:red", alpha=0.06, lw=0, label="study: held again, θ>q (45-58)")
        ax.axvline(19, color="tab:blue", ls=":", lw=1)
    ax.plot(w, q, "-", color="tab:blue", marker=".", label=r"$q_{max}$ (pen)")
    ax.plot(w, th, "-", color="tab:red", marker=".", label=r"$\theta_{max}$ (wrist)")
    if lost.any():
        ax.plot(w[lost], np.full(lost.sum(), 0.0), "kx", ms=7, mew=1.6, label="pen escaped")
    ax.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    ax.set_ylabel("max |angle| over the run [rad]")
    s = result.spec
    dur = f"{s.duration:g} s" if s.duration is not None else f"{s.settle:g} s + {s.periods} periods"
    ax.set_title(title or f"Frequency response (Fig 6.3): A = {s.amplitude:g} rad, {dur} per point")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_bifurcation(result, path, title: str | None = None) -> None:
    """Bifurcation diagram: the Poincaré samples of q (one per forcing period, after
    transients) against ω, coloured by the period class; lost points as crosses."""
    from pen_hand.core.experiments.period import CATEGORIES

    plt = _plt()
    colours = {
        "period-1": "tab:blue",
        "period-2": "tab:orange",
        "higher": "tab:green",
        "aperiodic": "tab:purple",
        "lost": "k",
        "undetermined": "0.6",
    }
    fig, ax = plt.subplots(figsize=(8, 4.2))
    seen = set()
    for r in result.rows:
        cat = (r.get("period") or {}).get("category", "undetermined")
        w = r["omega"]
        if cat == "lost":
            ax.plot([w], [0.0], "kx", ms=6, label="lost" if "lost" not in seen else None)
            seen.add("lost")
            continue
        qs = np.asarray(r.get("poincare_q") or [], dtype=float)
        if qs.size == 0:
            continue
        ax.plot(np.full(qs.size, w), qs, ".", ms=3, color=colours[cat], label=cat if cat not in seen else None)
        seen.add(cat)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: CATEGORIES.index(labels[i]) if labels[i] in CATEGORIES else 99)
    ax.legend([handles[i] for i in order], [labels[i] for i in order], fontsize=7, loc="best")
    ax.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    ax.set_ylabel(r"$q$ at $t_n = 2\pi n/\omega$ [rad]")
    ax.set_title(title or "Bifurcation diagram: stroboscopic Poincaré section of the pen angle")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_phase_portraits(portraits, path, title: str) -> None:
    """Figures 6.4/6.5: q against q̇, one curve per ω, each over 4π/ω after transients."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 5))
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
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_q_theta(portrait, path, title: str) -> None:
    """Figure 6.6: q against θ at one ω over 12π/ω (6 forcing cycles)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(portrait["theta"], portrait["q"], lw=1.0, color="tab:purple")
    lim = max(np.nanmax(np.abs(portrait["theta"])), np.nanmax(np.abs(portrait["q"]))) if len(portrait["q"]) else 1
    ax.plot([-lim, lim], [-lim, lim], "k:", lw=0.8, label=r"$q = \theta$ (no rolling)")
    ax.set_xlabel(r"$\theta$ (wrist) [rad]")
    ax.set_ylabel(r"$q$ (pen) [rad]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_resonance(result, omega_r, band, path) -> None:
    """eq 6.6 from the simulated mean penetration, beside the simulated q_max peak."""
    from pen_hand.core.experiments.resonance import peak

    plt = _plt()
    w = result.omegas
    q = result.column("q_max")
    held = ~result.lost
    fig, ax1 = plt.subplots(figsize=(8, 4.2))
    ax1.plot(w, q, "-", color="tab:blue", marker=".", label=r"$q_{max}$ (simulated)")
    wp, qp = peak(w, q, held)
    if math.isfinite(wp):
        ax1.axvline(wp, color="tab:blue", ls="--", lw=1, label=f"simulated peak (held): {wp:g} rad/s")
    ax1.axvspan(*band, color="tab:green", alpha=0.12, label=f"study eq 6.6 band {band[0]:.1f}-{band[1]:.1f} rad/s")
    ax1.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
    ax1.set_ylabel(r"$q_{max}$ [rad]")
    ax2 = ax1.twinx()
    ax2.plot(w, omega_r, "s", color="tab:green", ms=3, label=r"eq 6.6 $\omega_r(\bar\delta(\omega))$")
    ax2.plot(w, w, "k:", lw=0.8, label=r"$\omega_r = \omega$")
    ax2.set_ylabel(r"$\omega_r$ of eq 6.6 [rad/s]")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    ax1.grid(alpha=0.3)
    ax1.set_title("Resonance: eq 6.6 at the simulated mean penetration vs the simulated peak")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_controller_action(t, torque, force_upper, force_lower, path, title: str) -> None:
    """Figure 5.1: wrist torque T and finger forces F, F' against t."""
    plt = _plt()
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax[0].plot(t, torque, color="tab:purple", lw=0.9)
    ax[0].set_ylabel("T [N m]\n(+ anticlockwise)")
    ax[1].plot(t, force_upper, lw=0.9, label="F (upper)")
    ax[1].plot(t, force_lower, lw=0.9, label="F' (lower)")
    ax[1].set_ylabel("finger force [N]\n(+ opens)")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _events(ax, t_contact, label=True):
    """Vertical lines at contact events: a time, or a list of (time, name)."""
    if t_contact is None:
        return
    evs = t_contact if isinstance(t_contact, (list, tuple)) else [(t_contact, "first contact")]
    for (tv, name), ls in zip(evs, ("-", "--", ":")):
        if tv is not None:
            ax.axvline(tv, color="k", lw=1, ls=ls, label=f"{name} {tv * 1e3:.0f} ms" if label else None)


def plot_estimator_accel(t, accel_true, t_est, accel_est, t_contact, path) -> None:
    """Figure 4.3: estimated (eq 4.3) against true pen angular acceleration."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(t, accel_true, lw=0.8, label=r"true $\ddot q$")
    ax.plot(t_est, accel_est, lw=1.0, drawstyle="steps-post", label=r"estimated $\ddot{\hat q}$ (eq 4.3)")
    _events(ax, t_contact)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"pen angular acceleration [rad/s$^2$]")
    ax.set_title("Estimator validation (Fig 4.3): drop exercise, hand locked", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_estimator_position(t, x, y, t_est, x_est, y_est, t_contact, path) -> None:
    """Figure 4.4: estimated (eqs 4.4-4.18) against true pen position, and the error."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    ax[0].plot(t, np.asarray(x) * 1e3, lw=0.9, label="x true")
    ax[0].plot(t, np.asarray(y) * 1e3, lw=0.9, label="y true")
    ax[0].plot(t_est, np.asarray(x_est) * 1e3, "--", lw=1.0, label=r"$\hat x$")
    ax[0].plot(t_est, np.asarray(y_est) * 1e3, "--", lw=1.0, label=r"$\hat y$")
    ax[0].set_ylabel("pen centre [mm]")
    xi = np.interp(t_est, t, x)
    yi = np.interp(t_est, t, y)
    ax[1].plot(t_est, (np.asarray(x_est) - xi) * 1e3, lw=1.0, label=r"$\hat x - x$")
    ax[1].plot(t_est, (np.asarray(y_est) - yi) * 1e3, lw=1.0, label=r"$\hat y - y$")
    ax[1].set_ylabel("position error [mm]")
    for a in ax:
        _events(a, t_contact, label=a is ax[1])
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Estimator validation (Fig 4.4): drop exercise, hand locked", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ensure_dir(path) -> Path:
    """``path`` as a Path, created with its parents if missing."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
