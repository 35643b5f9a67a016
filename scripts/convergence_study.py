#!/usr/bin/env python3
"""Convergence study of the fixed physics step.

For the section 4.3 drop (1 s), an open-loop grasped oscillation
(pen_lab.core.exercises.driven_grasp) and the default closed loop (5 s at the
configured ω, 19 rad/s: plant, sensors, estimator and controller in process), run at a
ladder of steps, each half the previous, from 2× down to 1/8 of the configured
``timing.physics_step``, and report the rms change of q(t) (sampled every 1 ms) when the
step is halved, relative to the rms of q.  Usage:

    .venv/bin/python scripts/convergence_study.py [--json] [--grasp-duration S] [--closed-duration S]
                                                  [--set key=value ...]
    .venv/bin/python scripts/convergence_study.py --table RESULT.json [UNLOCATED.json]

Last line: JSON ``{"drop": {STEP: RMS_PCT, ...}, "grasp": {...}, "closed": {...},
"locate_events": ..., "rows": [...], "event_sensitivity": {...}}``: for each step (as
text, "5e-05") the rms change of q(t) against twice that step, in percent.  ``--table`` prints the
"Convergence" table of docs/results.md from saved last lines (the second: the same study with
``--set timing.locate_events=false``), without running anything.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from pen_common.core.params import load_config
from pen_lab.core.drop import DROP_DURATION, run_drop
from pen_lab.core.exercises import driven_grasp
from pen_sim_node.core import kernel as K

#: the ladder, as powers of two times the configured step (2x down to 1/8: three halvings below it; 4x of
#: the default 2e-5 s would not divide the grasp driver's 1 ms)
LADDER = (1, 0, -1, -2, -3)
OVERRIDES: list[str] = []  # --set, applied to every run


def steps() -> list[float]:
    """The ladder of steps [s] around the configured ``timing.physics_step`` (after --set)."""
    dt = load_config(overrides=OVERRIDES).get("timing.physics_step")
    return [dt * 2.0**k for k in LADDER]


def q_of_drop(dt: float) -> tuple[np.ndarray, int]:
    """q(t) of the drop every 1 ms, and its number of contact mode switches."""
    base = load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}"])
    res = run_drop(duration=DROP_DURATION, base=base, record_every=int(round(1e-3 / dt)))
    assert res.rows is not None  # record_every > 0: the rows are recorded
    return res.rows[:, K.REC["pen_angle"]], res.contact_switches


def q_of_grasp(dt: float, duration: float) -> tuple[np.ndarray, int]:
    cfg = load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}"])
    plant, rows = driven_grasp(cfg, duration=duration)
    return rows[:, K.REC["pen_angle"]], plant.contact_switches()


def q_of_closed(dt: float, duration: float) -> tuple[np.ndarray, int]:
    """q(t) of the default closed loop (pen_hand.core.inprocess), fine rows every 1 ms."""
    from pen_hand.core import inprocess

    cfg = load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}"])
    run = inprocess.run(cfg, duration=duration, record_rate_hz=1000.0)
    return np.asarray(run.fine["pen_angle"]), int(run.meta["contact_switches"])


def event_sensitivity(dt: float, duration: float = 2.0) -> dict:
    """How much of the grasp's rms change friction brings: the same run with and
    without friction, and a 1e-9 rad nudge of the initial angle at one step (the
    system is not chaotic)."""
    out = {}
    for name, extra in (("friction", []), ("frictionless", ["friction.enabled=false"])):
        qa = driven_grasp(load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}", *extra]), duration)[1][
            :, K.REC["pen_angle"]
        ]
        qb = driven_grasp(load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt / 2!r}", *extra]), duration)[1][
            :, K.REC["pen_angle"]
        ]
        n = min(len(qa), len(qb))
        out[f"rms_change_halving_{name}"] = float(
            np.sqrt(np.mean((qa[:n] - qb[:n]) ** 2)) / np.sqrt(np.mean(qb[:n] ** 2))
        )
    qa = driven_grasp(load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}"]), duration)[1][
        :, K.REC["pen_angle"]
    ]
    qb = driven_grasp(
        load_config(overrides=[*OVERRIDES, f"timing.physics_step={dt!r}", "initial.pen_angle=1e-9"]), duration
    )[1][:, K.REC["pen_angle"]]
    out["max_change_after_1e-9_nudge"] = float(np.abs(qa - qb).max())
    return out


def readme_table(result: dict, unlocated: dict | None = None) -> str:
    """The "Convergence" table of docs/results.md (markdown) from the study's last-line JSON."""
    head = "| step [s] | drop: rms change of q(t) vs 2× step | grasp: rms change of q(t) vs 2× step |"
    rule = "| --- | --- | --- |"
    closed = "closed" in result
    if closed:
        head += " closed loop: rms change of q(t) vs 2× step |"
        rule += " --- |"
    if unlocated:
        head += " drop / grasp, events at whole steps |"
        rule += " --- |"
    lines = [head, rule]
    for step in result["drop"]:
        cells = [step, f"{result['drop'][step]:.4f} %", f"{result['grasp'][step]:.4f} %"]
        if closed:
            cells.append(f"{result['closed'][step]:.4f} %" if step in result["closed"] else "—")
        if unlocated:
            cells.append(f"{unlocated['drop'][step]:.4f} % / {unlocated['grasp'][step]:.4f} %")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _last_json_line(path: str) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.loads([line for line in f.read().splitlines() if line.strip()][-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--table", nargs="+", metavar="JSON", help="print docs/results.md's table from saved last lines; run nothing"
    )
    ap.add_argument("--json", action="store_true", help="print only the JSON result")
    ap.add_argument("--grasp-duration", type=float, default=2.0, help="seconds of grasped oscillation")
    ap.add_argument("--closed-duration", type=float, default=5.0, help="seconds of the default closed loop")
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter for every run (repeatable)",
    )
    args = ap.parse_args(argv)
    if args.table:
        saved = [_last_json_line(path) for path in args.table[:2]]
        print(readme_table(saved[0], saved[1] if len(saved) > 1 else None))
        return 0
    OVERRIDES[:] = args.overrides
    rows: list[dict[str, Any]] = []
    cases = (
        ("drop", q_of_drop),
        ("grasp", lambda dt: q_of_grasp(dt, args.grasp_duration)),
        ("closed", lambda dt: q_of_closed(dt, args.closed_duration)),
    )
    ladder = steps()
    for name, fn in cases:
        prev = None
        for dt in ladder:
            t0 = time.perf_counter()
            q, switches = fn(dt)
            wall = time.perf_counter() - t0
            row = {"case": name, "dt": dt, "q_max": float(np.abs(q).max()), "wall_s": wall, "n": len(q)}
            row["switches"] = switches
            if prev is not None:
                n = min(len(prev), len(q))
                diff = q[:n] - prev[:n]
                row["rms_change_vs_2dt"] = float(np.sqrt(np.mean(diff**2)) / np.sqrt(np.mean(q[:n] ** 2)))
                row["qmax_change_vs_2dt"] = float(
                    abs(np.abs(q[:n]).max() - np.abs(prev[:n]).max()) / np.abs(q[:n]).max()
                )
            rows.append(row)
            prev = q
    if not args.json:
        print("| case | step [s] | q_max [rad] | rms change of q(t) vs 2x step | q_max change | contact switches |")
        print("| --- | --- | --- | --- | --- | --- |")
        for r in rows:
            rc = f"{r['rms_change_vs_2dt'] * 100:.4f} %" if "rms_change_vs_2dt" in r else "—"
            qc = f"{r['qmax_change_vs_2dt'] * 100:.4f} %" if "qmax_change_vs_2dt" in r else "—"
            print(f"| {r['case']} | {r['dt']:g} | {r['q_max']:.5f} | {rc} | {qc} | {r['switches']} |")
    sens = event_sensitivity(ladder[LADDER.index(0)])
    if not args.json:
        print(
            f"grasp, halving {ladder[LADDER.index(0)]:g} s: rms change {sens['rms_change_halving_friction'] * 100:.3f} % with friction, "
            f"{sens['rms_change_halving_frictionless'] * 100:.4f} % frictionless; a 1e-9 rad nudge at one step "
            f"moves q by at most {sens['max_change_after_1e-9_nudge']:.1e} rad"
        )
    by_case = {
        case: {
            f"{r['dt']:g}": r["rms_change_vs_2dt"] * 100 for r in rows if r["case"] == case and "rms_change_vs_2dt" in r
        }
        for case in ("drop", "grasp", "closed")
    }
    locate = load_config(overrides=OVERRIDES).get("timing.locate_events")
    print(json.dumps({**by_case, "locate_events": locate, "rows": rows, "event_sensitivity": sens}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
