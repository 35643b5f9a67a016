#!/usr/bin/env python3
"""Sensorimotor delays (the study's future work, section 7.2): the critical delay of every controller.

"a delay of over 100 milliseconds should be enough to cause the pen to slip the fingertips'
grasp."  For each selectable controller (``pen_controller.kind``) and forcing frequency ω
(A = 0.7 rad), scan the total delay (half sensory, half motor, whole 10 ms periods) upwards until
the pen is first lost within 20 s, without and with 0-30 ms of uniform jitter on each channel
(pen_lab.core.experiments.delays).  Usage:

    .venv/bin/python scripts/delay_study.py [--omegas 4,12,19,25,46,58] [--max-ms 250] [--png PATH]
                                            [--format png,svg,pdf] [--jobs N] [--set key=value ...]

Prints a Markdown table; last line JSON (every scan).  About 2-4 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--omegas", default=None, help="forcing frequencies [rad/s], comma-separated")
    ap.add_argument("--max-ms", type=float, default=250.0)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--png", help="draw the critical delay against ω (PNG, plus --format's beside it)")
    from pen_lab.cli import add_format_arguments

    add_format_arguments(ap)
    args = ap.parse_args()
    from pen_common.core.params import load_config
    from pen_common.core.schema import CONTROLLER_KINDS
    from pen_lab.core.experiments.delays import DELAY_DURATION, DELAY_OMEGAS, JITTER_MS, critical_delays

    base = load_config(overrides=args.overrides)
    omegas = tuple(float(w) for w in args.omegas.split(",")) if args.omegas else DELAY_OMEGAS
    scans = []
    for jitter in (0.0, JITTER_MS):
        scans += critical_delays(
            base, CONTROLLER_KINDS, omegas, jitter_ms=jitter, max_ms=args.max_ms, jobs=args.jobs, progress=True
        )
    print(
        f"Critical total delay [ms]: the pen kept {DELAY_DURATION:g} s at every delay up to it "
        f"(A = {base.controller.reference.amplitude:g} rad; '—': lost without delay; "
        f"'>= {args.max_ms:g}': never lost in the scan)\n"
    )
    print("| controller | jitter | " + " | ".join(f"ω = {w:g}" for w in omegas) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in omegas) + " |")

    def cell(s):
        if s.critical_ms is None:
            return "—"
        return f">= {s.critical_ms:g}" if s.first_lost_ms is None else f"{s.critical_ms:g}"

    for kind in CONTROLLER_KINDS:
        for jitter in (0.0, JITTER_MS):
            row = [s for s in scans if s.kind == kind and s.jitter_ms == jitter]
            label = f"0-{jitter:g} ms" if jitter else "none"
            print(f"| {kind} | {label} | " + " | ".join(cell(s) for s in row) + " |")
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from pen_lab.core.experiments.figures import legend_outside, save_figure

        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        for kind, colour in zip(CONTROLLER_KINDS, ("tab:red", "tab:blue")):
            for jitter, ls, mk in ((0.0, "-", "o"), (JITTER_MS, "--", "s")):
                row = [s for s in scans if s.kind == kind and s.jitter_ms == jitter]
                ys = [-10.0 if s.critical_ms is None else s.critical_ms for s in row]
                ax.plot(
                    omegas,
                    ys,
                    ls=ls,
                    marker=mk,
                    color=colour,
                    label=kind + (f", 0-{jitter:g} ms jitter per channel" if jitter else ""),
                )
                # never lost up to the end of the scan: at least that much (an upward arrow)
                up = [
                    (w, y) for w, y, s in zip(omegas, ys, row) if s.critical_ms is not None and s.first_lost_ms is None
                ]
                if up:
                    ax.plot([w for w, _ in up], [y + 8 for _, y in up], ls="none", marker="^", color=colour, ms=7)
        ax.axhline(100.0, color="k", lw=0.8, ls=":", label="100 ms (study §7.2; issue 9 target)")
        ax.axhline(-10.0, color="0.6", lw=0.6, label="-10 ms: lost without delay")
        ax.plot([], [], ls="none", marker="^", color="0.4", ms=7, label="not lost up to the scan's end (at least)")
        ax.set_xlabel(r"forcing frequency $\omega$ [rad/s]")
        ax.set_ylabel("critical total delay [ms]")
        ax.set_title(
            f"Pen kept {DELAY_DURATION:g} s: largest total sensorimotor delay, half in / half out", fontsize=10
        )
        ax.grid(alpha=0.3)
        legend_outside(ax)
        fig.tight_layout()
        save_figure(fig, args.png, args.formats)
    print(json.dumps({"scans": [s.to_dict() for s in scans]}))


if __name__ == "__main__":
    main()
