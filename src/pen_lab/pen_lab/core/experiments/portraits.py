"""Phase portraits of study section 6.3 (Figures 6.4-6.6).

* Figure 6.4: q against q̇ at 4, 12 and 20 rad/s, each over 4π/ω (two forcing
  cycles) after transients;
* Figure 6.5: the same at 46, 52 and 58 rad/s;
* Figure 6.6: q against θ at 58 rad/s over 12π/ω (six forcing cycles).

"After transients" is the end of the run (5 s, as the sweep of Figure 6.3:
:data:`.defaults.DURATION`),
read from the high-rate plant record.  A run whose pen escaped is drawn over
its last window before the loss and labelled so.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pen_hand.core.inprocess import run
from pen_lab.core.executor import Backend, as_backend, executor
from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION, PORTRAIT_RECORD_RATE_HZ
from pen_lab.core.experiments.figures import (
    FIGURE_FORMATS,
    ensure_dir,
    parse_formats,
    plot_phase_portraits,
    plot_q_theta,
)
from pen_lab.core.experiments.jsonio import json_safe
from pen_lab.core.experiments.shapes import squareness, window
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec, point_config
from pen_lab.core.experiments.traces import fine_of

__all__ = [
    "LOW_OMEGAS",
    "HIGH_OMEGAS",
    "Q_THETA_OMEGA",
    "PORTRAIT_CYCLES",
    "Q_THETA_CYCLES",
    "PORTRAIT_FIGURES",
    "check_portraits_folder",
    "portrait_data",
    "run_portrait",
    "run_portraits",
    "portrait_summary",
]

LOW_OMEGAS = (4.0, 12.0, 20.0)  # Figure 6.4
HIGH_OMEGAS = (46.0, 52.0, 58.0)  # Figure 6.5
Q_THETA_OMEGA = 58.0  # Figure 6.6
PORTRAIT_CYCLES = 2  # 4π/ω
Q_THETA_CYCLES = 6  # 12π/ω
#: the figures :func:`run_portraits` writes (without the extension: .png, and .svg/.pdf as asked)
PORTRAIT_FIGURES = ("fig_6_4_portraits_low", "fig_6_5_portraits_high", "fig_6_6_q_theta_58")


def check_portraits_folder(out: str | Path) -> None:
    """Refuse an output folder that holds anything but portraits (before anything runs).

    ``out`` may be missing, empty, or hold only what :func:`run_portraits` writes
    (an earlier run's, which is then redrawn: portraits are not resumable, every run
    is recomputed).  Anything else in it is never overwritten.

    Raises
    ------
    SweepError
        (a ``ValueError``: exit 2) ``out`` is a file, or a folder holding other files.
    """
    p = Path(out)
    if not p.exists():
        return
    if not p.is_dir():
        raise SweepError(f"output '{p}' exists and is not a folder")
    ours = {"portraits.json"} | {f"{name}.{ext}" for name in PORTRAIT_FIGURES for ext in FIGURE_FORMATS}
    other = sorted(c.name for c in p.iterdir() if c.name not in ours)
    if other:
        shown = ", ".join(other[:3]) + (", ..." if len(other) > 3 else "")
        raise SweepError(
            f"output folder '{p}' is not empty and holds more than portraits ({shown}); "
            "it is not overwritten: use another --out (a new or empty folder, or an earlier portraits folder)"
        )


def portrait_data(traj, omega: float, cycles: int = PORTRAIT_CYCLES, q_theta_cycles: int = Q_THETA_CYCLES) -> dict:
    """Windows of one run for the portraits: the last ``cycles`` and
    ``q_theta_cycles`` forcing periods of q, q̇, θ, with the loop's squareness
    over the last period."""
    f = fine_of(traj)
    s = traj.summary()
    lost = bool(s.get("pen_lost")) or s.get("fault") is not None
    t_end = float(f.t[-1]) if f.t.size else 0.0
    T = 2.0 * math.pi / omega
    w2 = window(f.t, t_end, cycles * T)
    w6 = window(f.t, t_end, q_theta_cycles * T)
    w1 = window(f.t, t_end, T)
    return {
        "omega": float(omega),
        "lost": lost,
        "t_lost": s.get("t_lost"),
        "lost_reason": s.get("lost_reason"),
        "t_end": t_end,
        "q_max": s.get("q_max"),
        "theta_max": s.get("theta_max"),
        "t": f.t[w2].tolist(),
        "q": f.q[w2].tolist(),
        "q_rate": f.q_rate[w2].tolist(),
        "theta": f.theta[w2].tolist(),
        "t6": f.t[w6].tolist(),
        "q6": f.q[w6].tolist(),
        "theta6": f.theta[w6].tolist(),
        "squareness": squareness(f.q[w1], f.q_rate[w1]) if w1.sum() >= 8 else float("nan"),
    }


def run_portrait(
    cfg,
    omega: float,
    amplitude: float = AMPLITUDE,
    duration: float = DURATION,
    record_rate_hz: float = PORTRAIT_RECORD_RATE_HZ,
) -> dict:
    """Run the closed loop at ω and return :func:`portrait_data` (a worker task)."""
    spec = SweepSpec(omegas=(omega,), amplitude=amplitude, duration=duration)
    pcfg = point_config(cfg, spec, omega)
    t0 = time.perf_counter()
    traj = run(pcfg, duration=duration, record_rate_hz=record_rate_hz)
    d = portrait_data(traj, omega)
    d["wall_s"] = time.perf_counter() - t0
    return d


def run_portraits(
    cfg,
    out: str | Path,
    amplitude: float = AMPLITUDE,
    duration: float = DURATION,
    jobs: int | Backend = 1,
    record_rate_hz: float = PORTRAIT_RECORD_RATE_HZ,
    formats: Iterable[str] = ("png",),
    progress: bool = False,
) -> dict:
    """Figures 6.4-6.6 into ``out`` (fig_6_4_portraits_low.png, fig_6_5_portraits_high.png,
    fig_6_6_q_theta_58.png, each also as .svg/.pdf if ``formats`` asks; portraits.json);
    returns the data by ω.  ``jobs``: local worker processes, or a
    :class:`~pen_lab.core.executor.Backend` (a Dask cluster): the same data on every backend.
    ``progress``: a tqdm bar ("portraits") of the runs.  ``out`` is not checked here (the
    report writes into its data folder): :func:`check_portraits_folder` is the CLI's check."""
    if not (math.isfinite(duration) and duration > 0):
        raise SweepError(f"duration = {duration!r}: allowed: > 0 s")
    if not (math.isfinite(amplitude) and 0 < amplitude <= 3):
        raise SweepError(f"amplitude = {amplitude!r}: allowed: > 0 and <= 3 rad")
    try:
        backend = as_backend(jobs)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    formats = parse_formats(formats)
    out = ensure_dir(out)
    omegas = LOW_OMEGAS + HIGH_OMEGAS
    bar = None
    if progress:
        bar = tqdm(total=len(omegas), unit="run", desc="portraits", dynamic_ncols=True)
    found: dict[int, dict] = {}
    try:
        with executor(backend, tasks=len(omegas)) as ex:
            for i, d in ex.imap_unordered(
                run_portrait, [(cfg, w, amplitude, duration, record_rate_hz) for w in omegas]
            ):
                found[i] = d
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(f"ω={d['omega']:g}{' lost' if d['lost'] else ''}")
    finally:
        if bar is not None:
            bar.close()
    data = [found[i] for i in range(len(omegas))]  # in the order of omegas
    by = {d["omega"]: d for d in data}
    plot_phase_portraits(
        [by[w] for w in LOW_OMEGAS],
        out / "fig_6_4_portraits_low.png",
        f"Fig 6.4: q vs q̇ over 4π/ω at the end of {duration:g} s (A = {amplitude:g} rad)",
        formats=formats,
    )
    plot_phase_portraits(
        [by[w] for w in HIGH_OMEGAS],
        out / "fig_6_5_portraits_high.png",
        f"Fig 6.5: q vs q̇ over 4π/ω at the end of {duration:g} s (A = {amplitude:g} rad)",
        formats=formats,
    )
    d58 = by[Q_THETA_OMEGA]
    plot_q_theta(
        {"q": d58["q6"], "theta": d58["theta6"]},
        out / "fig_6_6_q_theta_58.png",
        f"Fig 6.6: q vs θ at {Q_THETA_OMEGA:g} rad/s over 12π/ω" + (" (pen lost)" if d58["lost"] else ""),
        formats=formats,
    )
    # the summary only: the windows themselves are in the figures (and would be megabytes)
    (out / "portraits.json").write_text(
        json.dumps(
            json_safe({str(d["omega"]): {k: v for k, v in d.items() if not isinstance(v, list)} for d in data}),
            indent=1,
        )
    )
    return by


def portrait_summary(by: dict) -> list[dict]:
    """Compact per-ω lines (no arrays) of :func:`run_portraits`' result.

    Returns
    -------
    list of dict
        ``omega``, ``lost``, ``squareness`` and ``q_span`` (peak-to-peak q) by increasing ω.
    """
    out = []
    for _w, d in sorted(by.items()):
        q = np.asarray(d["q"])
        out.append(
            {
                "omega": d["omega"],
                "lost": d["lost"],
                "squareness": d["squareness"],
                "q_span": float(np.ptp(q)) if q.size else float("nan"),
            }
        )
    return out
