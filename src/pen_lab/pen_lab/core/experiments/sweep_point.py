"""One point of the frequency sweep: run the closed loop at ω and measure its row.

The row holds the study's two curves (q_max, θ_max, Figure 6.3), whether and
when the pen left the grasp, and, beyond the study, the Poincaré period class
(:mod:`.period`), the q–q̇ squareness (:mod:`.shapes`) and the eq 6.6
resonance of the mean penetration (:mod:`.resonance`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from pen_hand.core.inprocess import run
from pen_lab.core.experiments.period import classify_signal, subharmonic_ratio
from pen_lab.core.experiments.resonance import resonant_frequency_cfg
from pen_lab.core.experiments.shapes import squareness
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec, point_config
from pen_lab.core.experiments.traces import fine_of

__all__ = ["evaluate", "simulate_point", "point_row"]


def evaluate(traj, omega: float, amplitude: float, duration: float, settle: float, cfg=None) -> dict:
    """Metrics of one run at ω (the sweep's row), from its Trajectory.

    ``settle`` is where the steady window starts; portraits and sections use
    the window [settle, end].
    """
    s = traj.summary()
    lost = bool(s.get("pen_lost", False))
    fault = s.get("fault")
    row = {
        "omega": float(omega),
        "amplitude": float(amplitude),
        "duration": float(duration),
        "q_max": float(s["q_max"]),
        "theta_max": float(s["theta_max"]),
        "pen_lost": lost,
        "t_lost": s.get("t_lost"),
        "lost_reason": s.get("lost_reason"),
        "fault": fault,
    }
    f = fine_of(traj)
    t_end = float(f.t[-1]) if f.t.size else 0.0
    steady = f.t >= settle
    held = not lost and fault is None
    # how far the pen's centre strayed from the wrist axis (it slides along its axis in the grasp)
    row["pen_offset_max"] = float(np.max(np.hypot(f.x, f.y))) if f.t.size else float("nan")
    row["q_amp"] = float(np.max(np.abs(f.q[steady]))) if held and steady.any() else float("nan")
    row["theta_amp"] = float(np.max(np.abs(f.theta[steady]))) if held and steady.any() else float("nan")
    res, times, samples = classify_signal(f.t, f.q, omega, settle, t_end, lost=not held, rate=f.q_rate)
    row["period"] = res.to_dict()
    # period doubling seen two more ways: returns up to a slow drift, and the ω/2 spectrum
    res_drift, _, _ = classify_signal(f.t, f.q, omega, settle, t_end, lost=not held, rate=f.q_rate, drift=True)
    row["period_drift"] = res_drift.to_dict()
    sub = subharmonic_ratio(f.t, f.q, omega, settle) if held else None
    row["subharmonic_ratio"] = sub["ratio"] if sub else float("nan")
    row["subharmonic_amp"] = sub["amp_half"] if sub else float("nan")
    row["poincare_t"] = [float(v) for v in times]
    row["poincare_q"] = [float(v) for v in (samples[:, 0] if samples.ndim == 2 else samples)]
    row["poincare_q_rate"] = [float(v) for v in samples[:, 1]] if samples.ndim == 2 else []
    # squareness of the q-q̇ loop over the last forcing period
    T = 2.0 * math.pi / omega
    last = f.t >= t_end - T
    if held and t_end - T >= settle - 1e-9 and last.sum() >= 8:
        row["squareness"] = squareness(f.q[last], f.q_rate[last])
    else:
        row["squareness"] = float("nan")
    delta = f.mean_penetration(settle) if held else f.mean_penetration(0.0)
    row["mean_penetration"] = delta
    if cfg is not None:
        row["omega_r"] = resonant_frequency_cfg(cfg, delta)
    else:
        row["omega_r"] = float("nan")
    return row


def simulate_point(cfg, spec: SweepSpec, omega: float) -> dict:
    """Run the closed loop at ω and return its row (runs in a worker process).

    ``spec.runner`` names the loop: ``inprocess`` (:func:`pen_hand.core.inprocess.run`)
    or ``graph``, which the ROS layer provides (:func:`pen_lab.ros.graph_point.graph_point`
    is the ``point_fn`` the CLI passes; the core never imports it).
    """
    if spec.runner != "inprocess":
        raise SweepError(
            f"runner = {spec.runner!r}: the core runs only 'inprocess' points; "
            f"pass the runner's point function as point_fn"
        )
    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    duration = spec.duration_at(omega)
    # the row reads the fine rows and the outcome only (evaluate), so the per-sample groups are not recorded
    traj = run(pcfg, duration=duration, record_rate_hz=spec.record_rate_hz, progress=False, samples=False)
    if not len(traj.fine.get("t", ())):
        # no fine row at all (a run that ended within its first record period): the row reads
        # the sample-rate truth instead (traces.fine_of), so the run is repeated with its samples
        traj = run(pcfg, duration=duration, record_rate_hz=spec.record_rate_hz, progress=False)
    return point_row(traj, spec, omega, pcfg, time.perf_counter() - t0)


def point_row(traj, spec: SweepSpec, omega: float, pcfg, wall_s: float) -> dict:
    """The sweep row of one point's trajectory, whichever runner produced it."""
    row = evaluate(traj, omega, spec.amplitude, spec.duration_at(omega), spec.settle_at(omega), cfg=pcfg)
    row["wall_s"] = wall_s
    row["runner"] = spec.runner
    return row
