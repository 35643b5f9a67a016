"""What makes a calibrated parameter set usable beyond its claim score.

A set found by the search (:mod:`.calibrate`) must keep the study's other
results and a usable margin: the pen centred at the Figure 5.1 point, the
section 4.3 drop at rest, the grasp robust to one control period of command
delay, the estimator of eq 4.3 still following q̈ in the drop, and the pen held
at the low frequencies where Figure 6.3 starts (1-3 rad/s, below the scoring
band: a servo set that lost it there once scored best).  Each check
runs a short simulation (or reads the stored rows) and :func:`admissible`
combines them.
"""

from __future__ import annotations

import numpy as np

from pen_hand.core.inprocess import run
from pen_lab.core.drop import drop_config, run_drop
from pen_lab.core.experiments.defaults import (
    AMPLITUDE,
    DROP_FIGURE_DURATION,
    DROP_GAP,
    DROP_OFFSET,
    DURATION,
    FIG_5_1_OMEGA,
    LOW_OMEGAS,
)
from pen_lab.core.experiments.traces import contact_phases

__all__ = [
    "CENTRED_MAX_OFFSET",
    "DROP_REST_BY",
    "centred",
    "drop_rest_time",
    "held_with_delay",
    "estimator_follows",
    "held_at_low_frequencies",
    "admissible",
    "strict_admissible",
]

#: how far the pen's centre may stray from the wrist axis at the Figure 5.1 operating
#: point (:data:`.defaults.FIG_5_1_OMEGA`, A = :data:`.defaults.AMPLITUDE`, §5.4) [m]: a
#: grasp that lets the pen slide out along its axis is not the study's wiggling, whatever it scores
CENTRED_MAX_OFFSET = 5e-3


def centred(result: dict) -> bool | None:
    """The pen is held at ω = 19 rad/s with its centre within 5 mm of the wrist
    axis over the run; None when the rows do not tell.

    Parameters
    ----------
    result : dict
        A calibration result with its sweep ``rows``.
    """
    row = next((x for x in result.get("rows", ()) if x.get("omega") == FIG_5_1_OMEGA), None)
    if row is None or row.get("pen_offset_max") is None:
        return None
    return (not row.get("pen_lost")) and row["pen_offset_max"] < CENTRED_MAX_OFFSET


#: section 4.3: in the drop exercise "the friction from the slippage on both
#: fingers brings the pen to a stop" (pen_lab.core.drop, 1 s)
DROP_REST_BY = 0.6


def drop_rest_time(base_cfg, params: dict):
    """When the section 4.3 drop comes to rest with these parameters [s], or None
    (lost, or still moving after 1 s)."""
    res = run_drop(base=base_cfg.with_overrides(params))
    return res.t_rest if res.lost_reason is None else None


def held_with_delay(base_cfg, params: dict, delay_samples: int = 1) -> bool:
    """The pen is still held after 5 s at the Figure 5.1 point (A = 0.7 rad,
    ω = 19 rad/s) when every command reaches the hand ``delay_samples`` control
    periods late.  The node graph in real time holds a late command, which is
    such a delay: a set that needs the exact lockstep timing is not a usable
    default."""
    cfg = base_cfg.with_overrides(
        dict(
            params,
            **{
                "pen_sim.hand.command_delay_samples": delay_samples,
                "pen_controller.reference.frequency": FIG_5_1_OMEGA,
                "pen_controller.reference.amplitude": AMPLITUDE,
            },
        )
    )
    return not run(cfg, duration=DURATION, record_rate_hz=None).pen_lost


def estimator_follows(base_cfg, params: dict) -> bool:
    """Section 4.3 / Figure 4.3 still holds: in the drop, eq 4.3's q̈ estimate
    follows the true q̈ wherever the contact state has been steady for two
    samples (rms error below 0.2 of the rms q̈, correlation above 0.97), the
    same figures as tests/test_estimator.py."""
    traj = run(
        drop_config(gap=DROP_GAP, offset=DROP_OFFSET, base=base_cfg.with_overrides(params)),
        duration=DROP_FIGURE_DURATION,
    )
    tr, est = traj.truth, traj.estimate
    _, steady, _ = contact_phases(traj)
    if steady.sum() <= 30:
        return False
    err = est["accel"] - tr["pen_accel"]
    rms_true = float(np.sqrt(np.mean(tr["pen_accel"][steady] ** 2)))
    corr = float(np.corrcoef(est["accel"][steady], tr["pen_accel"][steady])[0, 1])
    return bool(np.sqrt(np.mean(err[steady] ** 2)) < 0.2 * rms_true and corr > 0.97)


def held_at_low_frequencies(base_cfg, params: dict, rows=None) -> bool:
    """The pen is held for the 5 s of a Figure 6.3 run at each of :data:`.defaults.LOW_OMEGAS` (1-3 rad/s,
    A = 0.7 rad): the study's frequency response starts there with the pen held and tracking, and the scoring
    band (4-25 rad/s) does not see it.  ``rows``: a sweep's rows that hold these frequencies (a full-grid
    sweep), read instead of running them."""
    if rows is not None:
        by_omega = {r.get("omega"): r for r in rows}
        if all(w in by_omega for w in LOW_OMEGAS):
            return not any(by_omega[w].get("pen_lost") or by_omega[w].get("fault") for w in LOW_OMEGAS)
    for omega in LOW_OMEGAS:
        cfg = base_cfg.with_overrides(
            dict(
                params, **{"pen_controller.reference.frequency": omega, "pen_controller.reference.amplitude": AMPLITUDE}
            )
        )
        traj = run(cfg, duration=DURATION, record_rate_hz=None)
        if traj.pen_lost or traj.fault:
            return False
    return True


def admissible(result: dict) -> bool:
    """The set keeps the study's other results and a usable margin: the pen
    centred at the Figure 5.1 point (:func:`centred`), the section 4.3 drop at
    rest within :data:`DROP_REST_BY` s, and the pen still held at the Figure
    5.1 point with one control period of command delay (:func:`held_with_delay`),
    the estimator still following q̈ in the drop (:func:`estimator_follows`), and
    the pen held at 1-3 rad/s (:func:`held_at_low_frequencies`; ``held_low``)."""
    t = result.get("drop_rest_s")
    return (
        bool(centred(result))
        and t is not None
        and t < DROP_REST_BY
        and bool(result.get("held_with_delay"))
        and bool(result.get("estimator_follows"))
        and bool(result.get("held_low"))
    )


def strict_admissible(strict: dict) -> bool:
    """Whether a strict check's set is admissible: its ``admissibility`` (:func:`.front_check.admissibility_of`), the
    1-3 rad/s check read from its full-grid ``lost_omegas`` when the row was written before that check existed."""
    a = strict.get("admissibility") or {}
    if "held_low" not in a and a.get("admissible"):
        return not any(w in LOW_OMEGAS for w in strict.get("lost_omegas", ()))
    return bool(a.get("admissible"))
