"""`pen-hand report`: every figure of the study, regenerated, and a claim-by-claim table.

Into one folder (default docs/report):

==================================  ==============================================
fig_4_3_estimator_accel.png         estimated vs true q̈ in the section 4.3 drop
fig_4_4_estimator_position.png      estimated vs true pen position, and the error
fig_5_1_controller_action.png       T, F, F' at A = 0.7 rad, ω = 19 rad/s
fig_6_3_frequency_response.png      q_max, θ_max vs ω, crosses where the pen escaped
fig_6_4_portraits_low.png           q–q̇ at 4, 12, 20 rad/s over 4π/ω
fig_6_5_portraits_high.png          q–q̇ at 46, 52, 58 rad/s over 4π/ω
fig_6_6_q_theta_58.png              q–θ at 58 rad/s over 12π/ω
bifurcation.png                     Poincaré section of q against ω, by period class
resonance.png                       eq 6.6 at the simulated mean penetration vs the q_max peak
imposed_wrist_response.png          section 6.1's simplified system (wrist motion imposed)
report.md                           the table: each claim, our result, verdict, why
data/                               the sweeps' folders (resumable), portraits.json, report.json
==================================  ==============================================

Sweeps are kept in data/ and resumed on a rerun with the same configuration;
a data folder left by another configuration is replaced (it is generated).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np

from pen_hand.core.experiments.claims import CLAIMS, score_claims, total

#: the report's experiments
SWEEP_OMEGAS = (1.0, 60.0, 1.0)
BIFURCATION = {"settle": 3.0, "periods": 30}
CONTROLLER_ACTION = {"omega": 19.0, "amplitude": 0.7, "duration": 2.0}
DROP = {"gap": 0.016, "offset": 0.02, "duration": 0.5}
QUICK = {"omegas": (4.0, 19.0, 58.0), "duration": 1.0, "settle": 0.5, "periods": 8}


def _fresh_sweep_dir(path: Path, spec, cfg) -> None:
    """Remove a generated sweep folder that holds another experiment or configuration."""
    from pen_hand.core.experiments.sweep import SweepError, SweepFolder, config_identity

    if not path.exists():
        return
    h, tree = config_identity(cfg)
    try:
        SweepFolder(path).prepare(spec.identity(), h, tree)
    except SweepError:
        if (path / "experiment.json").exists():
            shutil.rmtree(path)
        else:
            raise


def run_sweeps(cfg, data: Path, jobs: int, progress: bool, quick: bool = False):
    """The report's three sweeps: Figure 6.3 (closed loop), the bifurcation
    sweep (settle + periods), and the imposed-wrist diagnostic."""
    from pen_hand.core.experiments.imposed import imposed_point
    from pen_hand.core.experiments.sweep import SweepSpec, omega_grid, run_sweep

    omegas = QUICK["omegas"] if quick else omega_grid(*SWEEP_OMEGAS)
    specs = {
        "sweep": SweepSpec(omegas=omegas, duration=QUICK["duration"] if quick else 5.0),
        "bifurcation": SweepSpec(omegas=omegas, duration=None,
                                 settle=QUICK["settle"] if quick else BIFURCATION["settle"],
                                 periods=QUICK["periods"] if quick else BIFURCATION["periods"]),
        "imposed": SweepSpec(omegas=omegas, duration=QUICK["duration"] if quick else 5.0),
    }
    out = {}
    for name, spec in specs.items():
        folder = data / name
        _fresh_sweep_dir(folder, spec, cfg)
        fn = imposed_point if name == "imposed" else None
        out[name] = run_sweep(spec, cfg, folder, jobs=jobs, progress=progress, point_fn=fn, plot=False)
    return out


def drop_figures(cfg, out: Path, duration: float | None = None) -> dict:
    """Figures 4.3-4.4: the section 4.3 drop through sensors and estimator (hand locked)."""
    from pen_hand.core.inprocess import run
    from pen_sim_node.core.drop import drop_config

    from pen_hand.core.experiments.figures import plot_estimator_accel, plot_estimator_position
    from pen_hand.core.experiments.traces import fine_of

    dcfg = drop_config(DROP["gap"], DROP["offset"], base=cfg)
    d = duration or DROP["duration"]
    traj = run(dcfg, duration=d, record_rate_hz=10000.0)
    f = fine_of(traj)
    contact = f.active_upper | f.active_lower
    t_contact = float(f.t[np.argmax(contact)]) if contact.any() else None
    t_upper = float(f.t[np.argmax(f.active_upper)]) if f.active_upper.any() else None
    t_lower = float(f.t[np.argmax(f.active_lower)]) if f.active_lower.any() else None
    events = [(t_lower, "lower finger contact"), (t_upper, "upper finger contact")]
    accel_true = np.gradient(f.q_rate, f.t) if f.t.size > 2 else f.q_rate * 0
    est = traj.estimate
    plot_estimator_accel(f.t, accel_true, traj.t, est["accel"], events, out / "fig_4_3_estimator_accel.png")
    plot_estimator_position(f.t, f.x, f.y, traj.t, est["x"], est["y"], events,
                            out / "fig_4_4_estimator_position.png")
    # error after first contact, at the sample times
    after = traj.t >= (t_contact or 0.0)
    ex = est["x"] - np.interp(traj.t, f.t, f.x)
    ey = est["y"] - np.interp(traj.t, f.t, f.y)
    eq = est["angle"] - np.interp(traj.t, f.t, f.q)
    s = traj.summary()
    return {"t_first_contact": t_contact, "t_contact_lower": t_lower, "t_contact_upper": t_upper,
            "pen_lost": s["pen_lost"],
            "max_position_error_mm": float(np.max(np.hypot(ex, ey)[after]) * 1e3) if after.any() else None,
            "final_position_error_mm": float(np.hypot(ex[-1], ey[-1]) * 1e3),
            "max_angle_error_rad": float(np.max(np.abs(eq[after]))) if after.any() else None}


def controller_action_figure(cfg, out: Path, duration: float | None = None) -> dict:
    """Figure 5.1: T, F = F_1 + F_2, F' at A = 0.7 rad, ω = 19 rad/s."""
    from pen_hand.core.inprocess import run

    from pen_hand.core.experiments.figures import plot_controller_action
    from pen_hand.core.experiments.sweep import SweepSpec, point_config

    c = CONTROLLER_ACTION
    d = duration or c["duration"]
    spec = SweepSpec(omegas=(c["omega"],), amplitude=c["amplitude"], duration=d)
    traj = run(point_config(cfg, spec, c["omega"]), duration=d, record_rate_hz=None)
    tr = traj.truth
    title = (f"Fig 5.1: controller action, A = {c['amplitude']:g} rad, ω = {c['omega']:g} rad/s"
             + (f" (pen lost at {traj.t_lost:.2f} s)" if traj.pen_lost else ""))
    plot_controller_action(traj.t, traj.command["wrist_torque"], tr["finger_upper_force"],
                           tr["finger_lower_force"], out / "fig_5_1_controller_action.png", title)
    return {"torque_peak": float(np.max(np.abs(traj.command["wrist_torque"]))),
            "force_upper_range": [float(np.min(tr["finger_upper_force"])), float(np.max(tr["finger_upper_force"]))],
            "pen_lost": traj.pen_lost, "t_lost": traj.t_lost}


def _rows_with_bifurcation_periods(sweep_rows, bif_rows):
    """Sweep rows whose period class comes from the longer bifurcation runs."""
    per = {r["omega"]: r.get("period") for r in bif_rows}
    out = []
    for r in sweep_rows:
        r2 = dict(r)
        if r["omega"] in per and per[r["omega"]] is not None:
            r2["period"] = per[r["omega"]]
        out.append(r2)
    return out


def build_report(cfg, out: str | Path = "docs/report", jobs: int | None = None, progress: bool = False,
                 quick: bool = False, command: str = "pen-hand report") -> Path:
    """Run every experiment and write the figures and report.md into ``out``."""
    from pen_hand.core.experiments.figures import ensure_dir, plot_bifurcation, plot_frequency_response, plot_resonance
    from pen_hand.core.experiments.portraits import run_portraits
    from pen_hand.core.experiments.resonance import peak, self_consistent, study_band
    from pen_hand.core.experiments.sweep import SweepError

    if jobs is None:
        jobs = os.cpu_count() or 1
    if not (isinstance(jobs, int) and jobs >= 1):
        raise SweepError(f"--jobs = {jobs!r}: allowed: an integer >= 1")
    t0 = time.perf_counter()
    out = ensure_dir(out)
    data = ensure_dir(out / "data")
    sweeps = run_sweeps(cfg, data, jobs, progress, quick)
    sw, bif, imp = sweeps["sweep"], sweeps["bifurcation"], sweeps["imposed"]
    plot_frequency_response(sw, out / "fig_6_3_frequency_response.png")
    plot_bifurcation(bif, out / "bifurcation.png",
                     title=f"Bifurcation diagram: q once per forcing period, {bif.spec.settle:g} s transient "
                           f"+ {bif.spec.periods} periods")
    plot_frequency_response(imp, out / "imposed_wrist_response.png",
                            title="Section 6.1's simplified system: wrist θ = A sin ωt imposed (diagnostic)")
    omega_r = sw.column("omega_r")
    band = study_band()
    plot_resonance(sw, omega_r, band, out / "resonance.png")
    portraits = run_portraits(cfg, data, duration=QUICK["duration"] if quick else 5.0, jobs=jobs)
    for name in ("fig_6_4_portraits_low.png", "fig_6_5_portraits_high.png", "fig_6_6_q_theta_58.png"):
        os.replace(data / name, out / name)
    drop = drop_figures(cfg, out, duration=0.2 if quick else None)
    action = controller_action_figure(cfg, out, duration=0.5 if quick else None)

    rows = _rows_with_bifurcation_periods(sw.rows, bif.rows)
    scores = score_claims(rows)
    imp_scores = score_claims(imp.rows)
    held = ~sw.lost
    wp, qp = peak(sw.omegas, sw.column("q_max"), held)
    wp_all, _ = peak(sw.omegas, sw.column("q_max"))
    crossings = self_consistent(sw.omegas, omega_r)
    deltas = sw.column("mean_penetration")
    def at(w):
        for row in sw.rows:
            if row["omega"] == w:
                return {"omega": w, "delta": row.get("mean_penetration"), "omega_r": row.get("omega_r"),
                        "held": not (row["pen_lost"] or row.get("fault"))}
        return None
    res = {
        "study_band": band, "peak_held": [wp, qp], "peak_any": wp_all, "self_consistent": crossings,
        "at_peak": at(wp) if math.isfinite(wp) else None,
        "omega_r_at_19": (at(19.0) or {}).get("omega_r"),
        "table": [at(float(w)) for w in (4, 8, 12, 16, 19, 22, 25) if at(float(w))],
        "mean_penetration_range": [float(np.nanmin(deltas)), float(np.nanmax(deltas))] if np.isfinite(deltas).any() else None,
        "omega_r_range": [float(np.nanmin(omega_r)), float(np.nanmax(omega_r))] if np.isfinite(omega_r).any() else None,
    }
    calib = _calibration_summary(out)
    summary = {
        "config": cfg.source, "command": command, "quick": quick, "wall_s": time.perf_counter() - t0,
        "claims": {k: {"score": v.score, "verdict": v.verdict, "detail": v.detail} for k, v in scores.items()},
        "claims_imposed_wrist": {k: {"score": v.score, "verdict": v.verdict, "detail": v.detail}
                                 for k, v in imp_scores.items()},
        "total": total(scores), "total_imposed_wrist": total(imp_scores),
        "resonance": res, "drop": drop, "controller_action": action,
        "period_classes": {str(r["omega"]): (r.get("period") or {}).get("label") for r in bif.rows},
        "lost_omegas": [r["omega"] for r in sw.rows if r["pen_lost"] or r.get("fault")],
        "calibration": calib,
        "reused_points": sum(x.skipped for x in sweeps.values()),
    }
    from pen_hand.core.experiments.sweep import _clean
    (data / "report.json").write_text(json.dumps(_clean(summary), indent=1))
    (out / "report.md").write_text(render_markdown(summary, sw, bif, portraits, cfg))
    return out


def _calibration_summary(out: Path):
    p = out / "calibration" / "summary.json"
    if p.exists():
        try:
            return json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            return None
    return None


STUDY_TEXT = {
    "a": "§6.2: \"At frequencies of 4 to 25 rad/s the pen begins to oscillate\" (q_max above θ_max in Fig 6.3)",
    "b": "§6.1-6.2: q_max is largest \"at around 19 rad/s, found to be the resonant frequency\"; eq 6.6 gives 18.3-22.7 rad/s",
    "c": "§6.2: \"At frequencies larger than 25 rad/s, the system becomes unstable\" (black crosses)",
    "d": "§6.2: \"at frequencies of about 45 rad/s, the system becomes stable once again. However, θ_max > q_max\"",
    "e": "§6.3: \"period doubling is clearly present\" at 58 rad/s (Figs 6.5-6.6)",
    "f": "§6.3: \"the parametric plot has a square shape through all three frequencies\" (4, 12, 20 rad/s, Fig 6.4)",
}


def _why(key: str, sc, summary: dict) -> str:
    """Why a claim reproduces or not, from the numbers of this run."""
    lost = summary["lost_omegas"]
    v = sc.verdict
    r = summary["resonance"]
    classes = summary.get("period_classes", {})
    if key == "a":
        if v == "reproduced":
            return "the pen turns further than the wrist through the band: it rolls on the fingertips"
        return ("where the pen is held it turns about as far as the wrist or less; "
                + (f"lost at {len([w for w in lost if 4 <= w <= 25])} of the band's frequencies" if lost else "")
                ).strip("; ")
    if key == "b":
        at = r.get("at_peak") or {}
        txt = (f"eq 6.6 at the simulated mean penetration gives ω_r = {_f(at.get('omega_r'))} rad/s at the peak "
               f"(δ̄ = {_f(at.get('delta'))} m) and {_f(r.get('omega_r_at_19'))} rad/s at 19 rad/s")
        if v != "reproduced":
            txt += "; the closed loop's own mode (wrist torque through the rolling contact) sets the peak"
        return txt
    if key == "c":
        band = [w for w in lost if 25 < w < 45]
        return (f"lost at {_ranges(band)} rad/s: the pen is thrown out along its axis or loses contact"
                if band else "the pen stays in the grasp above 25 rad/s")
    if key == "d":
        band = [w for w in lost if 45 <= w <= 58]
        held = [float(w) for w in range(46, 59) if float(w) not in lost]
        return ((f"held at {_ranges(held)} rad/s with the pen lagging the wrist" if held else "")
                + (f"; lost again at {_ranges(band)} rad/s" if band else "")).strip("; ")
    if key == "e":
        p58 = classes.get("58.0", classes.get("58", "?"))
        doubling = [float(w) for w, c in classes.items() if c == "period-2"]
        higher = [float(w) for w, c in classes.items() if c and c.startswith("period-") and c not in ("period-1", "period-2")]
        return (f"Poincaré section (3 s transient + 30 periods): {p58} at 58 rad/s"
                + (f"; period-2 at {_ranges(doubling)}" if doubling else "")
                + (f"; longer periods at {_ranges(higher)}" if higher else ""))
    if key == "f":
        return ("squareness = loop area / bounding box over one forcing period (a sinusoid gives 0.79); "
                "the threshold 0.85 is ours")
    return ""


def render_markdown(summary: dict, sw, bif, portraits, cfg) -> str:
    """report.md: figures, the claims table, resonance and estimator numbers."""
    L = []
    L.append("# The study's experiments, rerun\n")
    L.append(f"Generated by `{summary['command']}` from `{_rel(summary['config'])}` "
             f"({summary['wall_s']:.0f} s wall, {summary.get('reused_points', 0)} sweep points reused from data/"
             f"{', QUICK mode: not the full experiments' if summary['quick'] else ''}). "
             "Every figure here comes from that one command; the discussion is in docs/model.md, "
             "\"Experiments and calibration\".\n")
    L.append("## Claims of the study against this simulation\n")
    L.append("Scores in [0, 1] (`pen_hand/experiments/claims.py`); reproduced >= 0.75, partly >= 0.25. "
             "The closed loop is the study's (eqs 4.1-4.18 estimator, eqs 5.1-5.10 controller); the last "
             "column is section 6.1's simplified system with the wrist's motion imposed (a diagnostic).\n")
    L.append("| claim | the study | this simulation | verdict | why | imposed wrist |")
    L.append("| --- | --- | --- | --- | --- | --- |")
    for k, text in CLAIMS.items():
        c = summary["claims"][k]
        ci = summary["claims_imposed_wrist"][k]
        sc = type("S", (), {"verdict": c["verdict"]})
        L.append(f"| ({k}) {text} | {STUDY_TEXT[k]} | {c['detail']} | **{c['verdict']}** ({_f(c['score'])}) | "
                 f"{_why(k, sc, summary)} | {ci['verdict']} ({_f(ci['score'])}) |")
    L.append(f"\nTotal: **{summary['total']:.2f} / 6** (imposed wrist: {summary['total_imposed_wrist']:.2f} / 6).\n")
    r = summary["resonance"]
    L.append("## Resonance (eq 6.6)\n")
    L.append(f"- Study: δ = 6e-5 .. 8e-5 m gives ω_r = {r['study_band'][0]:.1f} .. {r['study_band'][1]:.1f} rad/s "
             "(recomputed here from eq 6.6 with d = 8.89 mm, w = 8 mm, K = 2e5, a = 1.5, I_z,p of Table 1).")
    if r.get("mean_penetration_range"):
        L.append(f"- Simulated mean penetration over the sweep: {r['mean_penetration_range'][0]:.3g} .. "
                 f"{r['mean_penetration_range'][1]:.3g} m, so eq 6.6 gives {r['omega_r_range'][0]:.1f} .. "
                 f"{r['omega_r_range'][1]:.1f} rad/s.")
    if r.get("table"):
        L.append("- Per frequency (5 s runs; δ̄ = mean penetration of the active contacts after 2.5 s):\n")
        L.append("  | ω [rad/s] | held | δ̄ [m] | eq 6.6 ω_r [rad/s] |")
        L.append("  | --- | --- | --- | --- |")
        for row in r["table"]:
            L.append(f"  | {row['omega']:g} | {'yes' if row['held'] else 'no'} | {_f(row['delta'])} | {_f(row['omega_r'])} |")
        L.append("")
    L.append(f"- Simulated q_max peak among held points: {_f(r['peak_held'][0])} rad/s "
             f"(q_max = {_f(r['peak_held'][1])} rad); over all points: {_f(r['peak_any'])} rad/s.")
    if r.get("self_consistent"):
        L.append("- ω_r(δ̄(ω)) = ω at " + ", ".join(f"{w:.1f}" for w in r["self_consistent"]) + " rad/s.")
    L.append("\n![resonance](resonance.png)\n")
    L.append("## Frequency response (Fig 6.3)\n")
    L.append("`pen-hand sweep` (A = 0.7 rad, ω = 1..60 rad/s step 1, 5 s each).\n")
    L.append("![Figure 6.3](fig_6_3_frequency_response.png)\n")
    lost = summary["lost_omegas"]
    L.append(f"Pen lost at {len(lost)} of {len(sw.rows)} frequencies"
             + (": " + _ranges(lost) if lost else "") + ".\n")
    L.append("## Period detection (Poincaré section) and bifurcation diagram\n")
    L.append("Each frequency is sampled once per forcing period after a 3 s transient, over 30 periods; a "
             "period p fits when every sample returns within 5 % of the signal's range after p samples "
             "(`pen_hand/experiments/period.py`).\n")
    classes = {}
    for w, lab in summary["period_classes"].items():
        classes.setdefault(lab or "?", []).append(float(w))
    L.append("| class | frequencies [rad/s] |")
    L.append("| --- | --- |")
    for lab, ws in sorted(classes.items()):
        L.append(f"| {lab} | {_ranges(ws)} |")
    L.append("\n![bifurcation](bifurcation.png)\n")
    L.append("## Phase portraits (Figs 6.4-6.6)\n")
    L.append("`pen-hand portraits` (last 4π/ω of a 5 s run; q–θ over the last 12π/ω).\n")
    L.append("| ω [rad/s] | held | squareness |")
    L.append("| --- | --- | --- |")
    for w, d in sorted(portraits.items()):
        L.append(f"| {w:g} | {'no' if d['lost'] else 'yes'} | {_f(d['squareness'])} |")
    L.append("\n![Figure 6.4](fig_6_4_portraits_low.png) ![Figure 6.5](fig_6_5_portraits_high.png)\n")
    L.append("![Figure 6.6](fig_6_6_q_theta_58.png)\n")
    L.append("## Estimator validation (Figs 4.3-4.4) and controller action (Fig 5.1)\n")
    d = summary["drop"]
    L.append(f"Drop exercise of section 4.3 (hand locked, fingertip surfaces 16 mm apart, pen at x = 20 mm): "
             f"first contact with the lower finger at {_f(d.get('t_contact_lower') and d['t_contact_lower'] * 1e3)} ms, "
             f"with the upper finger at {_f(d.get('t_contact_upper') and d['t_contact_upper'] * 1e3)} ms "
             f"(study: the pen meets the upper finger at about 110 ms); "
             f"largest position error after contact {_f(d['max_position_error_mm'])} mm, at the end "
             f"{_f(d['final_position_error_mm'])} mm; largest angle error {_f(d['max_angle_error_rad'])} rad.\n")
    L.append("![Figure 4.3](fig_4_3_estimator_accel.png)\n\n![Figure 4.4](fig_4_4_estimator_position.png)\n")
    a = summary["controller_action"]
    L.append(f"Controller action at A = 0.7 rad, ω = 19 rad/s: peak |T| = {a['torque_peak']:.3g} N m"
             + (f"; pen lost at {a['t_lost']:.2f} s" if a["pen_lost"] else "") + ".\n")
    L.append("![Figure 5.1](fig_5_1_controller_action.png)\n")
    L.append("## Section 6.1's simplified system (wrist motion imposed)\n")
    L.append("The wrist follows θ = A sin ωt through a stiff servo; the fingers hold the pen by eq 5.3 on the true "
             "penetration; no estimator, no eq 5.10 (`pen_hand/experiments/imposed.py`).  It shows what the "
             "plant does by itself, apart from the controller.\n")
    L.append("![imposed wrist](imposed_wrist_response.png)\n")
    cal = summary.get("calibration")
    if cal:
        L.append("## Calibration\n")
        adm = sum(1 for r in cal.get("validated_ranking", []) if r.get("admissible"))
        L.append(f"Search: `{cal.get('command', '?')}`; {cal.get('evaluated', '?')} parameter sets evaluated on the "
                 f"scoring grid, {cal.get('validated', '?')} on the full grid, {adm} of them admissible (docs/model.md, "
                 f"\"[A-calibrated]\"); the best admissible set, `{cal.get('best_id')}`, scores "
                 f"{_f(cal.get('best_total'))} / 6 on the full grid and is the default config "
                 "([A-calibrated] in config/pen_hand.yaml).\n")
        if cal.get("params"):
            L.append("| parameter | value |")
            L.append("| --- | --- |")
            for k, v in cal["params"].items():
                L.append(f"| `{k}` | {v:.4g} |")
            L.append("")
    return "\n".join(L) + "\n"


def _rel(path: str) -> str:
    """A path relative to the repository when inside it (report.md is committed)."""
    try:
        root = Path(__file__).resolve().parents[5]
        return str(Path(path).resolve().relative_to(root))
    except (ValueError, OSError):
        return str(path)


def _f(v) -> str:
    if v is None:
        return "n/a"
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.3g}"


def _ranges(ws) -> str:
    """[1, 2, 3, 5, 7, 8] -> '1-3, 5, 7-8' (1 rad/s steps)."""
    ws = sorted(float(w) for w in ws)
    if not ws:
        return ""
    parts = []
    start = prev = ws[0]
    for w in ws[1:] + [None]:
        if w is not None and abs(w - prev - 1.0) < 1e-9:
            prev = w
            continue
        parts.append(f"{start:g}" if start == prev else f"{start:g}-{prev:g}")
        if w is not None:
            start = prev = w
    return ", ".join(parts)
