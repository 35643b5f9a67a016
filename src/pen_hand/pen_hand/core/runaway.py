"""A run whose state ran away, told from one that kept the pen (no rclpy).

A grasp gain at the top of its range, a numerical blow-up or a controller
fighting the plant can leave the fingertips touching the pen while the hand
spins (|q| of hundreds of radians): the pen is not "lost", yet nothing of
the run is physical.  :func:`runaway_reason` checks the recorded trajectory
against ``pen_hand.runaway.*`` ([A-runaway], docs/model.md): the largest
|q| (pen angle) and |θ̇| (wrist speed), from the plant's fine rows when they
were recorded, else its 100 Hz samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["runaway_reason"]


def runaway_reason(traj: Any, max_pen_angle: float, max_wrist_speed: float) -> str | None:
    """Why ``traj`` (a :class:`~pen_hand.core.trajectory.Trajectory`) ran away, or None when it did not.

    Parameters
    ----------
    traj : Trajectory
        The run's recorded trajectory.
    max_pen_angle : float
        ``pen_hand.runaway.max_pen_angle`` [rad], the bound on |q|.
    max_wrist_speed : float
        ``pen_hand.runaway.max_wrist_speed`` [rad/s], the bound on |θ̇|.

    Returns
    -------
    str or None
        ``|q| reached 826 rad at t = 1.230 s (> 6.28 rad, pen_hand.runaway.max_pen_angle)`` and the like.
    """
    src = traj.fine if len(traj.fine.get("t", ())) else traj.truth
    t = np.asarray(src["t"] if "t" in src else np.asarray(src.get("t_ns", ()), dtype=float) * 1e-9, dtype=float)
    if t.size == 0:
        return None
    reasons = []
    for key, bound, what, name in (
        ("pen_angle", max_pen_angle, "|q|", "max_pen_angle"),
        ("wrist_rate", max_wrist_speed, "|θ̇|", "max_wrist_speed"),
    ):
        values = np.abs(np.asarray(src[key], dtype=float))
        beyond = ~(values <= bound)  # NaN counts as beyond
        if beyond.any():
            i = int(np.argmax(beyond))
            unit = "rad" if key == "pen_angle" else "rad/s"
            reasons.append(
                f"{what} reached {np.nanmax(values):.4g} {unit} (first beyond at t = {t[i]:.3f} s; "
                f"> {bound:g} {unit}, pen_hand.runaway.{name})"
            )
    return "; ".join(reasons) or None
