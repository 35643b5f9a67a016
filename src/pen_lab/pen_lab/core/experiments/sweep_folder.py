"""The sweep's output folder: claim it, keep finished points, write the assembled outputs.

See :mod:`.sweep` for the folder's layout and the resume rule.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from pen_lab.core.experiments.figures import plot_frequency_response
from pen_lab.core.experiments.jsonio import atomic_write, json_safe
from pen_lab.core.experiments.sweep_spec import SweepError, SweepSpec, point_name

__all__ = ["SweepFolder", "SweepResult", "CSV_COLUMNS", "write_outputs"]


@dataclass
class SweepFolder:
    """An output folder of one experiment (see the module docstring)."""

    path: Path

    @property
    def points_dir(self) -> Path:
        """Where the finished points are kept, one JSON file each."""
        return self.path / "points"

    @property
    def runs_dir(self) -> Path:
        """Where a node-graph sweep keeps each point's whole run (bag, summary, logs), one folder each."""
        return self.path / "runs"

    def run_dir(self, omega: float) -> Path:
        """The run folder of the point at ω (``runs/omega_<ω>/``, named as its ``points/`` file)."""
        return self.runs_dir / Path(point_name(omega)).stem

    def prepare(self, identity: dict, config_hash: str, config_tree: dict) -> None:
        """Check that the folder is new, empty or holds this same experiment (:meth:`check`); claim it."""
        self.check(identity, config_hash, config_tree)
        p, meta, want = self.path, self.path / "experiment.json", dict(identity, config_sha256=config_hash)
        p.mkdir(parents=True, exist_ok=True)
        self.points_dir.mkdir(exist_ok=True)
        if not meta.exists():
            (p / "config.yaml").write_text(yaml.safe_dump(config_tree, sort_keys=False))
            atomic_write(
                meta, json.dumps(dict(want, created=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())), indent=2)
            )

    def check(self, identity: dict, config_hash: str, config_tree: dict) -> None:
        """That the folder is new, empty or holds this same experiment; nothing is written.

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
                raise SweepError(
                    f"output folder '{p}': unreadable experiment.json ({exc}); use another --out"
                ) from None
            have_id = {k: have.get(k) for k in want}
            if have_id != want:
                diff = ", ".join(
                    f"{k}: folder has {have_id[k]!r}, this run {want[k]!r}" for k in want if have_id[k] != want[k]
                )
                raise SweepError(
                    f"output folder '{p}' holds a different experiment ({diff}); "
                    f"use another --out, or delete the folder to start over"
                )
        elif p.exists() and any(p.iterdir()):
            raise SweepError(
                f"output folder '{p}' is not empty and holds no experiment.json (not a sweep folder); use another --out"
            )

    def done(self) -> dict[float, dict]:
        """Finished points by ω (unreadable point files are ignored and rerun)."""
        out: dict[float, dict] = {}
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
        """Keep one finished point (atomically: a killed sweep leaves no half file)."""
        atomic_write(self.points_dir / point_name(row["omega"]), json.dumps(json_safe(row), indent=1))


@dataclass
class SweepResult:
    """The rows of a sweep, by increasing ω, with how many points ran and were kept."""

    spec: SweepSpec
    rows: list
    folder: Path | None = None
    ran: int = 0
    skipped: int = 0
    wall_s: float = 0.0

    def column(self, name: str) -> np.ndarray:
        """One field of every row as a float array (None -> NaN)."""
        return np.array([np.nan if r.get(name) is None else r.get(name) for r in self.rows], dtype=float)

    @property
    def omegas(self) -> np.ndarray:
        """The forcing frequencies [rad/s]."""
        return self.column("omega")

    @property
    def lost(self) -> np.ndarray:
        """Where the pen left the grasp or the plant faulted."""
        return np.array([bool(r["pen_lost"]) or r.get("fault") is not None for r in self.rows])


CSV_COLUMNS = (
    "omega",
    "q_max",
    "theta_max",
    "pen_lost",
    "t_lost",
    "period_label",
    "squareness",
    "q_amp",
    "theta_amp",
    "pen_offset_max",
    "mean_penetration",
    "omega_r",
    "wall_s",
    "lost_reason",
    "fault",
)


def write_outputs(result: SweepResult, folder: Path, plot: bool = True, formats: Iterable[str] = ("png",)) -> None:
    """sweep.csv, sweep.json and frequency_response.png (and .svg/.pdf as ``formats`` asks) of a sweep."""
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
    (folder / "sweep.json").write_text(json.dumps(json_safe(summary), indent=1))
    # an earlier run's figure (another ω set, or a format not asked for now) would sit beside these data
    for stale in folder.glob("frequency_response.*"):
        stale.unlink()
    if plot:
        plot_frequency_response(result, folder / "frequency_response.png", formats=formats)
