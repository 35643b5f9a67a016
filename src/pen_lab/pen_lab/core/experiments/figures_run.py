"""The figures of single runs: the controller's action, the estimator's readings against the truth."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from pen_lab.core.experiments.figure_files import _plt, legend_outside, save_figure

__all__ = ["plot_controller_action", "plot_estimator_accel", "plot_estimator_position"]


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
