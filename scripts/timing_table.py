"""The timing table of docs/model.md ("Timing"): q_max, θ_max and whether the
grasp is kept at the default oscillation (A = 0.7 rad, ω = 19 rad/s, 5 s,
in-process) when sensing, estimation and control run at the physics rate, at
1 kHz and at 100 Hz (sensor period = control period), with the finger servo of
eq 5.1 in the hand (physics rate, the default architecture) or in the
controller (at the control rate, hand servo off).  A second table gives the
grasp loop's gain margin: eq 5.3's K_p,δ scaled up until the grasp is lost, at
100 Hz and at 1 kHz.  Usage:

    python scripts/timing_table.py [--duration S] [--no-margin] [--rate LABEL ...] [--jobs N] [--set key=value ...]

``--rate "100 Hz"`` computes only that row of each placement (the cheap check of
tests/test_docs_numbers.py).  The runs are independent: they run on ``--jobs`` worker processes
(default every core; or ``--scheduler``/``--workers``, Dask; pen_lab.core.experiments.timing_rows),
the same numbers in the same order.  A failing run shows once the runs under way have ended;
``--jobs 1`` runs them in this process, with the exact traceback.

Prints Markdown tables; last line: JSON {"rates": [...], "margin": [...]}.
"""

from __future__ import annotations

import argparse
import json

from pen_common.core.params import load_config
from pen_lab.cli import add_backend_arguments, backend_of
from pen_lab.core.experiments.timing_rows import RATES, margin_overrides, run_summaries, variants


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: pen_hand.duration)")
    ap.add_argument("--no-margin", action="store_true", help="skip the K_p,delta gain-margin table")
    ap.add_argument(
        "--rate",
        action="append",
        choices=tuple(RATES),
        default=None,
        help="only this row of each placement (repeatable)",
    )
    add_backend_arguments(
        ap, jobs_help="worker processes (default: every core; 1: this process, a failing run's exact traceback)"
    )
    args = ap.parse_args()
    try:
        backend = backend_of(args)
    except ValueError as exc:  # BackendError: the flag, its value and what is allowed
        ap.error(str(exc))
    base = load_config(overrides=args.set)
    if args.duration is None:
        args.duration = base.get("pen_hand.duration")  # the default oscillation's
    rows = []
    print(
        f"A = {base.get('reference.amplitude')} rad, omega = {base.get('reference.frequency')} rad/s, "
        f"K_T = {base.get('manipulation.stiffness')}, D_T = {base.get('manipulation.damping')}, "
        f"{args.duration} s simulated\n"
    )
    print(
        "| eq 5.1 servo in | sensor = control rate | period [s] | q_max [rad] | θ_max [rad] | grasp | t_lost [s] | rms q̂ err [rad] | wall [s] |"
    )
    # flushed before the workers are forked: each would write its copy of what is buffered when it exits
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |", flush=True)
    table = list(variants(base.get("timing.physics_step"), args.rate or tuple(RATES)))
    margin_cells = [] if args.no_margin else list(margin_overrides(base.get("grasp.gain")))
    configs = [base.with_overrides(over) for *_, over in table] + [
        base.with_overrides(over) for *_, over in margin_cells
    ]
    margin, cells = [], []
    for i, s in run_summaries(configs, args.duration, jobs=backend):
        if i < len(table):
            servo, label, period, _ = table[i]
            rows.append({"servo": servo, "rate": label, "period": period, **s})
            kept = "kept" if not (s["pen_lost"] or s["fault"]) else "lost"
            t_lost = f"{s['t_lost']:.3f}" if s["t_lost"] is not None else "-"
            print(
                f"| {servo} | {label} | {period:g} | {s['q_max']:.3f} | {s['theta_max']:.3f} | {kept} | {t_lost} "
                f"| {s['estimator_rms_q_err']:.2e} | {s['wall_s']:.1f} |",
                flush=True,
            )
            continue
        if i == len(table):  # the margin's first cell: its table's heading
            gain = base.get("grasp.gain")
            print(f"\nGrasp gain margin: eq 5.3 with K_p,δ = m × {gain:g} N/m, servo in the hand, {args.duration} s\n")
            print("| m | 100 Hz | 1 kHz |")
            print("| --- | --- | --- |", flush=True)
        m, period, _ = margin_cells[i - len(table)]
        held = not (s["pen_lost"] or s["fault"])
        margin.append({"factor": m, "period": period, "kept": held, "t_lost": s["t_lost"], "q_max": s["q_max"]})
        cells.append("kept" if held else f"lost at {s['t_lost']:.2f} s")
        if len(cells) == 2:
            print(f"| {m:g} | {cells[0]} | {cells[1]} |", flush=True)
            cells = []
    print(json.dumps({"rates": rows, "margin": margin}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
