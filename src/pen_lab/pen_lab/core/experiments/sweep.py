"""Frequency response of study section 6.2 (Figure 6.3), run in parallel and resumable.

The sweep is in four modules: :mod:`.sweep_spec` (the ω grid and
:class:`SweepSpec`), :mod:`.sweep_point` (one point's run and row),
:mod:`.sweep_folder` (the output folder) and this one (:func:`run_sweep`,
which also re-exports the others' public names).

For each forcing frequency ω the closed loop follows q_r = A sin(ω t)
(A = 0.7 rad, section 5.4; :data:`.defaults.AMPLITUDE`) for a fixed duration
(5 s, :data:`.defaults.DURATION`) and the sweep keeps
q_max = max|q| and θ_max = max|θ| (the study's two curves), whether and when
the pen left the grasp (the study's black crosses) and, beyond the study, the
Poincaré section of the steady part (:mod:`.period`), the squareness of the
q–q̇ loop (:mod:`.shapes`) and the mean penetration with its eq 6.6
resonance (:mod:`.resonance`).

A sweep lives in one output folder::

    experiment.json     what was run (kind, amplitude, durations, runner, config hash)
    config.yaml         the full configuration of the run
    points/omega_<ω>.json   one finished point each (written as it finishes)
    runs/omega_<ω>/         node-graph sweeps only: each point's whole run (bag, summary.json, logs)
    sweep.csv, sweep.json   every point, assembled
    frequency_response.png  the Figure 6.3-style plot

Rerunning with the same experiment skips the points already in ``points/``
(so an interrupted sweep resumes and a wider range only adds points); a
folder holding a different experiment (another amplitude, duration rule,
runner or configuration) is refused before anything runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from tqdm import tqdm

from pen_lab.core.executor import Backend, as_backend, executor
from pen_lab.core.experiments.figures import parse_formats

# the sweep's parts, importable from here as one API
from pen_lab.core.experiments.sweep_folder import CSV_COLUMNS, SweepFolder, SweepResult, write_outputs
from pen_lab.core.experiments.sweep_point import evaluate, point_row, simulate_point
from pen_lab.core.experiments.sweep_spec import (
    FORMAT_VERSION,
    KIND,
    PER_POINT_KEYS,
    SweepError,
    SweepInterrupted,
    SweepSpec,
    config_identity,
    omega_grid,
    parse_omegas,
    point_config,
    point_name,
)

__all__ = [
    "run_sweep",
    # re-exported from sweep_spec, sweep_point, sweep_folder
    "FORMAT_VERSION",
    "KIND",
    "PER_POINT_KEYS",
    "SweepError",
    "SweepSpec",
    "omega_grid",
    "parse_omegas",
    "config_identity",
    "point_config",
    "point_name",
    "evaluate",
    "simulate_point",
    "point_row",
    "SweepFolder",
    "SweepResult",
    "CSV_COLUMNS",
    "write_outputs",
]


def run_sweep(
    spec: SweepSpec,
    cfg,
    out: str | Path | None,
    jobs: int | Backend | None = None,
    progress: bool = False,
    point_fn: Callable | None = None,
    plot: bool = True,
    formats: Iterable[str] = ("png",),
    label: str = "sweep",
    on_point: Callable[[dict], None] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep.

    Parameters
    ----------
    spec : SweepSpec
    cfg : Config
        Base configuration; reference frequency, amplitude and duration are set per point.
    out : path or None
        Output folder (resumable); None keeps nothing on disk.
    jobs : int or Backend, optional
        Worker processes (default: all cores; forced to 1 for the node graph),
        or a :class:`~pen_lab.core.executor.Backend` (a Dask cluster; not for
        the node graph).  The rows are the same on every backend.
    progress : bool
        Show a tqdm progress bar.
    label : str
        The progress bar's label (the report names each of its sweeps).
    point_fn : callable(cfg, spec, omega) -> row, optional
        Replaces :func:`simulate_point` (a picklable top-level function).  With
        ``spec.runner == "graph"`` it is called with a fourth argument, the folder
        to keep the point's run in (``out/runs/omega_<ω>/``; None without ``out``),
        and the row gets ``run_folder``, that folder relative to ``out``.
    on_point : callable(row), optional
        Called with each row as its point finishes (after it is kept in ``points/``),
        e.g. to print a line per point; around the progress bar when there is one.
    plot : bool
        Draw ``frequency_response.png`` into the folder.
    formats : iterable of str
        Figure formats besides the PNG (``"svg"``, ``"pdf"``; :func:`.figures.parse_formats`).

    Raises
    ------
    SweepError
        Bad range, duration, amplitude, jobs or output folder; before anything runs.
    ValueError
        An unknown figure format; before anything runs.
    """
    spec = spec.validate()
    sample_rate = 1.0 / cfg.world.timing.sensor_period
    if spec.record_rate_hz < sample_rate * (1.0 - 1e-9):
        # rows sparser than the samples: q_max read from them fell (0.28 at 50 Hz against 0.36 at 1 kHz), silently
        raise SweepError(
            f"record_rate = {spec.record_rate_hz!r} Hz: fewer rows than the {sample_rate:g} Hz samples; allowed: >= "
            f"{sample_rate:g} Hz (q_max and θ_max are read from these rows)"
        )
    if plot:
        formats = parse_formats(formats)
    try:
        backend = as_backend(jobs)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    if spec.runner == "graph":
        if point_fn is None:
            raise SweepError(
                "runner = 'graph': pass the node graph's point function "
                "(pen_lab.ros.graph_point.graph_point) as point_fn"
            )
        if backend.dask:
            raise SweepError(
                f"runner = 'graph' on a {backend.describe()}: the node graph runs on this host, over its own "
                "DDS domain; allowed: jobs as an integer (local processes), not a Dask scheduler or workers"
            )
        backend = Backend(jobs=1)  # the node graph is a set of processes of its own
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
        bar = tqdm(total=len(spec.omegas), initial=len(rows), unit="pt", desc=label, dynamic_ncols=True)

    def finish(row):
        rows[row["omega"]] = row
        if folder is not None:
            if spec.runner == "graph":
                row["run_folder"] = str(folder.run_dir(row["omega"]).relative_to(folder.path))
            folder.save_point(row)
        if on_point is not None:
            if bar is not None:
                with bar.external_write_mode():
                    on_point(row)
            else:
                on_point(row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"ω={row['omega']:g}{' lost' if row['pen_lost'] else ''}")

    def task(w: float) -> tuple:
        if spec.runner != "graph":
            return (cfg, spec, w)
        return (cfg, spec, w, folder.run_dir(w) if folder is not None else None)

    # long points first: settle/periods sweeps are longest at low ω
    order = sorted(todo, key=lambda w: -spec.duration_at(w))
    try:
        with executor(backend, tasks=len(order)) as ex:
            for _, row in ex.imap_unordered(fn, [task(w) for w in order]):
                finish(row)
    except KeyboardInterrupt:
        if folder is None:
            raise
        kept = SweepResult(spec, [rows[w] for w in sorted(rows)], folder.path, ran=len(rows) - len(done))
        write_outputs(kept, folder.path, plot=False)  # the data of the points finished; no figure (quick)
        raise SweepInterrupted(
            f"interrupted: {len(rows)} of {len(spec.omegas)} points kept in {folder.path} (sweep.csv, sweep.json "
            "of them, no figure); the same command resumes from them"
        ) from None
    finally:
        if bar is not None:
            bar.close()
    result = SweepResult(
        spec,
        [rows[w] for w in sorted(rows)],
        folder.path if folder else None,
        ran=len(todo),
        skipped=len(spec.omegas) - len(todo),
        wall_s=time.perf_counter() - t0,
    )
    if folder is not None:
        write_outputs(result, folder.path, plot=plot, formats=formats)
    return result
