"""Open-loop exercises of the plant alone (no sensing, estimation or control).

:func:`driven_grasp` is the reference workload of the convergence study and of
``benchmarks/plant_speed.py``: the pen squeezed with the eq 5.5 force while the
wrist is driven by a stiff joint-space PD towards ``amplitude * sin(omega t)``.
It is a test driver of the plant, not the study's controller (that is
``pen_controller_node.core.controller``).
"""

from __future__ import annotations

import math

import numpy as np

from pen_common.core.params import Config
from pen_common.core.records import Command
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant

DRIVE_PERIOD = 1e-3  # s, how often the driver updates its command


def driven_grasp(
    cfg: Config,
    duration: float = 5.0,
    amplitude: float = 0.3,
    omega: float = 19.0,
    wrist_stiffness: float = 0.01,
    wrist_damping: float = 2e-4,
    record_period: float = 1e-3,
) -> tuple[Plant, np.ndarray]:
    """Squeeze the pen with m g / (2 μ_d) per finger and swing the wrist.

    Parameters
    ----------
    duration : float
        Simulated seconds.
    amplitude, omega : float
        Wrist reference θ_r = amplitude sin(omega t) [rad, rad/s].
    wrist_stiffness, wrist_damping : float
        PD gains of the driver [N m/rad, N m s/rad].
    record_period : float
        Period of the recorded rows [s]; a multiple of the physics step.

    Returns
    -------
    plant, rows : Plant, ndarray
        The plant at the end and its recorded rows (kernel.NREC columns).
    """
    world = cfg.world
    dt = world.timing.physics_step
    per_drive = int(round(DRIVE_PERIOD / dt))
    per_rec = int(round(record_period / dt))
    if per_drive * dt != DRIVE_PERIOD and abs(per_drive * dt - DRIVE_PERIOD) > 1e-12:
        raise ValueError(f"timing.physics_step = {dt!r}: must divide the driver period {DRIVE_PERIOD} s")
    n_drive = int(round(duration / DRIVE_PERIOD))
    plant = Plant(cfg, record_every=per_rec, record_capacity=n_drive * per_drive // per_rec + 1)
    squeeze = world.pen.mass * world.gravity / (2 * cfg.sim.friction.mu_dynamic)
    y = plant.y
    for k in range(n_drive):
        t = k * DRIVE_PERIOD
        torque = wrist_stiffness * (amplitude * math.sin(omega * t) - y[K.TH]) - wrist_damping * y[K.VTH]
        plant.set_command(Command(torque, -squeeze, -squeeze))
        plant.advance(per_drive)
        if plant.lost_reason():
            break
    return plant, plant.recorded()
