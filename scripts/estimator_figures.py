"""Figures of the pose estimator (docs/model.md, "Estimator"): the section 4.3
drop against ground truth (Figs 4.3-4.4) and the angle error with perfect
sensing in the default grasped oscillation, for the configured estimator and
for both readings of eq 4.3 (the study's and the midpoint reading,
``READINGS``; docs/model.md, "[A-estimator-midpoint]").  Asserted in
tests/test_estimator.py and tests/test_estimator_midpoint.py.

    python scripts/estimator_figures.py [--set key=value ...]

Last line: JSON of the figures.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from pen_common.core.params import load_config
from pen_estimator_node.core.estimator import READINGS
from pen_hand.core.inprocess import run
from pen_lab.core.drop import drop_config
from pen_lab.core.experiments.defaults import DROP_FIGURE_DURATION, DROP_GAP, DROP_OFFSET
from pen_lab.core.experiments.traces import contact_phases


def drop_figures(base) -> dict:
    """The section 4.3 drop (Figs 4.3-4.4) through sensors and estimator, against the truth."""
    traj = run(drop_config(gap=DROP_GAP, offset=DROP_OFFSET, base=base), duration=DROP_FIGURE_DURATION)
    tr, est = traj.truth, traj.estimate
    felt, steady, event = contact_phases(traj)
    q_err = np.abs(est["angle"] - tr["pen_angle"])
    a_err = est["accel"] - tr["pen_accel"]
    # the same q̈ against the true one at t_k - T_s/2, where eq 4.3's backward difference is centred
    fine = traj.fine
    true_fine = np.gradient(fine["pen_rate"], fine["t"])
    a_mid = np.interp(traj.t - 0.5 * base.get("timing.sensor_period"), fine["t"], true_fine)
    pos_err = np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"])
    worst = int(np.argmax(np.where(felt, pos_err, 0.0)))
    return {
        "samples_felt": int(felt.sum()),
        "samples_not_felt": int((~felt).sum()),
        "q_err_max_felt": float(q_err[felt].max()),
        "q_err_max_all": float(q_err.max()),
        "accel_rms_true_steady": float(np.sqrt(np.mean(tr["pen_accel"][steady] ** 2))),
        "accel_rms_err_steady": float(np.sqrt(np.mean(a_err[steady] ** 2))),
        "accel_rms_err_steady_at_midpoint": float(np.sqrt(np.mean((est["accel"] - a_mid)[steady] ** 2))),
        "accel_corr_steady": float(np.corrcoef(est["accel"][steady], tr["pen_accel"][steady])[0, 1]),
        "accel_max_err_events": float(np.abs(a_err[event]).max()),
        "accel_max_true": float(np.abs(tr["pen_accel"]).max()),
        "pos_err_max": float(pos_err[worst]),
        "t_pos_err_max": float(traj.t[worst]),
        "q_err_at_pos_err_max": float(q_err[worst]),
        "pos_err_median_steady": float(np.median(pos_err[steady])),
        "pos_err_median_felt": float(np.median(pos_err[felt])),
        "pos_err_rms_felt": float(np.sqrt(np.mean(pos_err[felt] ** 2))),
        "pos_err_at_rest": float(pos_err[-1]),
        "unreliable_times": [round(float(t), 3) for t in traj.t[felt & ~est["position_reliable"]]],
    }


def grasp_figures(base) -> dict:
    """The estimator's errors in the default grasped oscillation (the configuration's reference and duration)."""
    traj = run(base)
    tr, est = traj.truth, traj.estimate
    err = np.abs(est["angle"] - tr["pen_angle"])
    bound = np.abs(tr["pen_rate"] - tr["wrist_rate"]) * base.get("timing.physics_step")
    pos_err = np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"])
    return {
        "q_err_max": float(err.max()),
        "q_err_rms": float(np.sqrt(np.mean(err**2))),
        "max_err_over_bound": float(np.max(err / np.maximum(bound, 1e-300))),
        "bound_max": float(bound.max()),
        "pos_err_rms": float(np.sqrt(np.mean(pos_err**2))),
        "pos_err_median": float(np.median(pos_err)),
        "pos_err_max": float(pos_err.max()),
        "unreliable_fraction": float(np.mean(~est["position_reliable"])),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    base = load_config(overrides=args.set)
    out = {"drop": drop_figures(base), "grasp": grasp_figures(base)}
    for name, overrides in READINGS.items():
        cfg = base.with_overrides(overrides)
        out[f"drop, {name} reading"] = drop_figures(cfg)
        out[f"grasp, {name} reading"] = grasp_figures(cfg)
    for part, figs in out.items():
        print(part)
        for k, v in figs.items():
            print(f"  {k:34s} {v:.4g}" if isinstance(v, float) else f"  {k:34s} {v}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
