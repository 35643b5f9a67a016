"""The report's single runs: the section 4.3 drop's figures, the estimator's readings, Figure 5.1.

Each runs the closed loop in-process (:func:`pen_hand.core.inprocess.run`) and
draws its figures (:mod:`.figures_run`); :func:`.report.build_report` puts
them into the report.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pen_estimator_node.core.estimator import READINGS
from pen_hand.core.inprocess import run
from pen_lab.core.drop import drop_config
from pen_lab.core.experiments.defaults import (
    AMPLITUDE,
    DROP_FIGURE_DURATION,
    DROP_FIGURE_RECORD_RATE_HZ,
    DROP_GAP,
    DROP_OFFSET,
    FIG_5_1_DURATION,
    FIG_5_1_OMEGA,
)
from pen_lab.core.experiments.figures import (
    plot_controller_action,
    plot_estimator_accel,
    plot_estimator_position,
)
from pen_lab.core.experiments.sweep_spec import SweepSpec, point_config
from pen_lab.core.experiments.traces import contact_phases, fine_of

__all__ = ["DROP", "CONTROLLER_ACTION", "drop_figures", "estimator_readings", "controller_action_figure"]

#: Figure 5.1's run
CONTROLLER_ACTION = {"omega": FIG_5_1_OMEGA, "amplitude": AMPLITUDE, "duration": FIG_5_1_DURATION}

#: the drop of Figures 4.3-4.4
DROP = {"gap": DROP_GAP, "offset": DROP_OFFSET, "duration": DROP_FIGURE_DURATION}


def drop_figures(cfg, out: Path, duration: float | None = None, formats: Iterable[str] = ("png",)) -> dict:
    """Figures 4.3-4.4: the section 4.3 drop through sensors and estimator (hand locked)."""
    dcfg = drop_config(DROP["gap"], DROP["offset"], base=cfg)
    d = duration or DROP["duration"]
    traj = run(dcfg, duration=d, record_rate_hz=DROP_FIGURE_RECORD_RATE_HZ)
    f = fine_of(traj)
    contact = f.active_upper | f.active_lower
    t_contact = float(f.t[np.argmax(contact)]) if contact.any() else None
    t_upper = float(f.t[np.argmax(f.active_upper)]) if f.active_upper.any() else None
    t_lower = float(f.t[np.argmax(f.active_lower)]) if f.active_lower.any() else None
    events = [(t_lower, "lower finger contact"), (t_upper, "upper finger contact")]
    accel_true = np.gradient(f.q_rate, f.t) if f.t.size > 2 else f.q_rate * 0
    est = traj.estimate
    # both readings of section 4 [A-estimator-midpoint]; the hand is locked, so they see the same drop
    runs = {
        name: traj
        if all(dcfg.get(k) == v for k, v in ov.items())
        else run(dcfg.with_overrides(ov), duration=d, record_rate_hz=DROP_FIGURE_RECORD_RATE_HZ)
        for name, ov in READINGS.items()
    }
    study, mid = runs["study"].estimate, runs["midpoint"].estimate
    half_period = 0.5 * cfg.world.timing.sensor_period  # eq 4.3 is centred at t_k - T_s/2
    plot_estimator_accel(
        f.t,
        accel_true,
        traj.t,
        study["accel"],
        events,
        out / "fig_4_3_estimator_accel.png",
        t_midpoint=traj.t - half_period,
        formats=formats,
    )
    plot_estimator_position(
        f.t,
        f.x,
        f.y,
        traj.t,
        study["x"],
        study["y"],
        events,
        out / "fig_4_4_estimator_position.png",
        midpoint=(mid["x"], mid["y"]),
        formats=formats,
    )
    _, steady, _ = contact_phases(traj)
    readings = {
        name: _reading_errors(r, f, accel_true, t_contact, steady, half_period if name == "midpoint" else 0.0)
        for name, r in runs.items()
    }
    # error after first contact, at the sample times
    after = traj.t >= (t_contact or 0.0)
    ex = est["x"] - np.interp(traj.t, f.t, f.x)
    ey = est["y"] - np.interp(traj.t, f.t, f.y)
    eq = est["angle"] - np.interp(traj.t, f.t, f.q)
    s = traj.summary()
    return {
        "t_first_contact": t_contact,
        "t_contact_lower": t_lower,
        "t_contact_upper": t_upper,
        "pen_lost": s["pen_lost"],
        "max_position_error_mm": float(np.max(np.hypot(ex, ey)[after]) * 1e3) if after.any() else None,
        "final_position_error_mm": float(np.hypot(ex[-1], ey[-1]) * 1e3),
        "max_angle_error_rad": float(np.max(np.abs(eq[after]))) if after.any() else None,
        "readings": readings,
    }


def _reading_errors(traj, f, accel_true, t_contact, steady, shift: float) -> dict:
    """One reading's errors in the drop: the position after first contact [mm] and eq 4.3's q̈
    in sustained contact against the true q̈ at the instant that reading gives it (t_k - ``shift``)."""
    est = traj.estimate
    after = traj.t >= (t_contact or 0.0)
    err = np.hypot(est["x"] - np.interp(traj.t, f.t, f.x), est["y"] - np.interp(traj.t, f.t, f.y)) * 1e3
    a_err = est["accel"] - np.interp(traj.t - shift, f.t, accel_true)
    return {
        "max_position_error_mm": float(err[after].max()) if after.any() else None,
        "median_position_error_mm": float(np.median(err[after])) if after.any() else None,
        "rms_position_error_mm": float(np.sqrt(np.mean(err[after] ** 2))) if after.any() else None,
        "final_position_error_mm": float(err[-1]),
        "accel_rms_error_steady": float(np.sqrt(np.mean(a_err[steady] ** 2))) if steady.any() else None,
        "unreliable_fraction_after_contact": float(np.mean(~est["position_reliable"][after])) if after.any() else None,
    }


def estimator_readings(cfg, duration: float) -> dict:
    """The position error [mm] of both readings of section 4 in the configured grasped oscillation
    (perfect sensing unless the configuration says otherwise) [A-estimator-midpoint]."""
    ref = cfg.controller.reference
    out: dict[str, Any] = {"duration": duration, "amplitude": ref.amplitude, "frequency": ref.frequency}
    for name, ov in READINGS.items():
        traj = run(cfg.with_overrides(ov), duration=duration, record_rate_hz=None)
        tr, est = traj.truth, traj.estimate
        err = np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"]) * 1e3
        out[name] = {
            "rms_position_error_mm": float(np.sqrt(np.mean(err**2))),
            "median_position_error_mm": float(np.median(err)),
            "max_position_error_mm": float(err.max()),
            "unreliable_fraction": float(np.mean(~est["position_reliable"])),
            "pen_lost": traj.pen_lost,
        }
    return out


def controller_action_figure(cfg, out: Path, duration: float | None = None, formats: Iterable[str] = ("png",)) -> dict:
    """Figure 5.1: T, F = F_1 + F_2, F' at A = 0.7 rad, ω = 19 rad/s (:data:`CONTROLLER_ACTION`)."""
    c = CONTROLLER_ACTION
    d = duration or c["duration"]
    spec = SweepSpec(omegas=(c["omega"],), amplitude=c["amplitude"], duration=d)
    traj = run(point_config(cfg, spec, c["omega"]), duration=d, record_rate_hz=None)
    tr = traj.truth
    title = f"Fig 5.1: controller action, A = {c['amplitude']:g} rad, ω = {c['omega']:g} rad/s" + (
        f" (pen lost at {traj.t_lost:.2f} s)" if traj.pen_lost else ""
    )
    plot_controller_action(
        traj.t,
        traj.command["wrist_torque"],
        tr["finger_upper_force"],
        tr["finger_lower_force"],
        out / "fig_5_1_controller_action.png",
        title,
        formats=formats,
    )
    return {
        "torque_peak": float(np.max(np.abs(traj.command["wrist_torque"]))),
        "force_upper_range": [float(np.min(tr["finger_upper_force"])), float(np.max(tr["finger_upper_force"]))],
        "pen_lost": traj.pen_lost,
        "t_lost": traj.t_lost,
    }
