#!/usr/bin/env python3
"""Linear loop analysis against the simulation: poles, delay margins, critical delays.

Why this file is over 300 lines: its steps (poles, margins, simulated critical delays, figures) share the same gain sets and runs.

For three gain sets (the study's K_T = 10, D_T = 0; the calibrated defaults;
the soft grasp K_p,δ = 1000 N/m, δ_r = 1.25e-4 m) it prints

1. the linear model (pen_lab.core.linear_model): most unstable pair
   of the ideal loop (reviewer's model: rolling stiffness only) and of the
   default linearisation (Hunt-Crossley normal damping, gravity, Coulomb
   friction as a describing function at V = 20 mm/s), the grasp loop's delay
   margin, and V* (the slip speed below which friction damps the angle loop);
2. the simulated critical total delay (half inbound, half outbound, whole
   10 ms samples, 20 s in-process runs) of the still grasp (A = 0) and of the
   oscillating pen (A = 0.7 rad) at ω = 4, 12, 19, 25, 46, 58 rad/s, against
   the linear prediction made at that ω's simulated operating point (mean
   penetration δ̄ and slip-speed amplitude V of the undelayed run).

Usage:

    PYTHONPATH=... python scripts/loop_analysis.py [--png PATH] [--format png,svg,pdf] [--max-ms 200] [--quick]

Markdown tables on stdout; the last line is JSON of every number.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any


def parse_arguments(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (``--help``, ``--format``), read before the imports below: they take about a
    second (scipy, the kernels), which ``--help`` or a bad option should not wait for."""
    from pen_lab.cli import add_format_arguments

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--png", help="draw poles / margins vs gain and predicted vs simulated critical delay")
    ap.add_argument("--max-ms", type=float, default=200.0, help="cap of the simulated delay scan")
    ap.add_argument("--quick", action="store_true", help="only ω = 19 rad/s (for a smoke test)")
    add_format_arguments(ap)
    return ap.parse_args(argv)


if __name__ == "__main__":
    ARGS = parse_arguments()

import numpy as np  # noqa: E402

from pen_common.core.params import load_config  # noqa: E402
from pen_hand.core.inprocess import run  # noqa: E402
from pen_lab.core.linear_model import (  # noqa: E402
    IDEAL,
    Gains,
    Linearisation,
    LoopCase,
    LoopParameters,
    continuous_poles,
    critical_slip_speed,
    delay_margin,
    discrete_poles,
    eq66_frequency,
    loop_crossovers,
    loop_delay_margin_seconds,
    most_unstable_pair,
    operating_point,
    rolling_stiffness,
    spectral_radius,
)

OMEGAS = (4.0, 12.0, 19.0, 25.0, 46.0, 58.0)
GAIN_SETS = {
    "study (K_T=10, D_T=0)": {"manipulation.stiffness": 10.0, "manipulation.damping": 0.0},
    "calibrated defaults": {},
    "soft grasp (K_pδ=1000, δ_r=1.25e-4)": {"grasp.gain": 1000.0, "grasp.penetration_ref": 1.25e-4},
}
#: linear-only row: the delay-tolerant structure of docs/analysis_draft.md (no q feedback; a
#: low-bandwidth collocated wrist PD, K_θ, D_θ; feed-forward does not change the poles)
CANDIDATE = (
    "candidate (K_pδ=1000, δ_r=2e-4, K_θ=3e-4, D_θ=1e-4, no q feedback)",
    {"grasp.gain": 1000.0, "grasp.penetration_ref": 2e-4, "manipulation.stiffness": 0.0, "manipulation.damping": 0.0},
    {"wrist_stiffness": 3e-4, "wrist_damping": 1e-4},
)
DURATION = 20.0


def _split(n):
    return n // 2, n - n // 2


def _case(P, g, n, lin=None, loop="both"):
    """The loop with a total delay of n samples split as the simulation splits it (:func:`_split`)."""
    din, dout = _split(n)
    return LoopCase(P, g, lin if lin is not None else Linearisation(), loop=loop, delay_in=din, delay_out=dout)


def sim_run(base, n, amplitude=None, omega=None):
    over = {"pen_sensors.delay_samples": _split(n)[0], "pen_sim.hand.command_delay_samples": _split(n)[1]}
    if amplitude is not None:
        over["reference.amplitude"] = amplitude
    if omega is not None:
        over["reference.frequency"] = omega
    return run(base.with_overrides(over), duration=DURATION, record_rate_hz=None)


def operating_figures(tr):
    """δ̄ (mean penetration of active contacts) and V (√2 rms slip speed), second half of the run."""
    t = tr.t
    if len(t) < 4:
        return float("nan"), float("nan")
    sel = t >= 0.5 * t[-1]
    d, v = [], []
    for side in ("upper", "lower"):
        act = tr.truth[f"contact_{side}_active"][sel] > 0
        d.append(tr.truth[f"contact_{side}_penetration"][sel][act])
        v.append(tr.truth[f"contact_{side}_slip_velocity"][sel][act])
    d, v = np.concatenate(d), np.concatenate(v)
    if not len(d):
        return float("nan"), float("nan")
    return float(np.mean(d)), float(math.sqrt(2.0) * np.sqrt(np.mean(v**2)))


def critical_delay(base, n_max, amplitude=None, omega=None, first_run=None):
    """Scan the total delay upward (step 1 to 10 samples, then 2); first n that loses the pen."""
    held = []
    n = 0
    while n <= n_max:
        tr = first_run if (n == 0 and first_run is not None) else sim_run(base, n, amplitude, omega)
        s = tr.summary()
        if s["pen_lost"]:
            return {"first_lost": n, "largest_held": held[-1] if held else -1, "t_lost": s["t_lost"]}
        held.append(n)
        n += 1 if n < 10 else 2
    return {"first_lost": None, "largest_held": held[-1], "t_lost": None}


def one_loop_delay_controller(n_torque, n_grasp):
    """The study controller with an extra command delay on one loop only (whole samples)."""
    import collections

    from pen_common.core.records import Command
    from pen_controller_node.core.controller import ImpedanceController

    class OneLoopDelayed(ImpedanceController):
        def reset(self):
            super().reset()
            self._t = collections.deque([0.0] * n_torque)
            self._f = collections.deque([(0.0, 0.0)] * n_grasp)

        def update(self, perception, estimate, now_ns):
            c = super().update(perception, estimate, now_ns)
            self._t.append(c.wrist_torque)
            self._f.append((c.finger_upper_force, c.finger_lower_force))
            fu, fl = self._f.popleft()
            return Command(self._t.popleft(), fu, fl, now_ns)

    return OneLoopDelayed


def one_loop_scan(cfg, which, n_max=10):
    """First delay (samples) on the torque or the grasp command alone that loses the pen."""
    import pen_hand.core.inprocess as inprocess

    original = inprocess.make_controller
    try:
        for n in range(n_max + 1):
            cls = one_loop_delay_controller(n if which == "torque" else 0, n if which == "grasp" else 0)
            inprocess.make_controller = cls  # the loop builds its controller through this name
            s = inprocess.run(cfg, duration=DURATION, record_rate_hz=None).summary()
            if s["pen_lost"]:
                return n, s["t_lost"]
    finally:
        inprocess.make_controller = original
    return None, None


def _clean(o):
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, (np.integer,)):
        return int(o)
    return o


def linear_prediction(P, g, dbar, V):
    """Predicted first unstable total delay [samples] of grasp, angle and both at (δ̄, V)."""
    lin = Linearisation(slip_speed=V if (V and V > 0 and math.isfinite(V)) else 0.02)
    dm = delay_margin(LoopCase(P, g, lin, dbar if math.isfinite(dbar) else None), max_samples=20)
    return {k: (v.first_unstable if v.first_unstable is not None else None) for k, v in dm.items()}


def fmt_n(n, ts):
    if n is None:
        return "none ≤ cap"
    return f"{n} ({n * ts * 1e3:.0f} ms)"


def main(args: argparse.Namespace) -> None:
    t0 = time.time()
    base0 = load_config()
    P = LoopParameters.from_config(base0)
    ts = P.sample_period
    n_max = int(round(args.max_ms * 1e-3 / ts))
    omegas = (19.0,) if args.quick else OMEGAS
    out: dict[str, Any] = {"linear": {}, "still": {}, "oscillating": {}, "params": P.__dict__, "duration_s": DURATION}

    # ---------------------------------------------------------------- linear table
    print("## Linear model (held grasp, operating point solved; T_s = 10 ms)\n")
    print(
        "| gains | δ̄ [m] | k_c [N m/rad] | eq 6.6 ω_r | ideal pair: ω [rad/s], σ [1/s] | default lin.: ω, σ (discrete, 0 delay) "
        "| grasp margin [samples] (τ cont. [ms]) | grasp crossover ω_c [rad/s], PM [°] "
        "| V* at 0 / 10 / 20 ms [mm/s] | angle margin at V=5 / 20 / 70 mm/s [samples] |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    sets: list[tuple[str, dict, dict]] = [(k, v, {}) for k, v in GAIN_SETS.items()] + [CANDIDATE]
    for name, over, extra in sets:
        cfg = base0.with_overrides(over)
        g = Gains.from_config(cfg, **extra)
        op = operating_point(P, g)
        sp = continuous_poles(LoopCase(P, g, IDEAL, loop="angle"))
        ip = sp[np.argmax(sp.real)]
        f_d, s_d = most_unstable_pair(LoopCase(P, g, loop="angle"))
        dm = delay_margin(LoopCase(P, g), max_samples=40)
        tau = loop_delay_margin_seconds(LoopCase(P, g, loop="grasp"))
        vstar = [critical_slip_speed(_case(P, g, n)) for n in (0, 1, 2)]
        dm5 = delay_margin(LoopCase(P, g, Linearisation(slip_speed=0.005)), max_samples=40)
        dm70 = delay_margin(LoopCase(P, g, Linearisation(slip_speed=0.07)), max_samples=40)
        xo = loop_crossovers(LoopCase(P, g, loop="grasp"))
        rec = {
            "mean_penetration": op.mean_penetration,
            "k_c": rolling_stiffness(P, op.mean_penetration),
            "eq66": eq66_frequency(P, op.mean_penetration),
            "ideal_pair": [abs(ip.imag), ip.real, abs(ip)],
            "default_pair": [f_d, s_d],
            "grasp_margin_samples": dm["grasp"].samples,
            "grasp_first_unstable": dm["grasp"].first_unstable,
            "grasp_tau_s": tau,
            "vstar": vstar,
            "angle_margin_V5mm": dm5["angle"].samples,
            "angle_margin_default": dm["angle"].samples,
            "angle_margin_V70mm": dm70["angle"].samples,
            "grasp_crossovers": xo,
            "angle_crossovers_V20mm": loop_crossovers(LoopCase(P, g, loop="angle")),
        }
        out["linear"][name] = rec
        gm = "∞ (≥ 40)" if dm["grasp"].first_unstable is None else str(dm["grasp"].samples)
        taus = "∞" if not math.isfinite(tau) else f"{tau * 1e3:.1f}"
        xs = ", ".join(f"{wc:.0f}, {math.degrees(pm):.0f}" for wc, pm in xo) or "none (|L| < 1)"

        def am(d):
            return "≥ 40" if d["angle"].first_unstable is None else str(d["angle"].samples)

        print(
            f"| {name} | {op.mean_penetration:.3g} | {rec['k_c']:.3g} | {rec['eq66']:.1f} | "
            f"{abs(ip.imag):.1f} (|s| {abs(ip):.0f}), {ip.real:+.1f} | {f_d:.1f}, {s_d:+.2f} | {gm} ({taus}) | {xs} | "
            + " / ".join(f"{v * 1e3:.2f}" if math.isfinite(v) else "∞" for v in vstar)
            + f" | {am(dm5)} / {am(dm)} / {am(dm70)} |"
        )

    # ---------------------------------------------------------------- still grasp
    print(f"\n## Still grasp (A = 0), simulated critical total delay ({DURATION:.0f} s runs, half in / half out)\n")
    print(
        "| gains | linear grasp loop: first unstable | linear angle loop (V=5 mm/s): first unstable | simulated: first lost | largest held |"
    )
    print("| --- | --- | --- | --- | --- |")
    for name, over in GAIN_SETS.items():
        cfg = base0.with_overrides(over)
        g = Gains.from_config(cfg)
        dm = delay_margin(LoopCase(P, g), max_samples=n_max)
        dm5 = delay_margin(LoopCase(P, g, Linearisation(slip_speed=0.005)), max_samples=n_max)
        sim = critical_delay(cfg, n_max, amplitude=0.0)
        out["still"][name] = {
            "linear_grasp_first_unstable": dm["grasp"].first_unstable,
            "linear_angle_first_unstable_V5mm": dm5["angle"].first_unstable,
            **sim,
        }
        print(
            f"| {name} | {fmt_n(dm['grasp'].first_unstable, ts)} | {fmt_n(dm5['angle'].first_unstable, ts)} | "
            f"{fmt_n(sim['first_lost'], ts)} | {sim['largest_held'] * ts * 1e3:.0f} ms |"
        )

    # ---------------------------------------------------------------- oscillating pen
    print("\n## Oscillating pen (A = 0.7 rad): simulated vs predicted critical total delay\n")
    print(
        "Prediction: linear model at the undelayed run's δ̄ and V (Coulomb describing function); "
        "first unstable total delay of the grasp loop / angle loop / both. Simulation: first total delay "
        "that loses the pen (step 10 ms to 100 ms, then 20 ms).\n"
    )
    print(
        "| gains | ω [rad/s] | δ̄ [m] | V [mm/s] | V* at 0 delay [mm/s] | predicted grasp / angle / both | simulated first lost | largest held |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, over in GAIN_SETS.items():
        cfg = base0.with_overrides({**over, "reference.amplitude": 0.7})
        g = Gains.from_config(cfg)
        rows = []
        for w in omegas:
            tr0 = sim_run(cfg, 0, omega=w)
            dbar, V = operating_figures(tr0)
            pred = linear_prediction(P, g, dbar, V)
            vs = critical_slip_speed(LoopCase(P, g, mean_penetration=dbar if math.isfinite(dbar) else None))
            sim = critical_delay(cfg, n_max, omega=w, first_run=tr0)
            rows.append({"omega": w, "mean_penetration": dbar, "slip_speed": V, "vstar0": vs, "predicted": pred, **sim})
            p = " / ".join("none" if pred[k] is None else str(pred[k]) for k in ("grasp", "angle", "both"))
            print(
                f"| {name} | {w:.0f} | {dbar:.3g} | {V * 1e3:.1f} | {vs * 1e3:.2f} | {p} | "
                f"{fmt_n(sim['first_lost'], ts)} | {sim['largest_held'] * ts * 1e3:.0f} ms |"
            )
            sys.stdout.flush()
        out["oscillating"][name] = rows

    # ---------------------------------------------------------------- which loop limits
    print("\n## Which loop limits the oscillating pen (ω = 19 rad/s, A = 0.7 rad): extra delay on one command only\n")
    print("| gains | first lost, torque (eq 5.10) delayed | first lost, grasp forces (eq 5.3) delayed |")
    print("| --- | --- | --- |")
    out["one_loop"] = {}
    for name in ("calibrated defaults", "soft grasp (K_pδ=1000, δ_r=1.25e-4)"):
        cfg = base0.with_overrides({**GAIN_SETS[name], "reference.amplitude": 0.7, "reference.frequency": 19.0})
        nt, tt = one_loop_scan(cfg, "torque")
        ng, tg = one_loop_scan(cfg, "grasp")
        out["one_loop"][name] = {"torque": [nt, tt], "grasp": [ng, tg]}

        def f(n, t):
            return "none ≤ 100 ms" if n is None else f"{n * ts * 1e3:.0f} ms (at {t:.1f} s)"

        print(f"| {name} | {f(nt, tt)} | {f(ng, tg)} |")

    out["wall_s"] = time.time() - t0
    if args.png:
        written = draw(args.png, P, base0, out, formats=args.formats)
        out["png"] = args.png
        out["figures"] = [str(f) for f in written]
    print(f"\n(wall {out['wall_s']:.0f} s)")
    print(json.dumps(_clean(out), default=str))


def draw(path, P, base0, out, formats=("png",)):
    """The four panels into ``path`` (PNG, plus ``formats``' SVG/PDF beside it); returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pen_lab.core.experiments.figures import legend_outside, parse_formats, save_figure

    formats = parse_formats(formats)
    g0 = Gains.from_config(base0)
    fig, axs = plt.subplots(2, 2, figsize=(15, 8))
    ts = P.sample_period
    # (a) grasp loop: spectral radius vs K_pδ and delay
    kps = np.linspace(200, 4000, 40)
    ax = axs[0, 0]
    for n in (0, 1, 2, 3, 5, 10):
        rho = [spectral_radius(discrete_poles(_case(P, g0.replace(grasp_gain=k), n, loop="grasp"))) for k in kps]
        ax.plot(kps, rho, label=f"total delay {n * 10} ms")
    kn = 1.5 * P.contact_stiffness * math.sqrt(operating_point(P, g0).mean_penetration)
    ax.axhline(1, color="k", lw=0.8, label="|z| = 1: stability limit")
    ax.axvline(kn, color="grey", ls=":", label="contact stiffness a k δ̄^(a-1)")
    ax.set(xlabel="K_p,δ [N/m] (δ_r fixed)", ylabel="max |z| (grasp loop)", title="grasp loop")
    legend_outside(ax)
    # (b) grasp delay margin vs K_pδ
    ax = axs[0, 1]
    dms = [delay_margin(LoopCase(P, g0.replace(grasp_gain=k)), max_samples=25)["grasp"] for k in kps]
    ax.plot(kps, [(d.samples if d.first_unstable is not None else 25) * ts * 1e3 for d in dms], "o-", ms=3)
    ax.set(xlabel="K_p,δ [N/m]", ylabel="linear grasp delay margin [ms] (cap 250)", title="grasp delay margin")
    # (c) angle loop: growth of the pair vs K_T for delays, V = 5 mm/s
    ax = axs[1, 0]
    kts = np.geomspace(3e-4, 3e-2, 30)
    lin = Linearisation(slip_speed=0.005)
    for n in (0, 2, 4, 8):
        gr = [most_unstable_pair(_case(P, g0.replace(stiffness=k), n, lin, loop="angle"))[1] for k in kts]
        ax.semilogx(kts, gr, label=f"total delay {n * 10} ms")
    ax.axhline(0, color="k", lw=0.8, label="growth 0: stability limit")
    ax.axvline(g0.stiffness, color="grey", ls=":", label="calibrated K_T")
    ax.set(
        xlabel="K_T [N m/rad] (D_T calibrated)",
        ylabel="growth of the pair [1/s]",
        title="angle loop, Coulomb DF at V = 5 mm/s",
    )
    legend_outside(ax)
    # (d) predicted vs simulated critical delay
    ax = axs[1, 1]
    mk = {"study (K_T=10, D_T=0)": "x", "calibrated defaults": "o", "soft grasp (K_pδ=1000, δ_r=1.25e-4)": "s"}
    cap = 21
    for name, rows in out["oscillating"].items():
        w = [r["omega"] for r in rows]
        sim = [r["first_lost"] if r["first_lost"] is not None else cap for r in rows]
        pb = [r["predicted"]["both"] if r["predicted"]["both"] is not None else cap for r in rows]
        pg = [r["predicted"]["grasp"] if r["predicted"]["grasp"] is not None else cap for r in rows]
        (line,) = ax.plot(w, np.array(sim) * 10, mk[name] + "-", label=f"simulated: {name}")
        ax.plot(w, np.array(pg) * 10, mk[name] + ":", color=line.get_color(), alpha=0.6)
        ax.plot(w, np.array(pb) * 10, mk[name] + "--", color=line.get_color(), alpha=0.6)
    # one entry per line style for the predictions (the colour and marker say which gains)
    ax.plot([], [], ":", color="0.4", label="predicted, grasp loop (linear)")
    ax.plot([], [], "--", color="0.4", label="predicted, both loops (linear)")
    ax.axhline(cap * 10, color="0.6", lw=0.6, label=f"{cap * 10} ms: none up to {(cap - 1) * 10} ms")
    ax.set(
        xlabel="ω [rad/s]",
        ylabel="first unstable / lost total delay [ms] (210 = none ≤ 200)",
        title="oscillating pen (A = 0.7 rad)",
    )
    legend_outside(ax)
    fig.tight_layout()
    return save_figure(fig, path, formats)


if __name__ == "__main__":
    main(ARGS)
