"""The closed loop without ROS: plant, sensors, estimator and controller in one process.

Exactly the per-sample sequence of docs/architecture.md (one sensor period k):

1. ``truth_k = plant.truth()``
2. ``perception_k = sensors.sample(truth_k)``
3. ``estimate_k = wire.estimate_roundtrip(estimator.update(perception_k))``
4. ``command_k = controller.update(perception_k, estimate_k, t_k)``
5. ``plant.set_command(command_k); plant.advance(plant.steps_per_sample)``

With ``pen_controller.manipulation.rate: continuous`` step 5 advances one physics
step at a time and applies ``controller.between_samples(perception_k, estimate_k, t)``
before each step after the first (docs/model.md [A-readings]).

The run ends as :class:`pen_sim_node.core.schedule.RunSchedule` says (after
``duration``, or as soon as the pen is lost or the plant faults); what was
recorded up to then is kept.
"""

from __future__ import annotations

import math
import time

from tqdm import tqdm

from pen_common.core import wire
from pen_common.core.params import Config, ConfigError, check_duration, steps_per
from pen_controller_node.core.select import Controller, make_controller
from pen_estimator_node.core.estimator import PoseEstimator
from pen_hand.core.trajectory import Trajectory, TrajectoryBuilder
from pen_sim_node.core.plant import Plant, PlantFault, record_columns
from pen_sim_node.core.schedule import RunSchedule
from pen_sim_node.core.sensors import SensorLayer

__all__ = ["check_continuous", "run"]


def check_continuous(cfg: Config, controller: Controller):
    """The controller's per-step function when ``manipulation.rate`` is ``continuous``, else None.

    Raises
    ------
    ConfigError
        ``continuous`` with something it cannot honour: a controller without
        ``between_samples`` (``kind: predictive``), a motor delay, or a control
        period longer than the sensor period.
    """
    if cfg.controller.manipulation.rate != "continuous":
        return None
    name = "parameter 'pen_controller.manipulation.rate' = 'continuous'"
    between = getattr(controller, "between_samples", None)
    if between is None:
        raise ConfigError(f"{name}: the {controller.kind!r} controller has no per-step law; allowed: sampled")
    delay = cfg.sim.hand.command_delay
    if delay.samples != 0 or delay.jitter != "none":
        raise ConfigError(
            f"{name}: needs commands applied when computed, but pen_sim.hand.command_delay_samples = "
            f"{delay.samples!r}, command_delay_jitter = {delay.jitter!r}; "
            f"allowed: sampled, or no motor delay (0, none)"
        )
    timing = cfg.world.timing
    if steps_per(timing.control_period, timing.sensor_period) != 1:
        raise ConfigError(
            f"{name}: re-evaluates at every physics step, but timing.control_period = "
            f"{timing.control_period!r} holds several sensor periods; allowed: sampled, or "
            f"control_period = sensor_period = {timing.sensor_period!r}"
        )
    return between


def _advance_continuous(plant: Plant, between, perception, estimate, steps: int) -> None:
    """One sensor period, one physics step at a time, the command re-evaluated before each step after the first."""
    plant.advance(1)
    for _ in range(steps - 1):
        plant.apply_between_samples(between(perception, estimate, plant.t_ns))
        plant.advance(1)


def run(
    cfg: Config,
    duration: float | None = None,
    record_rate_hz: float | None = 1000.0,
    progress: bool = False,
    *,
    samples: bool = True,
    controller: Controller | None = None,
    sensors: SensorLayer | None = None,
) -> Trajectory:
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
    samples : bool
        Record every sample's truth, perception, estimate, command and reference (the
        trajectory's per-sample groups).  False: those groups stay empty (no ``t``, so
        :meth:`Trajectory.summary` gives no estimator errors) and only the fine rows and the
        outcome are kept, for a caller that reads nothing else (a sweep's point: a third of
        its Python time per sample was this recording); the run itself is the same.
    controller : Controller, optional
        A controller object to run instead of the one ``pen_controller.kind`` selects (the
        interface of :class:`pen_controller_node.core.select.Controller`); it is reset first.
    sensors : SensorLayer, optional
        A sensor layer to run instead of ``SensorLayer(cfg)`` (e.g. one whose delivery
        stalls, ``scripts/stall_study.py``); it is reset first.

    Returns
    -------
    Trajectory
    """
    duration = check_duration(cfg.run.duration if duration is None else duration)
    timing = cfg.world.timing
    sensor_period, dt = timing.sensor_period, timing.physics_step
    schedule = RunSchedule.for_duration(duration, sensor_period)
    n_samples = schedule.n_samples
    assert n_samples is not None  # check_duration: > 0, so the schedule is bounded
    record_every = 0
    capacity = 0
    if record_rate_hz:
        if not (math.isfinite(record_rate_hz) and record_rate_hz > 0):
            raise ConfigError(f"parameter 'record_rate_hz' = {record_rate_hz!r}: allowed: a finite number > 0 [Hz]")
        record_every = max(1, int(round(1.0 / (record_rate_hz * dt))))
        capacity = (n_samples * int(round(sensor_period / dt))) // record_every + 2
    plant = Plant(cfg, record_every=record_every, record_capacity=capacity)
    if sensors is None:
        sensors = SensorLayer(cfg)
    else:
        sensors.reset()
    estimator = PoseEstimator(cfg)
    if controller is None:
        controller = make_controller(cfg)
    else:
        controller.reset()
    between = check_continuous(cfg, controller)
    steps = plant.steps_per_sample
    roundtrip = wire.estimate_roundtrip

    record = TrajectoryBuilder()
    add = record.add if samples else None
    lost_reason = fault = None
    t_lost = None
    bar = None
    if progress:
        bar = tqdm(total=n_samples, unit="sample", desc="closed loop")
    wall0 = time.perf_counter()
    k = 0
    while True:
        truth = plant.truth()  # 1
        perception = sensors.sample(truth)  # 2
        estimate = roundtrip(estimator.update(perception))  # 3
        command = controller.update(perception, estimate, truth.t_ns)  # 4
        if add is not None:
            add(truth, perception, estimate, command, controller.reference(truth.t_ns * 1e-9))
        if not schedule.advance_after_sample(lost_reason):
            break
        plant.set_command(command)  # 5
        try:
            if between is None:
                plant.advance(steps)
            else:
                _advance_continuous(plant, between, perception, estimate, steps)
        except PlantFault as exc:
            fault = str(exc)
            break
        k += 1
        if bar is not None:
            bar.update(1)
        lost_reason = plant.lost_reason()
        if lost_reason is not None:
            t_lost = plant.t
        if not schedule.sample_after_advance(k):
            break
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.close()
    return record.build(
        record_columns(plant.recorded()),
        cfg,
        pen_lost=lost_reason is not None,
        t_lost=t_lost,
        lost_reason=lost_reason,
        fault=fault,
        wall_s=wall,
        t_end=plant.t,
        meta={
            "steps_per_sample": steps,
            "record_every": record_every,
            "source": cfg.source,
            "controller": controller.kind,
            # every contact mode switch of the run (begin, end, stick, slip; both fingertips)
            "contact_switches": plant.contact_switches(),
        },
        timing={"command_age_ns": plant.command_ages_ns, "commands_held": plant.command_line.held},
    )
