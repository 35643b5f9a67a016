"""The closed loop without ROS: plant, sensors, estimator and controller in one process.

Exactly the per-sample sequence of docs/architecture.md (one sensor period k):

1. ``truth_k = plant.truth()``
2. ``perception_k = sensors.sample(truth_k)``
3. ``estimate_k = wire.estimate_roundtrip(estimator.update(perception_k))``
4. ``command_k = controller.update(perception_k, estimate_k)``
5. ``plant.set_command(command_k); plant.advance(plant.steps_per_sample)``

The run ends after ``duration`` or as soon as the pen is lost
(:meth:`Plant.lost_reason`, docs/model.md "Lost") or the plant faults
(:class:`PlantFault`); what was recorded up to then is kept.  The sample at
which the run ends is recorded too (its command is computed, never applied).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import yaml

from pen_common.core import wire
from pen_common.core.params import Config, ConfigError
from pen_common.core.records import FINGERS, Command, ContactTruth, Estimate, Perception, PlantTruth
from pen_controller_node.core.controller import ImpedanceController
from pen_estimator_node.core.estimator import PoseEstimator
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant, PlantFault
from pen_sim_node.core.sensors import SensorLayer

TRUTH_FIELDS = [f.name for f in fields(PlantTruth) if f.name != "contacts"] + [
    f"contact_{finger}_{f.name}" for finger in FINGERS for f in fields(ContactTruth)]
PERCEPTION_FIELDS = [f.name for f in fields(Perception)]
ESTIMATE_FIELDS = [f.name for f in fields(Estimate)]
COMMAND_FIELDS = [f.name for f in fields(Command)]
REFERENCE_FIELDS = ["q_r", "q_r_rate"]
#: names of the columns of :meth:`Plant.recorded` (kernel.NREC)
FINE_FIELDS = (["t", "pen_x", "pen_y", "pen_angle", "pen_vx", "pen_vy", "pen_rate", "wrist_angle",
                "finger_upper", "finger_lower", "wrist_rate", "finger_upper_rate", "finger_lower_rate"]
               + [f"contact_{finger}_{name}" for finger in FINGERS
                  for name in ("active", "sticking", "normal_force", "tangential_force", "penetration")])
if len(FINE_FIELDS) != K.NREC:
    raise ImportError(f"pen_hand.core.inprocess.FINE_FIELDS names {len(FINE_FIELDS)} columns but the plant "
                      f"records kernel.NREC = {K.NREC}: update FINE_FIELDS to the kernel's row layout")
GROUPS = ("truth", "perception", "estimate", "command", "reference", "fine")


def _columns(rows: list, names: list[str]) -> dict[str, np.ndarray]:
    """Rows of Python scalars -> one typed array per column (bool, int64 or float64)."""
    if not rows:
        return {n: np.zeros(0) for n in names}
    cols = list(zip(*rows))
    out = {}
    for name, col in zip(names, cols):
        first = col[0]
        dtype = bool if isinstance(first, bool) else (np.int64 if isinstance(first, int) else np.float64)
        out[name] = np.asarray(col, dtype=dtype)
    return out


@dataclass
class Trajectory:
    """Every sample of one closed-loop run, as time series.

    Attributes
    ----------
    t : ndarray
        Sample times t_k [s].
    truth, perception, estimate, command, reference : dict of ndarray
        One array per record field (:func:`pen_common.core.records.as_dict` names;
        ``reference`` holds q_r and q̇_r), one entry per sample.
    fine : dict of ndarray
        The plant's high-rate rows (:data:`FINE_FIELDS`, kernel.NREC columns).
    pen_lost, t_lost, lost_reason : bool, float or None, str or None
    fault : str or None
        The :class:`PlantFault` message if the plant faulted.
    wall_s : float
        Wall time of the loop (recording included) [s].
    config_yaml : str
        The configuration the run used.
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
    config_yaml: str = ""
    meta: dict = field(default_factory=dict)
    t_end: float | None = None     # simulated time the plant reached [s]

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
            dq = np.angle(np.exp(1j * (est["angle"] - tr["pen_angle"])))   # wrapped: a Pose holds q mod 2π
            dpos = np.hypot(est["x"] - tr["pen_x"], est["y"] - tr["pen_y"])
            rms_q = float(np.sqrt(np.mean(dq ** 2)))
            max_q = float(np.max(np.abs(dq)))
            rms_pos = float(np.sqrt(np.mean(dpos ** 2)))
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
        }

    # ------------------------------------------------------------------- I/O
    def save(self, path: str | Path) -> Path:
        """Write the trajectory as a compressed ``.npz`` (keys ``group/field``)."""
        path = Path(path)
        arrays = {"t": self.t}
        for group in GROUPS:
            for name, value in getattr(self, group).items():
                arrays[f"{group}/{name}"] = value
        meta = {"pen_lost": self.pen_lost, "t_lost": self.t_lost, "lost_reason": self.lost_reason,
                "fault": self.fault, "wall_s": self.wall_s, "meta": self.meta, "t_end": self.t_end}
        arrays["meta_json"] = np.array(json.dumps(meta))
        arrays["config_yaml"] = np.array(self.config_yaml)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        """Read a trajectory written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            groups: dict[str, dict] = {g: {} for g in GROUPS}
            for key in z.files:
                group, _, name = key.partition("/")
                if group in groups and name:
                    groups[group][name] = z[key]
            meta = json.loads(str(z["meta_json"]))
            return cls(t=z["t"], **groups, pen_lost=meta["pen_lost"], t_lost=meta["t_lost"],
                       lost_reason=meta["lost_reason"], fault=meta["fault"], wall_s=meta["wall_s"],
                       config_yaml=str(z["config_yaml"]), meta=meta.get("meta", {}), t_end=meta.get("t_end"))


def _truth_row(truth: PlantTruth) -> list:
    d = truth.__dict__
    row = [d[n] for n in _TRUTH_TOP]
    cu, cl = truth.contacts
    row.extend(cu.__dict__.values())
    row.extend(cl.__dict__.values())
    return row


_TRUTH_TOP = [f.name for f in fields(PlantTruth) if f.name != "contacts"]


def check_duration(duration) -> float:
    """``duration`` as a float, or ConfigError naming it."""
    try:
        value = float(duration)
    except (TypeError, ValueError):
        raise ConfigError(f"parameter 'duration' = {duration!r}: not a number; allowed: > 0 and <= 3600 [s]") from None
    if not math.isfinite(value) or value <= 0.0 or value > 3600.0:
        raise ConfigError(f"parameter 'duration' = {duration!r}: out of range; allowed: a finite number > 0 and <= 3600 [s]")
    return value


def run(cfg: Config, duration: float | None = None, record_rate_hz: float | None = 1000.0,
        progress: bool = False) -> Trajectory:
    """Run the closed loop for ``duration`` simulated seconds (or until the pen is lost).

    Parameters
    ----------
    cfg : Config
        Validated configuration.
    duration : float, optional
        Simulated time [s]; default ``pen_hand.duration``.
    record_rate_hz : float or None
        Rate of the plant's fine rows (:attr:`Trajectory.fine`); None or 0: none.
        Rounded to a whole number of physics steps, at most the physics rate.
    progress : bool
        Show a progress bar (tqdm).

    Returns
    -------
    Trajectory
    """
    duration = check_duration(cfg.get("pen_hand.duration") if duration is None else duration)
    sensor_period = cfg.get("timing.sensor_period")
    n_samples = max(1, int(round(duration / sensor_period)))
    dt = cfg.get("timing.physics_step")
    record_every = 0
    capacity = 0
    if record_rate_hz:
        if not (math.isfinite(record_rate_hz) and record_rate_hz > 0):
            raise ConfigError(f"parameter 'record_rate_hz' = {record_rate_hz!r}: allowed: a finite number > 0 [Hz]")
        record_every = max(1, int(round(1.0 / (record_rate_hz * dt))))
        capacity = (n_samples * int(round(sensor_period / dt))) // record_every + 2
    plant = Plant(cfg, record_every=record_every, record_capacity=capacity)
    sensors = SensorLayer(cfg)
    estimator = PoseEstimator(cfg)
    controller = ImpedanceController(cfg)
    steps = plant.steps_per_sample
    roundtrip = wire.estimate_roundtrip

    t_rows, truth_rows, per_rows, est_rows, cmd_rows, ref_rows = [], [], [], [], [], []
    lost_reason = fault = None
    t_lost = None
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_samples, unit="sample", desc="closed loop")
    wall0 = time.perf_counter()
    k = 0
    while True:
        truth = plant.truth()                                        # 1
        perception = sensors.sample(truth)                           # 2
        estimate = roundtrip(estimator.update(perception))           # 3
        command = controller.update(perception, estimate)           # 4
        t_rows.append(truth.t_ns * 1e-9)
        truth_rows.append(_truth_row(truth))
        per_rows.append(list(perception.__dict__.values()))
        est_rows.append(list(estimate.__dict__.values()))
        cmd_rows.append(list(command.__dict__.values()))
        ref_rows.append(controller.reference(truth.t_ns * 1e-9))
        if lost_reason is not None:
            break
        plant.set_command(command)                                   # 5
        try:
            plant.advance(steps)
        except PlantFault as exc:
            fault = str(exc)
            break
        k += 1
        if bar is not None:
            bar.update(1)
        lost_reason = plant.lost_reason()
        if lost_reason is not None:
            t_lost = plant.t
        if k >= n_samples:
            # n_samples periods done: the plant is at t = duration, which is not sampled
            # (samples k = 0 .. n_samples - 1, duration x rate of them)
            break
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.close()
    fine_rows = plant.recorded()
    return Trajectory(
        t=np.asarray(t_rows),
        truth=_columns(truth_rows, TRUTH_FIELDS),
        perception=_columns(per_rows, PERCEPTION_FIELDS),
        estimate=_columns(est_rows, ESTIMATE_FIELDS),
        command=_columns(cmd_rows, COMMAND_FIELDS),
        reference=_columns(ref_rows, REFERENCE_FIELDS),
        fine={name: fine_rows[:, j].copy() for j, name in enumerate(FINE_FIELDS)},
        pen_lost=lost_reason is not None,
        t_lost=t_lost,
        lost_reason=lost_reason,
        fault=fault,
        wall_s=wall,
        t_end=plant.t,
        config_yaml=yaml.safe_dump(cfg.to_yaml_dict(), sort_keys=False),
        meta={"steps_per_sample": steps, "record_every": record_every, "source": cfg.source},
    )
