"""Section 6.1's simplified system: the wrist's rotation θ imposed as a harmonic motion.

The study linearises the pen in the grasp "considered to have an imposed
trajectory on the wrist's rotation, θ" (section 6.1, Figure 6.2) and finds the
rolling resonance of eq 6.6.  This experiment runs exactly that system on the
full nonlinear plant (contact and friction of section 2): the wrist follows
θ_r = A sin(ωt) through a stiff position servo (bandwidth far above 60 rad/s,
updated every ``servo_steps`` physics steps) and the fingers hold the pen
with the grasp impedance of eq 5.3 on the *true* penetration.  No estimator and
no eq 5.10 loop: it isolates the pen's own dynamics in the grasp from the
controller, to tell which of the study's results the plant itself produces.

Not the study's controller; a diagnostic beside it (docs/model.md,
"Experiments and calibration").
"""

from __future__ import annotations

import math
import time

import numpy as np

from pen_common.core.records import Command
from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION
from pen_lab.core.experiments.sweep_point import evaluate
from pen_lab.core.experiments.sweep_spec import point_config
from pen_sim_node.core import layout as K
from pen_sim_node.core.plant import Plant, PlantFault

__all__ = ["run_imposed", "imposed_point"]


def run_imposed(
    cfg,
    omega: float,
    amplitude: float = AMPLITUDE,
    duration: float = DURATION,
    servo_bandwidth: float = 400.0,
    servo_steps: int = 10,
):
    """Simulate the imposed-wrist system; returns a Trajectory-like object with
    ``fine``, ``summary()`` (q_max, theta_max, pen_lost, t_lost, lost_reason, fault).

    The plant's rows are recorded once per servo update (every ``servo_steps``
    physics steps), whatever a sweep's record rate.
    """
    world, grasp = cfg.world, cfg.controller.grasp
    dt = world.timing.physics_step
    J = world.base.inertia + 2 * world.finger.inertia + 2 * world.finger.mass * cfg.sim.initial.finger_upper**2
    kw = J * servo_bandwidth**2
    dw = 2.0 * J * servo_bandwidth
    dr, kp = grasp.penetration_ref, grasp.gain
    n = int(round(duration / dt))
    # the kernel records every k-th step of each advance() call: record the
    # last step of each servo update (servo_steps * dt apart)
    plant = Plant(cfg, record_every=servo_steps, record_capacity=n // servo_steps + 2)
    lost = fault = None
    t_lost = None
    steps_per_sample = plant.steps_per_sample
    t0 = time.perf_counter()
    k = 0
    fu = fl = 0.0
    while k < n:
        tr = plant.truth()
        t = tr.t
        if k % steps_per_sample == 0:
            # grasp impedance eq 5.3 on the true penetration, at the sensor rate
            fu = -kp * (dr - tr.contacts[0].penetration)
            fl = -kp * (dr - tr.contacts[1].penetration)
        th_r = amplitude * math.sin(omega * t)
        th_rd = amplitude * omega * math.cos(omega * t)
        torque = kw * (th_r - tr.wrist_angle) + dw * (th_rd - tr.wrist_rate)
        plant.set_command(Command(torque, fu, fl))
        try:
            plant.advance(servo_steps)
        except PlantFault as exc:
            fault = str(exc)
            break
        k += servo_steps
        if k % steps_per_sample == 0:
            lost = plant.lost_reason()
            if lost is not None:
                t_lost = plant.t
                break
    rows = plant.recorded()
    return _ImposedRun(rows, lost, t_lost, fault, time.perf_counter() - t0)


class _ImposedRun:
    """What :func:`run_imposed` returns: the plant's rows and how the run ended."""

    def __init__(self, rows, lost, t_lost, fault, wall):
        self.fine = np.asarray(rows)
        self.lost_reason, self.t_lost, self.fault, self.wall_s = lost, t_lost, fault, wall

    def summary(self) -> dict:
        """q_max, theta_max over the rows, and the loss / fault of the run."""
        r = self.fine
        q = np.abs(r[:, K.REC["pen_angle"]]) if len(r) else np.zeros(0)
        th = np.abs(r[:, K.REC["wrist_angle"]]) if len(r) else np.zeros(0)
        return {
            "q_max": float(q.max()) if q.size else float("nan"),
            "theta_max": float(th.max()) if th.size else float("nan"),
            "pen_lost": self.lost_reason is not None,
            "t_lost": self.t_lost,
            "lost_reason": self.lost_reason,
            "fault": self.fault,
        }


def imposed_point(cfg, spec, omega: float) -> dict:
    """A sweep point of the imposed-wrist system (``point_fn`` of :func:`run_sweep`)."""
    t0 = time.perf_counter()
    pcfg = point_config(cfg, spec, omega)
    d = spec.duration_at(omega)
    traj = run_imposed(pcfg, omega, spec.amplitude, d)
    row = evaluate(traj, omega, spec.amplitude, d, spec.settle_at(omega), cfg=pcfg)
    row["wall_s"] = time.perf_counter() - t0
    row["runner"] = "imposed-wrist"
    return row
