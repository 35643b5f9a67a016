"""Why a pen escapes: the grip's numbers of one closed-loop run (in process, no ROS).

For one parameter set and one forcing frequency ω, :func:`grip_quantities` runs the closed
loop (:func:`pen_hand.core.inprocess.run`, a fresh start as the sweeps make it) and reduces its
recorded plant rows (``pen_angle`` = q, the pen; ``wrist_angle`` = θ, the hand; ``pen_x``,
``pen_y`` its centre) to the numbers that explain a loss, over the *window*: from ``settle``
to ``t_lost`` less ``margin`` (the run's end if the pen is held; at most ``until``), so that a
lost pen's flight out of the hand is not counted:

* the wrist's response to q_r = A sin(ωt): amplitude and phase of θ and of θ̈ (least-squares
  fits at ω), and the pen's: amplitude and phase of q, max |q − θ| and max |q̇|;
* per fingertip (``tips["upper"]``, ``tips["lower"]``): the mean normal force F_n (eqs 2.1-2.2),
  the fractions of the window it is apart, sliding and in adhesion (Fig 2.3), its friction use
  |F_t| / (μ_s F_n) while in adhesion (99th percentile), and its break-aways: the steps where
  the force adhesion demands exceeded μ_s F_n and it began to slide while in contact (their
  number in the window and the first one's time);
* ``free_fraction``: the fraction of the window no fingertip is in adhesion (nothing anchors
  the pen along its own axis; sliding friction only);
* the axial load, the force along the pen's axis u that keeps its centre's distance
  s = p·u from the wrist axis still (s̈ = 0):
  L = m g sin q − m q̇² s − m q̈ h − 2 m q̇ (ṗ·n − q̇ s)   (h = p·n, n ⟂ u):
  gravity along the pen, the centrifugal pull at the offset s, and the Euler and Coriolis
  terms; ``free_axial_load`` is |L| averaged over the window with L counted only while the
  pen is free (its time average while nothing holds it), ``free_gravity_load`` the same of
  the gravity term alone; ``axial_offset_range``: how far s moved in the window.

The kinematics are read from the recorded rows (4 kHz by default); accelerations are their
central differences.  docs/model.md ("Why the pen escapes") has what the numbers show.
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["grip_quantities", "phase_fit"]

#: recording rate of the run's fine rows [Hz] (a period of 58 rad/s is 430 rows)
RECORD_RATE_HZ = 4000.0


def phase_fit(t: np.ndarray, x: np.ndarray, omega: float) -> tuple[float, float]:
    """(amplitude, phase [rad]) of the best fit x ≈ a sin(ωt + φ) + c (phase against q_r = A sin ωt)."""
    if t.size < 4:
        return math.nan, math.nan
    m = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return float(math.hypot(s, c)), float(math.atan2(c, s))


def _frac(mask: np.ndarray) -> float:
    return float(np.mean(mask)) if mask.size else math.nan


def grip_quantities(
    cfg,
    omega: float,
    *,
    duration: float = 5.0,
    amplitude: float | None = None,
    settle: float = 0.5,
    margin: float = 0.25,
    until: float | None = None,
    record_rate_hz: float = RECORD_RATE_HZ,
) -> dict:
    """Run the closed loop of ``cfg`` at ω [rad/s] for ``duration`` s and return the grip's numbers (module doc).

    ``amplitude`` (A of q_r) defaults to the sweeps' (:data:`.defaults.AMPLITUDE`).  ``settle`` and
    ``margin`` [s] bound the window (a run lost before ``settle + margin`` has a window from 0).
    """
    from pen_hand.core.inprocess import run
    from pen_lab.core.experiments.defaults import AMPLITUDE

    amp = AMPLITUDE if amplitude is None else float(amplitude)
    pcfg = cfg.with_overrides(
        {
            "pen_controller.reference.frequency": float(omega),
            "pen_controller.reference.amplitude": amp,
            "pen_hand.duration": float(duration),
        }
    )
    t0 = time.perf_counter()
    traj = run(pcfg, duration=duration, record_rate_hz=record_rate_hz, samples=False)
    f = traj.fine
    t = np.asarray(f["t"])
    end = (traj.t_lost - margin) if traj.t_lost is not None else t[-1]
    if until is not None:
        end = min(end, float(until))
    start = settle if end - settle > margin else 0.0
    w = (t >= start) & (t <= end)
    world = pcfg.sim.world
    m, g, mu_s = world.pen.mass, world.gravity, pcfg.sim.friction.mu_static
    q, qd = np.asarray(f["pen_angle"]), np.asarray(f["pen_rate"])
    th, thd = np.asarray(f["wrist_angle"]), np.asarray(f["wrist_rate"])
    x, y, vx, vy = (np.asarray(f[k]) for k in ("pen_x", "pen_y", "pen_vx", "pen_vy"))
    cq, sq = np.cos(q), np.sin(q)
    s = x * cq + y * sq  # the pen centre along its own axis u, from the wrist axis
    h = -x * sq + y * cq  # ... and across it (n)
    vn = -vx * sq + vy * cq
    # the pen's axial inertial force m p̈·u (what adhesion must give along u, besides gravity and the other tip)
    inertia = m * (np.gradient(vx, t) * cq + np.gradient(vy, t) * sq)
    load = m * g * sq - m * qd**2 * s - m * np.gradient(qd, t) * h - 2.0 * m * qd * (vn - qd * s)
    tips: dict[str, dict] = {}
    held = np.zeros(t.size, dtype=bool)  # some fingertip in adhesion
    other = {"upper": "lower", "lower": "upper"}
    for tip in ("upper", "lower"):
        active = np.asarray(f[f"contact_{tip}_active"]) > 0
        stuck = active & (np.asarray(f[f"contact_{tip}_sticking"]) > 0)
        fn = np.asarray(f[f"contact_{tip}_normal_force"])
        with np.errstate(divide="ignore", invalid="ignore"):
            use = np.where(stuck, np.abs(np.asarray(f[f"contact_{tip}_tangential_force"])) / (mu_s * fn), 0.0)
        # adhesion -> sliding while in contact: the demand |F_t| exceeded mu_s F_n (Fig 2.3)
        breaks = np.flatnonzero(stuck[:-1] & active[1:] & ~stuck[1:]) + 1
        in_w = breaks[w[breaks]]
        held |= stuck
        tips[tip] = {
            "normal_force_mean": float(np.mean(fn[w])),
            "apart_fraction": _frac(~active[w]),
            "slide_fraction": _frac((active & ~stuck)[w]),
            "stuck_fraction": _frac(stuck[w]),
            "friction_use_p99": float(np.quantile(use[w & stuck], 0.99)) if (w & stuck).any() else math.nan,
            "breakaways": int(in_w.size),
            "first_breakaway": float(t[in_w[0]]) if in_w.size else None,
            # at the break-aways (the row before each): this tip's F_n, the pen's |m p̈·u|, the other tip apart
            "breakaway_normal_force": float(np.mean(fn[in_w - 1])) if in_w.size else math.nan,
            "breakaway_axial_inertia": float(np.mean(np.abs(inertia[in_w - 1]))) if in_w.size else math.nan,
            "breakaway_other_apart": _frac(np.asarray(f[f"contact_{other[tip]}_active"])[in_w - 1] <= 0),
        }
    free = ~held
    tw = t[w]
    th_amp, th_phase = phase_fit(tw, th[w], omega)
    q_amp, q_phase = phase_fit(tw, q[w], omega)
    acc_amp, _ = phase_fit(tw, np.gradient(thd, t)[w], omega)
    return {
        "omega": float(omega),
        "pen_lost": traj.t_lost is not None,
        "t_lost": traj.t_lost,
        "lost_reason": traj.lost_reason,
        "window": [float(start), float(end)],
        "theta_amplitude": th_amp,
        "theta_phase": th_phase,
        "theta_accel_amplitude": acc_amp,
        "q_amplitude": q_amp,
        "q_phase": q_phase,
        "alpha_max": float(np.max(np.abs(q[w] - th[w]))),
        "pen_rate_max": float(np.max(np.abs(qd[w]))),
        "tips": tips,
        "free_fraction": _frac(free[w]),
        "free_axial_load": float(np.mean(np.abs(load[w]) * free[w])),
        "free_gravity_load": float(np.mean(np.abs(m * g * sq[w]) * free[w])),
        "axial_offset_range": float(np.ptp(s[w])),
        "wall_s": time.perf_counter() - t0,
    }
