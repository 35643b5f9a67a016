"""The frequency response by a continuous up- and down-sweep, beside the fresh start per frequency.

Section 6.2 does not say whether each frequency of Figure 6.3 starts afresh
(:mod:`.sweep`, today's protocol) or follows the previous one.  Here one run
steps the forcing frequency through the grid without a restart: the reference
``q_r = A sin φ(t)`` keeps its phase continuous (``φ̇ = ω_k`` during the k-th
dwell), so a pen lost at one frequency stays lost for every later one, and the
up- and down-sweeps show whether the response has hysteresis.

Observation windows (``window``): ``study`` takes q_max, θ_max over the whole
dwell (a fresh run's "5 seconds", section 6.2); ``steady`` over the dwell's
second half, after the change of frequency has settled.

Plain Python (no ROS): the schedule is a subclass of the study's controller
that overrides only its reference (:class:`ScheduledController`), run through
:func:`pen_hand.core.inprocess.run`; the two directions fan out through
:func:`pen_lab.core.executor.executor`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pen_controller_node.core.controller import ImpedanceController
from pen_hand.core.inprocess import run
from pen_lab.core.executor import executor
from pen_lab.core.experiments.traces import fine_of

__all__ = ["WINDOWS", "DIRECTIONS", "FrequencySchedule", "ScheduledController", "run_direction", "continuous_sweep"]

#: where q_max, θ_max are read within a dwell
WINDOWS = ("study", "steady")
DIRECTIONS = ("up", "down")


@dataclass(frozen=True)
class FrequencySchedule:
    """ω_k held for ``dwell`` seconds each, in the given order; φ(t) continuous."""

    omegas: tuple
    dwell: float

    def __post_init__(self) -> None:
        if not self.omegas or any(not (math.isfinite(w) and w > 0) for w in self.omegas):
            raise ValueError(f"omegas = {self.omegas!r}: allowed: a non-empty list of numbers > 0 [rad/s]")
        if not (math.isfinite(self.dwell) and self.dwell > 0):
            raise ValueError(f"dwell = {self.dwell!r}: allowed: a number > 0 [s]")

    @property
    def duration(self) -> float:
        return self.dwell * len(self.omegas)

    def index(self, t: float) -> int:
        """The dwell holding ``t`` (the last one beyond the end)."""
        return min(max(int(t // self.dwell), 0), len(self.omegas) - 1)

    def phase(self, t: float) -> tuple[float, float]:
        """(φ(t), ω(t)): the phase accumulated over the earlier dwells plus ω_k (t - t_k)."""
        k = self.index(t)
        phi = sum(w * self.dwell for w in self.omegas[:k])
        w = self.omegas[k]
        return phi + w * (t - k * self.dwell), w


class ScheduledController(ImpedanceController):
    """The study's controller (every reading of ``pen_controller.manipulation.*``) with
    ``q_r = A sin φ(t)``, ``q̇_r = A ω(t) cos φ(t)`` from a :class:`FrequencySchedule`."""

    def __init__(self, cfg, schedule: FrequencySchedule):
        self.schedule = schedule
        super().__init__(cfg)

    def reference(self, t: float) -> tuple[float, float]:
        phi, w = self.schedule.phase(t)
        return self.amplitude * math.sin(phi), self.amplitude * w * math.cos(phi)


def _window_rows(traj, schedule: FrequencySchedule, window: str) -> list[dict]:
    f = fine_of(traj)
    t_lost = traj.t_lost if traj.pen_lost else None
    rows = []
    for k, w in enumerate(schedule.omegas):
        t0, t1 = k * schedule.dwell, (k + 1) * schedule.dwell
        start = t0 if window == "study" else 0.5 * (t0 + t1)
        sel = (f.t >= start) & (f.t <= t1)
        lost_before = t_lost is not None and t_lost <= t1
        lost_here = t_lost is not None and t0 < t_lost <= t1
        rows.append(
            {
                "omega": float(w),
                "t_start": t0,
                "q_max": float(np.max(np.abs(f.q[sel]))) if sel.any() and not lost_before else float("nan"),
                "theta_max": float(np.max(np.abs(f.theta[sel]))) if sel.any() and not lost_before else float("nan"),
                "pen_lost": bool(lost_before),
                "lost_here": lost_here,
                "t_lost": t_lost,
                "fault": None,
            }
        )
    return rows


def run_direction(cfg, omegas, dwell: float, window: str, direction: str) -> dict:
    """One continuous sweep over ``omegas`` sorted by ``direction`` (a picklable task).

    Returns ``{"direction", "window", "dwell", "rows", "t_lost", "omega_lost"}``; a row's
    ``pen_lost`` is true from the dwell the pen was lost in on (it is never picked up again).
    """
    if window not in WINDOWS:
        raise ValueError(f"window = {window!r}: allowed: {', '.join(WINDOWS)}")
    if direction not in DIRECTIONS:
        raise ValueError(f"direction = {direction!r}: allowed: {', '.join(DIRECTIONS)}")
    order = tuple(sorted(float(w) for w in omegas))
    if direction == "down":
        order = order[::-1]
    schedule = FrequencySchedule(order, float(dwell))
    traj = run(cfg, duration=schedule.duration, controller=ScheduledController(cfg, schedule))
    rows = _window_rows(traj, schedule, window)
    lost = next((r["omega"] for r in rows if r["lost_here"]), None)
    return {
        "direction": direction,
        "window": window,
        "dwell": float(dwell),
        "rows": rows,
        "t_lost": traj.t_lost if traj.pen_lost else None,
        "omega_lost": lost,
    }


def continuous_sweep(cfg, omegas, dwell: float = 5.0, window: str = "study", jobs=2) -> dict:
    """Up- and down-sweep (two runs, in parallel) and their comparison per ω.

    ``hysteresis`` lists, per ω, whether each direction held the pen there and the
    difference of q_max (up minus down) where both did.
    """
    with executor(jobs, tasks=2) as ex:
        res = ex.map(run_direction, [(cfg, omegas, dwell, window, d) for d in DIRECTIONS])
    up, down = res
    by_down = {r["omega"]: r for r in down["rows"]}
    hyst = []
    for r in up["rows"]:
        d = by_down[r["omega"]]
        both = not r["pen_lost"] and not d["pen_lost"]
        hyst.append(
            {
                "omega": r["omega"],
                "held_up": not r["pen_lost"],
                "held_down": not d["pen_lost"],
                "q_max_up_minus_down": r["q_max"] - d["q_max"] if both else float("nan"),
            }
        )
    return {"up": up, "down": down, "hysteresis": hyst, "window": window, "dwell": float(dwell)}
