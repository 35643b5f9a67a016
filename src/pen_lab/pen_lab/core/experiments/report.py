"""`pen-hand report`: every figure of the study, regenerated, and a claim-by-claim table.

Why this file is over 300 lines: the figure table below and :func:`build_report`, which runs the report's experiments in order (115 lines), are one recipe.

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
This module runs the experiments (the single runs: :mod:`.report_runs`); :mod:`.report_markdown` renders report.md.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pen_lab.core.executor import Backend, as_backend
from pen_lab.core.experiments.claims import score_claims, total
from pen_lab.core.experiments.defaults import (
    BIFURCATION_PERIODS,
    BIFURCATION_SETTLE,
    DURATION,
    OMEGA_MAX,
    OMEGA_MIN,
    OMEGA_STEP,
)
from pen_lab.core.experiments.doubling_band import doubling_readings, strict_total
from pen_lab.core.experiments.figures import (
    ensure_dir,
    figure_paths,
    parse_formats,
    plot_bifurcation,
    plot_frequency_response,
    plot_resonance,
)
from pen_lab.core.experiments.imposed import imposed_point
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.portraits import run_portraits
from pen_lab.core.experiments.report_front import READINGS_SEARCHES
from pen_lab.core.experiments.report_markdown import render_markdown
from pen_lab.core.experiments.report_runs import (
    CONTROLLER_ACTION,
    DROP,
    controller_action_figure,
    drop_figures,
    estimator_readings,
)
from pen_lab.core.experiments.resonance import peak, self_consistent, study_band
from pen_lab.core.experiments.sweep import SweepFolder, config_identity, omega_grid, run_sweep
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec

__all__ = [
    "SWEEP_OMEGAS",
    "BIFURCATION",
    "CONTROLLER_ACTION",
    "DROP",
    "QUICK",
    "SWEEP_LABELS",
    "run_sweeps",
    "drop_figures",
    "estimator_readings",
    "controller_action_figure",
    "build_report",
]

#: the report's experiments
SWEEP_OMEGAS = (OMEGA_MIN, OMEGA_MAX, OMEGA_STEP)
BIFURCATION: dict[str, Any] = {"settle": BIFURCATION_SETTLE, "periods": BIFURCATION_PERIODS}
QUICK: dict[str, Any] = {"omegas": (4.0, 19.0, 58.0), "duration": 1.0, "settle": 0.5, "periods": 8}


def _fresh_sweep_dir(path: Path, spec, cfg) -> None:
    """Remove a generated sweep folder that holds another experiment or configuration."""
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


#: the progress-bar label of each of the report's sweeps, by its folder name under data/
SWEEP_LABELS = {"sweep": "frequency response", "bifurcation": "bifurcation", "imposed": "imposed wrist"}


def report_specs(quick: bool = False) -> dict:
    """The report's three sweeps, by their folder name under ``data/``."""
    omegas = QUICK["omegas"] if quick else omega_grid(*SWEEP_OMEGAS)
    return {
        "sweep": SweepSpec(omegas=omegas, duration=QUICK["duration"] if quick else DURATION),
        "bifurcation": SweepSpec(
            omegas=omegas,
            duration=None,
            settle=QUICK["settle"] if quick else BIFURCATION["settle"],
            periods=QUICK["periods"] if quick else BIFURCATION["periods"],
        ),
        "imposed": SweepSpec(omegas=omegas, duration=QUICK["duration"] if quick else DURATION),
    }


def sweeps_replaced(cfg, out: str | Path, quick: bool = False) -> list[str]:
    """The sweep folders under ``out/data`` a report of ``cfg`` would delete and rerun: each holds another
    experiment or configuration (a full study's, for a ``--quick`` report into the same folder)."""
    h, tree = config_identity(cfg)
    replaced = []
    for name, spec in report_specs(quick).items():
        folder = Path(out) / "data" / name
        if not (folder / "experiment.json").exists():
            continue
        try:
            SweepFolder(folder).check(spec.identity(), h, tree)
        except SweepError:
            replaced.append(str(folder))
    return replaced


def run_sweeps(
    cfg, data: Path, jobs: int | Backend, progress: bool, quick: bool = False, names=("sweep", "bifurcation", "imposed")
):
    """The report's three sweeps: Figure 6.3 (closed loop), the bifurcation
    sweep (settle + periods), and the imposed-wrist diagnostic (``names``: which of them)."""
    specs = {name: spec for name, spec in report_specs(quick).items() if name in names}
    out = {}
    for i, (name, spec) in enumerate(specs.items(), 1):
        folder = data / name
        _fresh_sweep_dir(folder, spec, cfg)
        fn = imposed_point if name == "imposed" else None
        label = f"{SWEEP_LABELS[name]} ({i}/{len(specs)})"
        out[name] = run_sweep(spec, cfg, folder, jobs=jobs, progress=progress, point_fn=fn, plot=False, label=label)
    return out


def report_claims(sw, bif) -> dict:
    """The report's reading of the claims: Figure 6.3's rows, every period reading from the bifurcation run."""
    return score_claims(_rows_with_bifurcation_periods(sw.rows, bif.rows))


def claim_e_readings(sw, bif, total_point: float) -> dict:
    """(e) at 58 rad/s and over 45-58 rad/s in the study's window (Figure 6.3's runs) and the steady one
    (the bifurcation runs, the window the report counts), and the total with (e)'s stricter reading there
    (:mod:`.doubling_band`)."""
    d = sw.spec.duration_at(1.0)
    readings = {
        "study": doubling_readings(sw.rows, f"the study's {d:g} s runs, sections from {sw.spec.settle_at(1.0):g} s"),
        "steady": doubling_readings(
            _rows_with_bifurcation_periods(sw.rows, bif.rows),
            f"{bif.spec.settle:g} s settle + {bif.spec.periods} forcing periods (counted)",
        ),
    }
    return {"claim_e_readings": readings, "total_strict": strict_total(total_point, readings["steady"])}


def _rows_with_bifurcation_periods(sweep_rows, bif_rows):
    """Sweep rows whose period readings (plain, drift-tolerant, ω/2 ratio) all come from the
    longer bifurcation runs: one run's, so that a pen lost there is lost for all three."""
    bif = {r["omega"]: r for r in bif_rows}
    out = []
    for r in sweep_rows:
        r2 = dict(r)
        b = bif.get(r["omega"])
        if b is not None and b.get("period") is not None:
            for key in ("period", "period_drift", "subharmonic_ratio"):
                r2[key] = b.get(key)
        out.append(r2)
    return out


def build_report(
    cfg,
    out: str | Path = "docs/report",
    jobs: int | Backend | None = None,
    progress: bool = False,
    quick: bool = False,
    command: str = "pen-hand report",
    formats: Iterable[str] = ("png",),
) -> Path:
    """Run every experiment and write the figures and report.md into ``out``.

    ``jobs``: local worker processes (default: every core) or a
    :class:`~pen_lab.core.executor.Backend` (a Dask cluster; for ``workers=N``
    wrap the call in :func:`~pen_lab.core.executor.shared_backend` to start one
    local cluster, not one per experiment).  ``formats``: figure formats besides
    the PNG that report.md embeds (``"svg"``, ``"pdf"``)."""
    try:
        jobs = as_backend(jobs)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    formats = parse_formats(formats)
    t0 = time.perf_counter()
    out = ensure_dir(out)
    data = ensure_dir(out / "data")
    sweeps = run_sweeps(cfg, data, jobs, progress, quick)
    sw, bif, imp = sweeps["sweep"], sweeps["bifurcation"], sweeps["imposed"]
    plot_frequency_response(sw, out / "fig_6_3_frequency_response.png", formats=formats)
    plot_bifurcation(
        bif,
        out / "bifurcation.png",
        title=f"Bifurcation diagram: q once per forcing period, {bif.spec.settle:g} s transient "
        f"+ {bif.spec.periods} periods",
        formats=formats,
    )
    plot_frequency_response(
        imp,
        out / "imposed_wrist_response.png",
        title="Section 6.1's simplified system: wrist θ = A sin ωt imposed (diagnostic)",
        formats=formats,
    )
    omega_r = sw.column("omega_r")
    band = study_band()
    plot_resonance(sw, omega_r, band, out / "resonance.png", formats=formats)
    portraits = run_portraits(
        cfg, data, duration=QUICK["duration"] if quick else DURATION, jobs=jobs, formats=formats, progress=progress
    )
    for name in ("fig_6_4_portraits_low.png", "fig_6_5_portraits_high.png", "fig_6_6_q_theta_58.png"):
        for p in figure_paths(data / name, formats):
            os.replace(p, out / p.name)
    drop = drop_figures(cfg, out, duration=0.2 if quick else None, formats=formats)
    readings = estimator_readings(cfg, duration=QUICK["duration"] if quick else DURATION)
    action = controller_action_figure(cfg, out, duration=0.5 if quick else None, formats=formats)

    scores = report_claims(sw, bif)
    imp_scores = score_claims(imp.rows)
    held = ~sw.lost
    wp, qp = peak(sw.omegas, sw.column("q_max"), held)
    wp_all, _ = peak(sw.omegas, sw.column("q_max"))
    crossings = self_consistent(sw.omegas, omega_r)
    deltas = sw.column("mean_penetration")

    def at(w):
        for row in sw.rows:
            if row["omega"] == w:
                return {
                    "omega": w,
                    "delta": row.get("mean_penetration"),
                    "omega_r": row.get("omega_r"),
                    "held": not (row["pen_lost"] or row.get("fault")),
                }
        return None

    res = {
        "study_band": band,
        "peak_held": [wp, qp],
        "peak_any": wp_all,
        "self_consistent": crossings,
        "at_peak": at(wp) if math.isfinite(wp) else None,
        "omega_r_at_19": (at(19.0) or {}).get("omega_r"),
        "table": [at(float(w)) for w in (4, 8, 12, 16, 19, 22, 25) if at(float(w))],
        "mean_penetration_range": [float(np.nanmin(deltas)), float(np.nanmax(deltas))]
        if np.isfinite(deltas).any()
        else None,
        "omega_r_range": [float(np.nanmin(omega_r)), float(np.nanmax(omega_r))] if np.isfinite(omega_r).any() else None,
    }
    calib = _calibration_summary(out)
    summary = {
        "config": cfg.source,
        "command": command,
        "quick": quick,
        "wall_s": time.perf_counter() - t0,
        "claims": {k: {"score": v.score, "verdict": v.verdict, "detail": v.detail} for k, v in scores.items()},
        "claims_imposed_wrist": {
            k: {"score": v.score, "verdict": v.verdict, "detail": v.detail} for k, v in imp_scores.items()
        },
        "total": total(scores),
        "total_imposed_wrist": total(imp_scores),
        "resonance": res,
        "drop": drop,
        "estimator_readings": readings,
        "controller_action": action,
        "bifurcation_window": {"settle_s": bif.spec.settle, "periods": bif.spec.periods},
        "period_classes": {str(r["omega"]): (r.get("period") or {}).get("label") for r in bif.rows},
        "period_classes_drift": {str(r["omega"]): (r.get("period_drift") or {}).get("label") for r in bif.rows},
        "subharmonic_ratio": {str(r["omega"]): r.get("subharmonic_ratio") for r in bif.rows},
        "lost_omegas": [r["omega"] for r in sw.rows if r["pen_lost"] or r.get("fault")],
        "calibration": calib,
        "front": _front_summary(out),
        **{name: _front_summary(out, name) for name in READINGS_SEARCHES},
        "reused_points": sum(x.skipped for x in sweeps.values()),
    }
    summary.update(claim_e_readings(sw, bif, summary["total"]))
    (data / "report.json").write_text(json.dumps(json_safe(summary), indent=1))
    (out / "report.md").write_text(render_markdown(summary, sw, portraits))
    return out


def _front_summary(out: Path, name: str = "front"):
    """``out/NAME/front_summary.json`` (written by ``pen-hand calibrate --export OUT/NAME``), or None."""
    p = out / name / "front_summary.json"
    try:
        return json.loads(p.read_text()) if p.exists() else None
    except (OSError, json.JSONDecodeError):
        return None


def _calibration_summary(out: Path):
    """``out/calibration/summary.json`` (written by ``pen-hand calibrate --export``), or None."""
    p = out / "calibration" / "summary.json"
    if p.exists():
        try:
            return json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            return None
    return None
