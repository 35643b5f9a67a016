"""Frequency response of study section 6.2 (Figure 6.3), run in parallel and resumable.

For each forcing frequency ω the closed loop follows q_r = A sin(ω t)
(A = 0.7 rad, section 5.4) for a fixed duration (5 s) and the sweep keeps
q_max = max|q| and θ_max = max|θ| (the study's two curves), whether and when
the pen left the grasp (the study's black crosses) and, beyond the study, the
Poincaré section of the steady part (:mod:`.period`), the squareness of the
q–q̇ loop (:mod:`.shapes`) and the mean penetration with its eq 6.6
resonance (:mod:`.resonance`).

A sweep lives in one output folder::

    experiment.json     what was run (kind, amplitude, durations, runner, config hash)
    config.yaml         the full configuration of the run
    points/omega_<ω>.json   one finished point each (written as it finishes)
    sweep.csv, sweep.json   every point, assembled
    frequency_response.png  the Figure 6.3-style plot

Rerunning with the same experiment skips the points already in ``points/``
(so an interrupted sweep resumes and a wider range only adds points); a
folder holding a different experiment (another amplitude, duration rule,
runner or configuration) is refused before anything runs.
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from pen_hand.core.executor import executor

FORMAT_VERSION = 1
KIND = "frequency_response"
# parameters the sweep sets per point; not part of a folder's identity
PER_POINT_KEYS = ("pen_controller.reference.frequency", "pen_controller.reference.amplitude",
                  "pen_hand.duration")


class SweepError(ValueError):
    """Bad sweep input (range, duration, amplitude, output folder): raised before anything runs."""


# ----------------------------------------------------------------- the spec
def omega_grid(start: float = 1.0, stop: float = 60.0, step: float = 1.0) -> tuple[float, ...]:
    """Forcing frequencies start, start+step, ..., up to stop inclusive [rad/s].

    Raises
    ------
    SweepError
        If the range is empty or reversed, or a bound or the step is not a positive finite number.
    """
    for name, v in (("--omega-min", start), ("--omega-max", stop), ("--omega-step", step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise SweepError(f"{name} = {v!r}: not a finite number; allowed: a number > 0 [rad/s]")
    if start <= 0:
        raise SweepError(f"--omega-min = {start!r}: allowed: > 0 rad/s (ω = 0 is no forcing)")
    if step <= 0:
        raise SweepError(f"--omega-step = {step!r}: allowed: > 0 rad/s")
    if stop < start:
        raise SweepError(f"frequency range {start:g}..{stop:g} rad/s is reversed (--omega-max < --omega-min); "
                         f"allowed: --omega-min <= --omega-max")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    return tuple(round(start + i * step, 9) for i in range(n))


def parse_omegas(text: str) -> tuple[float, ...]:
    """``"4,12,20"`` -> (4.0, 12.0, 20.0); each must be a positive number."""
    out = []
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        try:
            v = float(part)
        except ValueError:
            raise SweepError(f"--omegas: '{part}' is not a number; allowed: comma-separated numbers > 0 [rad/s]") from None
        if not (math.isfinite(v) and v > 0):
            raise SweepError(f"--omegas: {v!r}: allowed: numbers > 0 [rad/s]")
        out.append(v)
    if not out:
        raise SweepError(f"--omegas '{text}' holds no frequency; allowed: comma-separated numbers > 0 [rad/s]")
    return tuple(sorted(set(out)))


@dataclass(frozen=True)
class SweepSpec:
    """What one sweep runs.

    Attributes
    ----------
    omegas : tuple of float
        Forcing frequencies ω [rad/s], each > 0.
    amplitude : float
        A of q_r = A sin(ω t) [rad] (section 5.4: 0.7).
    duration : float or None
        Simulated seconds per point (section 6.2: 5 s).  Exclusive with
        ``settle``/``periods``.
    settle, periods : float, int or None
        Instead of a fixed duration: ``settle`` seconds of transient, then
        ``periods`` forcing periods 2π/ω (for Poincaré sections of equal
        length at every ω).
    record_rate_hz : float
        Rate of the high-rate plant record used for portraits and sections.
    runner : {"inprocess", "graph"}
        The closed loop in one process (fast, parallel) or the ROS node graph.
    """

    omegas: tuple
    amplitude: float = 0.7
    duration: float | None = 5.0
    settle: float | None = None
    periods: int | None = None
    record_rate_hz: float = 1000.0
    runner: str = "inprocess"

    def validate(self) -> "SweepSpec":
        if not self.omegas:
            raise SweepError("the frequency range is empty; allowed: at least one ω > 0 rad/s")
        for w in self.omegas:
            if not (isinstance(w, (int, float)) and math.isfinite(w) and w > 0):
                raise SweepError(f"ω = {w!r}: allowed: > 0 rad/s")
        if not (isinstance(self.amplitude, (int, float)) and math.isfinite(self.amplitude)
                and 0 < self.amplitude <= 3.0):
            raise SweepError(f"--amplitude = {self.amplitude!r}: allowed: > 0 and <= 3 rad "
                             f"(A of q_r = A sin ωt, section 5.4)")
        if (self.settle is None) != (self.periods is None):
            raise SweepError("--settle and --periods go together (transient seconds, then forcing periods)")
        if self.settle is not None:
            if self.duration is not None:
                raise SweepError("give either --duration or --settle/--periods, not both")
            if not (math.isfinite(self.settle) and self.settle >= 0):
                raise SweepError(f"--settle = {self.settle!r}: allowed: >= 0 s")
            if not (isinstance(self.periods, int) and self.periods >= 1):
                raise SweepError(f"--periods = {self.periods!r}: allowed: an integer >= 1")
        else:
            if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                    and self.duration > 0):
                raise SweepError(f"--duration = {self.duration!r}: allowed: > 0 s of simulated time")
            if self.duration > 3600:
                raise SweepError(f"--duration = {self.duration!r}: allowed: <= 3600 s")
        if not (math.isfinite(self.record_rate_hz) and self.record_rate_hz > 0):
            raise SweepError(f"--record-rate = {self.record_rate_hz!r}: allowed: > 0 Hz")
        if self.runner not in ("inprocess", "graph"):
            raise SweepError(f"runner = {self.runner!r}: allowed: inprocess or graph")
        return self

    def duration_at(self, omega: float) -> float:
        """Simulated seconds of the point at ω."""
        if self.duration is not None:
            return float(self.duration)
        return float(self.settle + self.periods * 2.0 * math.pi / omega)

    def settle_at(self, omega: float) -> float:
        """Start of the steady window (after transients) at ω [s]: ``settle``, or
        half the duration for fixed-duration sweeps."""
        if self.settle is not None:
            return float(self.settle)
        return 0.5 * float(self.duration)

    def identity(self) -> dict:
        """What two folders must share to be the same experiment (the ω grid is not part of it)."""
        return {"kind": KIND, "format": FORMAT_VERSION, "amplitude": float(self.amplitude),
                "duration": self.duration, "settle": self.settle, "periods": self.periods,
                "record_rate_hz": float(self.record_rate_hz), "runner": self.runner}


def config_identity(cfg) -> tuple[str, dict]:
    """(sha256, tree) of a configuration without the per-point keys."""
    tree = cfg.to_yaml_dict()
    for key in PER_POINT_KEYS:
        section, _, name = key.partition(".")
        node = tree[section]["ros__parameters"]
        parts = name.split(".")
        for p in parts[:-1]:
            node = node.get(p, {})
        node.pop(parts[-1], None)
    text = json.dumps(tree, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16], tree


def point_config(cfg, spec: SweepSpec, omega: float):
    """The configuration of the point at ω (reference and duration set)."""
    return cfg.with_overrides({"pen_controller.reference.frequency": float(omega),
                               "pen_controller.reference.amplitude": float(spec.amplitude),
                               "pen_hand.duration": spec.duration_at(omega)})


def point_name(omega: float) -> str:
    return f"omega_{omega:09.4f}.json"


# ------------------------------------------------------- one point's metrics
def evaluate(traj, omega: float, amplitude: float, duration: float, settle: float,
             cfg=None) -> dict:
    """Metrics of one run at ω (the sweep's row), from its Trajectory.

    ``settle`` is where the steady window starts; portraits and sections use
    the window [settle, end].
    """
    from pen_hand.core.experiments.period import classify_signal
    from pen_hand.core.experiments.shapes import squareness
    from pen_hand.core.experiments.traces import fine_of

    s = traj.summary()
    lost = bool(s.get("pen_lost", False))
    fault = s.get("fault")
    row = {"omega": float(omega), "amplitude": float(amplitude), "duration": float(duration),
           "q_max": float(s["q_max"]), "theta_max": float(s["theta_max"]),
           "pen_lost": lost, "t_lost": s.get("t_lost"), "lost_reason": s.get("lost_reason"),
           "fault": fault}
    f = fine_of(traj)
    t_end = float(f.t[-1]) if f.t.size else 0.0
    steady = f.t >= settle
    held = not lost and fault is None
    # how far the pen's centre strayed from the wrist axis (it slides along its axis in the grasp)
    row["pen_offset_max"] = float(np.max(np.hypot(f.x, f.y))) if f.t.size else float("nan")
    row["q_amp"] = float(np.max(np.abs(f.q[steady]))) if held and steady.any() else float("nan")
    row["theta_amp"] = float(np.max(np.abs(f.theta[steady]))) if held and steady.any() else float("nan")
    res, times, samples = classify_signal(f.t, f.q, omega, settle, t_end, lost=not held, rate=f.q_rate)
    row["period"] = res.to_dict()
    row["poincare_t"] = [float(v) for v in times]
    row["poincare_q"] = [float(v) for v in (samples[:, 0] if samples.ndim == 2 else samples)]
    row["poincare_q_rate"] = [float(v) for v in samples[:, 1]] if samples.ndim == 2 else []
    # squareness of the q-q̇ loop over the last forcing period
    T = 2.0 * math.pi / omega
    last = f.t >= t_end - T
    if held and t_end - T >= settle - 1e-9 and last.sum() >= 8:
        row["squareness"] = squareness(f.q[last], f.q_rate[last])
    else:
        row["squareness"] = float("nan")
    delta = f.mean_penetration(settle) if held else f.mean_penetration(0.0)
    row["mean_penetration"] = delta
    if cfg is not None:
        from pen_hand.core.experiments.resonance import resonant_frequency_cfg
        row["omega_r"] = resonant_frequency_cfg(cfg, delta)
    else:
        row["omega_r"] = float("nan")
    return row


def simulate_point(cfg, spec: SweepSpec, omega: float) -> dict:
    """Run the closed loop at ω and return its row (runs in a worker process).

    ``spec.runner`` names the loop: ``inprocess`` (:func:`pen_hand.core.inprocess.run`)
    or ``graph``, which the ROS layer provides (:func:`pen_hand.ros.graph_point.graph_point`
    is the ``point_fn`` the CLI passes; the core never imports it).
    """
    if spec.runner != "inprocess":
        raise SweepError(f"runner = {spec.runner!r}: the core runs only 'inprocess' points; "
                         f"pass the runner's point function as point_fn")
    from pen_hand.core.inprocess import run

    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    duration = spec.duration_at(omega)
    traj = run(pcfg, duration=duration, record_rate_hz=spec.record_rate_hz, progress=False)
    return point_row(traj, spec, omega, pcfg, time.perf_counter() - t0)


def point_row(traj, spec: SweepSpec, omega: float, pcfg, wall_s: float) -> dict:
    """The sweep row of one point's trajectory, whichever runner produced it."""
    row = evaluate(traj, omega, spec.amplitude, spec.duration_at(omega), spec.settle_at(omega), cfg=pcfg)
    row["wall_s"] = wall_s
    row["runner"] = spec.runner
    return row


# --------------------------------------------------------- the output folder
@dataclass
class SweepFolder:
    """An output folder of one experiment (see the module docstring)."""

    path: Path

    @property
    def points_dir(self) -> Path:
        return self.path / "points"

    def prepare(self, identity: dict, config_hash: str, config_tree: dict) -> None:
        """Check that the folder is new, empty or holds this same experiment; claim it.

        Raises
        ------
        SweepError
            The folder holds another experiment, or other files, or is a file.
        """
        p = self.path
        if p.exists() and not p.is_dir():
            raise SweepError(f"output '{p}' exists and is not a folder")
        meta = p / "experiment.json"
        want = dict(identity, config_sha256=config_hash)
        if meta.exists():
            try:
                have = json.loads(meta.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise SweepError(f"output folder '{p}': unreadable experiment.json ({exc}); "
                                 f"use another --out") from None
            have_id = {k: have.get(k) for k in want}
            if have_id != want:
                diff = ", ".join(f"{k}: folder has {have_id[k]!r}, this run {want[k]!r}"
                                 for k in want if have_id[k] != want[k])
                raise SweepError(f"output folder '{p}' holds a different experiment ({diff}); "
                                 f"use another --out, or delete the folder to start over")
        elif p.exists() and any(p.iterdir()):
            raise SweepError(f"output folder '{p}' is not empty and holds no experiment.json "
                             f"(not a sweep folder); use another --out")
        p.mkdir(parents=True, exist_ok=True)
        self.points_dir.mkdir(exist_ok=True)
        if not meta.exists():
            import yaml
            (p / "config.yaml").write_text(yaml.safe_dump(config_tree, sort_keys=False))
            _atomic_write(meta, json.dumps(dict(want, created=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())),
                                           indent=2))

    def done(self) -> dict[float, dict]:
        """Finished points by ω (unreadable point files are ignored and rerun)."""
        out = {}
        if not self.points_dir.is_dir():
            return out
        for f in sorted(self.points_dir.glob("omega_*.json")):
            try:
                row = json.loads(f.read_text())
                out[float(row["omega"])] = row
            except (OSError, ValueError, KeyError):
                continue
        return out

    def save_point(self, row: dict) -> None:
        _atomic_write(self.points_dir / point_name(row["omega"]), json.dumps(_clean(row), indent=1))


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _clean(obj):
    """JSON-safe copy (NaN -> None)."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# --------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    spec: SweepSpec
    rows: list
    folder: Path | None = None
    ran: int = 0
    skipped: int = 0
    wall_s: float = 0.0

    def column(self, name: str) -> np.ndarray:
        return np.array([np.nan if r.get(name) is None else r.get(name) for r in self.rows], dtype=float)

    @property
    def omegas(self) -> np.ndarray:
        return self.column("omega")

    @property
    def lost(self) -> np.ndarray:
        return np.array([bool(r["pen_lost"]) or r.get("fault") is not None for r in self.rows])


CSV_COLUMNS = ("omega", "q_max", "theta_max", "pen_lost", "t_lost", "period_label", "squareness",
               "q_amp", "theta_amp", "pen_offset_max", "mean_penetration", "omega_r", "wall_s", "lost_reason", "fault")


def run_sweep(spec: SweepSpec, cfg, out: str | Path | None, jobs: int | None = None,
              progress: bool = False, point_fn: Callable | None = None,
              plot: bool = True) -> SweepResult:
    """Run (or resume) a sweep.

    Parameters
    ----------
    spec : SweepSpec
    cfg : Config
        Base configuration; reference frequency, amplitude and duration are set per point.
    out : path or None
        Output folder (resumable); None keeps nothing on disk.
    jobs : int, optional
        Worker processes (default: all cores; forced to 1 for the node graph).
    progress : bool
        Show a tqdm progress bar.
    point_fn : callable(cfg, spec, omega) -> row, optional
        Replaces :func:`simulate_point` (a picklable top-level function).

    Raises
    ------
    SweepError
        Bad range, duration, amplitude, jobs or output folder; before anything runs.
    """
    spec = spec.validate()
    if jobs is None:
        jobs = os.cpu_count() or 1
    if not (isinstance(jobs, int) and jobs >= 1):
        raise SweepError(f"--jobs = {jobs!r}: allowed: an integer >= 1")
    if spec.runner == "graph":
        if point_fn is None:
            raise SweepError("runner = 'graph': pass the node graph's point function "
                             "(pen_hand.ros.graph_point.graph_point) as point_fn")
        jobs = 1                # the node graph is a set of processes of its own
    fn = point_fn or simulate_point
    folder = None
    done: dict = {}
    if out is not None:
        folder = SweepFolder(Path(out))
        h, tree = config_identity(cfg)
        folder.prepare(spec.identity(), h, tree)
        done = folder.done()
    todo = [w for w in spec.omegas if w not in done]
    t0 = time.perf_counter()
    rows = {w: done[w] for w in spec.omegas if w in done}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(spec.omegas), initial=len(rows), unit="pt", desc="sweep", dynamic_ncols=True)

    def finish(row):
        rows[row["omega"]] = row
        if folder is not None:
            folder.save_point(row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"ω={row['omega']:g}{' lost' if row['pen_lost'] else ''}")

    # long points first: settle/periods sweeps are longest at low ω
    order = sorted(todo, key=lambda w: -spec.duration_at(w))
    try:
        with executor(jobs, tasks=len(order)) as ex:
            for _, row in ex.imap_unordered(fn, [(cfg, spec, w) for w in order]):
                finish(row)
    finally:
        if bar is not None:
            bar.close()
    result = SweepResult(spec, [rows[w] for w in sorted(rows)], folder.path if folder else None,
                         ran=len(todo), skipped=len(spec.omegas) - len(todo),
                         wall_s=time.perf_counter() - t0)
    if folder is not None:
        write_outputs(result, folder.path, plot=plot)
    return result


def write_outputs(result: SweepResult, folder: Path, plot: bool = True) -> None:
    """sweep.csv, sweep.json and frequency_response.png of a sweep."""
    folder = Path(folder)
    with open(folder / "sweep.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in result.rows:
            vals = []
            for c in CSV_COLUMNS:
                v = r.get("period", {}).get("label") if c == "period_label" else r.get(c)
                if isinstance(v, float):
                    v = "" if not math.isfinite(v) else f"{v:.6g}"
                vals.append("" if v is None else v)
            w.writerow(vals)
    summary = {"spec": asdict(result.spec), "points": result.rows}
    (folder / "sweep.json").write_text(json.dumps(_clean(summary), indent=1))
    if plot:
        from pen_hand.core.experiments.figures import plot_frequency_response
        plot_frequency_response(result, folder / "frequency_response.png")


def load_sweep(folder: str | Path) -> SweepResult:
    """A finished sweep from its folder's sweep.json."""
    data = json.loads((Path(folder) / "sweep.json").read_text())
    s = data["spec"]
    s["omegas"] = tuple(s["omegas"])
    return SweepResult(SweepSpec(**s), data["points"], Path(folder))
