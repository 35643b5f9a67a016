"""A run's record: every sample as time series, one home for how a run is assembled (no rclpy).

The in-process loop (:mod:`pen_hand.core.inprocess`) and the bag reader
(:mod:`pen_hand.ros.bag`) both fill a :class:`TrajectoryBuilder` one sample
at a time with the same records, so a trajectory means the same thing
whichever runner produced it.
"""

from __future__ import annotations

import json
import operator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pen_common.core.records import FINGERS, Command, ContactTruth, Estimate, Perception, PlantTruth
from pen_common.core.timebase import command_age_summary
from pen_sim_node.core import layout as K

_SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

__all__ = [
    "TRUTH_FIELDS",
    "PERCEPTION_FIELDS",
    "ESTIMATE_FIELDS",
    "COMMAND_FIELDS",
    "REFERENCE_FIELDS",
    "FINE_FIELDS",
    "GROUPS",
    "columns",
    "truth_row",
    "truth_index",
    "Trajectory",
    "TrajectoryBuilder",
]

_TRUTH_TOP = [f.name for f in fields(PlantTruth) if f.name != "contacts"]
TRUTH_FIELDS = _TRUTH_TOP + [f"contact_{finger}_{f.name}" for finger in FINGERS for f in fields(ContactTruth)]
PERCEPTION_FIELDS = [f.name for f in fields(Perception)]
ESTIMATE_FIELDS = [f.name for f in fields(Estimate)]
COMMAND_FIELDS = [f.name for f in fields(Command)]
REFERENCE_FIELDS = ["q_r", "q_r_rate"]
#: names of the columns of :meth:`Plant.recorded` (the kernel's one definition)
FINE_FIELDS = list(K.REC_COLUMNS)
GROUPS = ("truth", "perception", "estimate", "command", "reference", "fine")


def columns(rows: list, names: list[str]) -> dict[str, np.ndarray]:
    """Rows of equal length holding numbers (or None) -> one typed array per column (bool, int64 or float64,
    by the first row's value), as np.asarray makes each column (None -> nan, an int in a float column, a
    float in an int column truncated, an int beyond int64 an OverflowError)."""
    if not rows:
        return {n: np.zeros(0) for n in names}
    kinds = [bool if isinstance(v, bool) else (np.int64 if isinstance(v, int) else np.float64) for v in rows[0]]
    # the float columns from one 2-D conversion, the others read straight from the rows (never through a
    # float: an int beyond 2**53 stays exact): less than half the time of transposing the rows first (a 5 s
    # run at the physics rate, 250 000 samples, built for 5.7 s, now 2.2-2.4 s)
    table = np.array(rows, dtype=np.float64)
    out = {}
    for j, (name, kind) in enumerate(zip(names, kinds)):
        if kind is np.float64:
            out[name] = table[:, j].copy()
        else:
            out[name] = np.fromiter(map(operator.itemgetter(j), rows), dtype=kind, count=len(rows))
    return out


_truth_top = operator.attrgetter(*_TRUTH_TOP)


def truth_row(truth: PlantTruth) -> tuple:
    """The :data:`TRUTH_FIELDS` values of one truth record, in order."""
    cu, cl = truth.contacts
    return _truth_top(truth) + tuple(cu.__dict__.values()) + tuple(cl.__dict__.values())


def truth_index(truth_t_ns: np.ndarray, t_ns: np.ndarray) -> np.ndarray:
    """Row of the truth sample each stamp ``t_ns`` stands for (the latest one at or before it)."""
    i = np.searchsorted(np.asarray(truth_t_ns), np.asarray(t_ns), side="right") - 1
    return np.clip(i, 0, max(len(truth_t_ns) - 1, 0))


@dataclass
class Trajectory:
    """Every sample of one closed-loop run, as time series.

    Attributes
    ----------
    t : ndarray
        Sample times t_k [s].
    truth, perception, estimate, command, reference : dict of ndarray
        One array per record field (the record dataclasses' field names, contacts as ``contact_<finger>_<field>``;
        ``reference`` holds q_r and q̇_r), one entry per sample.
    fine : dict of ndarray
        The plant's high-rate rows (:data:`FINE_FIELDS`, kernel.NREC columns).
    pen_lost, t_lost, lost_reason : bool, float or None, str or None
    fault : str or None
        The :class:`PlantFault` message if the plant faulted.
    wall_s : float
        Wall time of the loop (recording included) [s].
    config : Config or None
        The configuration the run used (None for a trajectory read from a file).
    config_yaml : str
        That configuration as ROS parameter YAML (a property: dumped from ``config`` when
        first read, since a sweep or a search never reads it and the dump cost as much as
        scoring the run; read from the file for a loaded trajectory).
    """

    t: np.ndarray
    truth: dict
    perception: dict
    estimate: dict
    command: dict
    reference: dict
    fine: dict
    pen_lost: bool = False
    t_lost: float | None = None
    lost_reason: str | None = None
    fault: str | None = None
    wall_s: float = 0.0
    config: Any = field(default=None, repr=False, compare=False)
    meta: dict = field(default_factory=dict)
    t_end: float | None = None  # simulated time the plant reached [s]
    timing: dict = field(default_factory=dict)  # command_age_ns (array), commands_held (int)
    _config_yaml: str | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def config_yaml(self) -> str:
        """The configuration the run used, as ROS parameter YAML ("" if unknown)."""
        if self._config_yaml is None:
            # libyaml's emitter when present: the same text, six times faster
            dumped = (
                ""
                if self.config is None
                else yaml.dump(self.config.to_yaml_dict(), Dumper=_SAFE_DUMPER, sort_keys=False)
            )
            self._config_yaml = dumped
        return self._config_yaml

    # --------------------------------------------------------------- summary
    def summary(self) -> dict:
        """Figures of the run: q_max, θ_max (max |q|, |θ| over the run, from the
        fine rows when recorded), loss, durations, speed and estimator errors."""
        src = self.fine if len(self.fine.get("t", ())) else self.truth
        q = np.abs(src["pen_angle"])
        th = np.abs(src["wrist_angle"])
        if self.t_end is not None:
            duration = float(self.t_end)
        else:
            duration = float(self.t[-1]) if len(self.t) else 0.0
        tr, est = self.truth, self.estimate
        if len(self.t):
            # each estimate against the truth of the instant it stands for (a delayed perception is old)
            i = truth_index(tr["t_ns"], est["t_ns"])
            dq = np.angle(np.exp(1j * (est["angle"] - tr["pen_angle"][i])))  # wrapped: a Pose holds q mod 2π
            dpos = np.hypot(est["x"] - tr["pen_x"][i], est["y"] - tr["pen_y"][i])
            rms_q = float(np.sqrt(np.mean(dq**2)))
            max_q = float(np.max(np.abs(dq)))
            rms_pos = float(np.sqrt(np.mean(dpos**2)))
            detected = float(np.mean(est["detected"]))
        else:
            rms_q = max_q = rms_pos = detected = float("nan")
        return {
            "q_max": float(q.max()) if q.size else float("nan"),
            "theta_max": float(th.max()) if th.size else float("nan"),
            "pen_lost": bool(self.pen_lost),
            "t_lost": self.t_lost,
            "lost_reason": self.lost_reason,
            "fault": self.fault,
            "duration_sim_s": duration,
            "wall_s": self.wall_s,
            "realtime_factor": duration / self.wall_s if self.wall_s > 0 else float("nan"),
            "estimator_rms_q_err": rms_q,
            "estimator_max_q_err": max_q,
            "estimator_rms_pos_err": rms_pos,
            "detected_fraction": detected,
            "samples": int(len(self.t)),
            **command_age_summary(self.timing.get("command_age_ns"), self.timing.get("commands_held")),
        }

    # ------------------------------------------------------------------- I/O
    def save(self, path: str | Path) -> Path:
        """Write the trajectory as a compressed ``.npz`` (keys ``group/field``)."""
        path = Path(path)
        arrays: dict[str, Any] = {"t": self.t}
        for group in GROUPS:
            for name, value in getattr(self, group).items():
                arrays[f"{group}/{name}"] = value
        meta = {
            "pen_lost": self.pen_lost,
            "t_lost": self.t_lost,
            "lost_reason": self.lost_reason,
            "fault": self.fault,
            "wall_s": self.wall_s,
            "meta": self.meta,
            "t_end": self.t_end,
            "commands_held": self.timing.get("commands_held"),
        }
        if self.timing.get("command_age_ns") is not None:
            arrays["timing/command_age_ns"] = np.asarray(self.timing["command_age_ns"], dtype=np.int64)
        arrays["meta_json"] = np.array(json.dumps(meta))
        arrays["config_yaml"] = np.array(self.config_yaml)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            groups: dict[str, dict] = {g: {} for g in GROUPS}
            for key in z.files:
                group, _, name = key.partition("/")
                if group in groups and name:
                    groups[group][name] = z[key]
            meta = json.loads(str(z["meta_json"]))
            _check_loaded(path, z["t"], groups, meta)
            timing = {"commands_held": meta.get("commands_held")}
            if "timing/command_age_ns" in z.files:
                timing["command_age_ns"] = z["timing/command_age_ns"]
            traj = cls(
                timing=timing,
                t=z["t"],
                **groups,
                pen_lost=meta["pen_lost"],
                t_lost=meta["t_lost"],
                lost_reason=meta["lost_reason"],
                fault=meta["fault"],
                wall_s=meta["wall_s"],
                meta=meta.get("meta", {}),
                t_end=meta.get("t_end"),
            )
            traj._config_yaml = str(z["config_yaml"])
            return traj


def _check_loaded(path, t, groups: dict, meta) -> None:
    """A ``trajectory.npz`` as read, checked (ValueError naming the file and what is wrong): a file changed or
    damaged since :meth:`Trajectory.save` made plots fail with numpy's words (a key, a shape, a type)."""

    def bad(what: str, allowed: str) -> ValueError:
        return ValueError(f"'{path}': {what}; allowed: {allowed} (a trajectory.npz written by pen-hand)")

    def numeric(a) -> bool:
        return isinstance(a, np.ndarray) and a.ndim == 1 and a.dtype.kind in "biuf"

    if not numeric(t) or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise bad("its sample times 't' are not one increasing series of finite numbers", "increasing times [s]")
    missing = [name for name in TRUTH_FIELDS if name not in groups["truth"]]
    if missing:
        raise bad(f"it has no truth/{missing[0]} ({len(missing)} truth series missing)", "every truth series")
    for group, series in groups.items():
        lengths = {len(t)} if group != "fine" else {len(a) for a in series.values() if isinstance(a, np.ndarray)}
        for name, a in series.items():
            if not numeric(a) or len(lengths) > 1 or len(a) not in lengths:
                raise bad(f"{group}/{name} is not a numeric series of its group's length", "one number per sample")
    if not isinstance(meta, dict) or not isinstance(meta.get("pen_lost"), bool):
        raise bad("its meta_json has no pen_lost of True or False", "pen_lost true or false")
    for key in ("t_lost", "t_end", "wall_s"):
        v = meta.get(key)
        if (v is not None or key == "wall_s") and (
            isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v)
        ):
            raise bad(f"its meta_json {key} = {v!r}", "a finite number" + ("" if key == "wall_s" else ", or null"))
    for key in ("lost_reason", "fault"):
        if meta.get(key) is not None and not isinstance(meta[key], str):
            raise bad(f"its meta_json {key} = {meta[key]!r}", "text, or null")


class TrajectoryBuilder:
    """Collects a run sample by sample (:meth:`add`) and makes its :class:`Trajectory` (:meth:`build`)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.rows: dict[str, list] = {g: [] for g in GROUPS if g != "fine"}
        # each group's list, bound once: add runs every sample
        self._truth, self._perception, self._estimate, self._command, self._reference = (
            self.rows[g] for g in ("truth", "perception", "estimate", "command", "reference")
        )

    def __len__(self) -> int:
        return len(self.t)

    def add(
        self,
        truth: PlantTruth,
        perception: Perception,
        estimate: Estimate,
        command: Command | None,
        reference: tuple[float, float],
    ) -> None:
        """One sample: the truth at t_k, what was perceived and estimated, the command issued, q_r."""
        self.t.append(truth.t_ns * 1e-9)
        self._truth.append(truth_row(truth))
        self._perception.append(tuple(perception.__dict__.values()))
        self._estimate.append(tuple(estimate.__dict__.values()))
        self._command.append(tuple(command.__dict__.values()) if command is not None else (float("nan"),) * 3 + (-1,))
        self._reference.append(tuple(reference))

    def build(self, fine: dict, config, **outcome) -> Trajectory:
        """The :class:`Trajectory`; ``outcome``: pen_lost, t_lost, lost_reason, fault, wall_s, t_end, meta, timing."""
        return Trajectory(
            t=np.asarray(self.t),
            truth=columns(self.rows["truth"], TRUTH_FIELDS),
            perception=columns(self.rows["perception"], PERCEPTION_FIELDS),
            estimate=columns(self.rows["estimate"], ESTIMATE_FIELDS),
            command=columns(self.rows["command"], COMMAND_FIELDS),
            reference=columns(self.rows["reference"], REFERENCE_FIELDS),
            fine=fine,
            config=config,  # its YAML text is dumped only when read (Trajectory.config_yaml)
            **outcome,
        )
