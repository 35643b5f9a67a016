#!/usr/bin/env python3
"""Why the pen escapes under the collocated wrist servo: the grip's numbers per forcing frequency.

For each cell (ω_w, ζ, μ_s) — the servo T = K (q_r − θ̂) − D θ̂̇, K = J ω_w², D = 2 ζ J ω_w on
the ``collocated-wrist`` set (every other box value nominal) — and each ω, one fresh 5 s
closed loop in process, reduced by :func:`pen_lab.core.experiments.grip_mechanism.grip_quantities`
(over 0.5 s to 0.25 s before the loss, or to the end): whether and when the pen is lost, the
wrist's amplitude and phase against q_r and its acceleration amplitude, the pen's amplitude and
largest spin, the lower fingertip's share of the window sliding and its break-aways, the share
with no fingertip in adhesion ("free") and the axial load averaged over the window while free.

    python scripts/grip_mechanism.py                                   # collocated-wrist, the 19 scoring ω
    python scripts/grip_mechanism.py --cells 29:0.4:1.196,26.1:0.4:1.196,... --omegas 25,27,28,46,50,52

Markdown table on stdout; last line JSON (one entry per cell and ω).
"""

from __future__ import annotations

import argparse
import json
import math

HEAD = (
    "| ω [rad/s] | pen | θ amplitude [rad] | θ phase [deg] | θ̈ amplitude [rad/s²] "
    "| q amplitude [rad] | max q̇ [rad/s] | lower tip sliding | lower tip break-aways "
    "| at them: F_n, m a·u [mN], upper apart | upper tip apart "
    "| free | free axial load [mN] |"
)


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * v:.0f} %"


def _at(tip: dict) -> str:
    if not tip["breakaways"]:
        return "-"
    f, a = 1e3 * tip["breakaway_normal_force"], 1e3 * tip["breakaway_axial_inertia"]
    return f"{f:.0f}, {a:.0f}, {_pct(tip['breakaway_other_apart'])}"


def line(r: dict) -> str:
    low, up = r["tips"]["lower"], r["tips"]["upper"]
    pen = "held" if not r["pen_lost"] else f"lost {r['t_lost']:.2f} s"
    return (
        f"| {r['omega']:g} | {pen} | {r['theta_amplitude']:.2f} | "
        f"{math.degrees(r['theta_phase']):.0f} | {r['theta_accel_amplitude']:.0f} | {r['q_amplitude']:.2f} | "
        f"{r['pen_rate_max']:.1f} | {_pct(low['slide_fraction'])} | {low['breakaways']} | {_at(low)} | "
        f"{_pct(up['apart_fraction'])} | {_pct(r['free_fraction'])} | {1e3 * r['free_axial_load']:.2f} |"
    )


ESCAPE = (28.0, 32.0, 36.0, 40.0, 44.0)
HELD_AGAIN = (46.0, 50.0, 52.0, 55.0, 58.0)
CHANGE_HEAD = (
    "| change | lower tip sliding at 25 | lost in 28-44 | lost in 46-58 | free axial load 28-44 [mN] "
    "| free axial load 46-58 [mN] | largest held, smallest lost [mN] |"
)


def changes(cand):
    """(label, candidate): the set itself and each of its ±10 % single-parameter changes (the robust stage's)."""
    from pen_lab.core.experiments.front_space import Candidate

    out = [("none", cand)]
    for d in cand.dims():
        for factor in (0.9, 1.1):
            values = dict(cand.values) | {d.name: cand.value(d) * factor}
            out.append(
                (
                    f"{d.symbol} x{factor:g}",
                    Candidate(f"{cand.id}:{d.name}x{factor:g}", cand.kind, values, cand.reading),
                )
            )
    return out


def change_line(label: str, rs: dict) -> str:
    """One change's row: where the pen is lost and the free axial load, per band (means over the band's ω)."""

    def band(ws):
        return [rs[w] for w in ws]

    def lost(ws):
        return ", ".join(f"{r['omega']:g}" for r in band(ws) if r["pen_lost"]) or "none"

    def load(ws):
        return f"{1e3 * sum(r['free_axial_load'] for r in band(ws)) / len(ws):.2f}"

    every = [rs[w] for w in (*ESCAPE, *HELD_AGAIN)]
    held = [r["free_axial_load"] for r in every if not r["pen_lost"] and r["omega"] >= ESCAPE[0]]
    gone = [r["free_axial_load"] for r in every if r["pen_lost"]]
    edge = f"{1e3 * max(held):.2f}, " if held else "-, "
    edge += f"{1e3 * min(gone):.2f}" if gone else "-"
    return (
        f"| {label} | {_pct(rs[25.0]['tips']['lower']['slide_fraction'])} | {lost(ESCAPE)} | {lost(HELD_AGAIN)} | "
        f"{load(ESCAPE)} | {load(HELD_AGAIN)} | {edge} |"
    )


def main(argv=None) -> int:
    from pen_lab.core.experiments.claims import SCORE_OMEGAS
    from pen_lab.core.experiments.front_space import COLLOCATED_WRIST_VALUES

    mu0 = COLLOCATED_WRIST_VALUES["mu_static"]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default=f"29:0.4:{mu0!r}", help="'ω_w:ζ:μ_s,...' (default: collocated-wrist)")
    ap.add_argument("--omegas", default=",".join(f"{w:g}" for w in SCORE_OMEGAS), help="forcing frequencies [rad/s]")
    ap.add_argument(
        "--changes",
        action="store_true",
        help="instead: collocated-wrist and each of its 20 single-parameter ±10 %% changes at 25 rad/s and "
        "the scoring ω of 28-58, one row per change",
    )
    args = ap.parse_args(argv)
    from pen_common.core.params import load_config
    from pen_lab.core.experiments.front_space import collocated_wrist_candidate
    from pen_lab.core.experiments.grip_mechanism import grip_quantities
    from pen_lab.core.experiments.jsonio import json_safe
    from pen_lab.core.experiments.servo_grid import grid_candidate

    base = load_config()
    out = []
    if args.changes:
        print(CHANGE_HEAD)
        print("| --- |" + " --- |" * (CHANGE_HEAD.count("|") - 2))
        for label, cand in changes(collocated_wrist_candidate()):
            cfg = base.with_overrides(cand.overrides())
            rs = {w: grip_quantities(cfg, w) for w in (25.0, *ESCAPE, *HELD_AGAIN)}
            print(change_line(label, rs), flush=True)
            out.append(
                {"change": label}
                | {
                    f"{w:g}": {k: r[k] for k in ("pen_lost", "t_lost", "free_fraction", "free_axial_load")}
                    for w, r in rs.items()
                }
            )
        print(json.dumps(json_safe(out)))
        return 0
    cells = [tuple(float(v) for v in c.split(":")) for c in args.cells.split(",")]
    omegas = [float(v) for v in args.omegas.split(",")]
    for w, z, m in cells:
        # the grid's set of (ω_w, ζ, μ_s) (scripts/servo_grid.py): (29, 0.4, 1.196) is collocated-wrist
        cfg = base.with_overrides(grid_candidate(w, z, m).overrides())
        print(f"ω_w = {w:g} rad/s, ζ = {z:g}, μ_s = {m:.4g}")
        print()
        print(HEAD)
        print("| --- |" + " --- |" * (HEAD.count("|") - 2))
        for om in omegas:
            r = grip_quantities(cfg, om)
            print(line(r), flush=True)
            r.pop("wall_s")
            out.append({"omega_w": w, "zeta": z, "mu_s": m} | r)
        print()
    print(json.dumps(json_safe(out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
