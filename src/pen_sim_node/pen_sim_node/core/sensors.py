"""The hand's senses: the 14 perceived variables of study section 3.3.

Plain Python, no rclpy: :class:`SensorLayer` runs in-process and behind the
``pen_sensors`` node.  It reads the plant's ground truth once per sensor period
T_s (the mechanoreceptor sampling of §4.1) and produces a
:class:`~pen_common.core.records.Perception`:

* contact angles α̂, α̂' and their rates (Merkel cells, §3.1.2; variables 1-4),
* the force felt by each fingertip (Meissner corpuscles, §3.1.1; variables 5-8),
  given as a fingertip force/torque sensor gives it: the force of the pen *on
  the finger* in the hand frame 2.  :func:`pen_common.core.perception.normal_force`
  and :func:`~pen_common.core.perception.tangential_force` resolve it along the contact,
* finger positions and velocities, wrist angle and rate (Ruffini endings and
  muscle spindles, §3.1.3 and §3.2; variables 9-14).

A contact exists for the senses only while its normal force is felt, i.e. the
true normal force exceeds ``pen_sensors.force_threshold`` (the receptor's
threshold acts on the stimulus); otherwise its α, α̇ and forces are NaN.
Optional imperfections, each off by default (``pen_sensors`` section): Gaussian
noise per channel (seeded, reproducible), quantisation, and an inbound delay of
whole sensor periods, fixed or jittered per sample
(:class:`pen_common.core.latency.LatencyLine`).  Every perception carries the
time it stands for, the instant it was sensed: a delayed one arrives with its
old stamp, so its consumer knows its age (docs/model.md, "Sensing").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pen_common.core.latency import LatencyLine
from pen_common.core.params import Config
from pen_common.core.perception import contact_axes, normal_force, resolve_force, tangential_force  # noqa: F401 (re-exported)
from pen_common.core.records import Perception, PlantTruth

NAN = float("nan")


def _quantise(value: float, step: float) -> float:
    return round(value / step) * step if step > 0.0 else value


class SensorLayer:
    """Samples :class:`PlantTruth` into :class:`Perception` (section 3.3).

    Parameters
    ----------
    cfg : Config
        Validated configuration; reads the ``pen_sensors`` section.
    """

    # order of the 16 noise draws of one sample (fixed, so a seed gives one stream)
    _CHANNELS = (
        "angle",
        "angle",
        "angle_rate",
        "angle_rate",
        "force",
        "force",
        "force",
        "force",
        "position",
        "position",
        "wrist_angle",
        "velocity",
        "velocity",
        "wrist_rate",
    )

    def __init__(self, cfg: Config):
        s = cfg.sensors
        self.force_threshold = float(s.force_threshold)
        self.seed = int(s.noise.seed)
        self.noise_std = np.array([getattr(s.noise, c) for c in self._CHANNELS], dtype=float)
        self.noisy = bool(np.any(self.noise_std > 0.0))
        self.q_angle = float(s.quantization.angle)
        self.q_force = float(s.quantization.force)
        self.q_position = float(s.quantization.position)
        self.quantised = self.q_angle > 0.0 or self.q_force > 0.0 or self.q_position > 0.0
        self.line: LatencyLine[Perception] = LatencyLine(s.delay)
        self.reset()

    def reset(self) -> None:
        """Empty the delay line and restart the noise and jitter streams from their seeds."""
        self.rng = np.random.default_rng(self.seed)
        self.line.reset()

    def sense(self, truth: PlantTruth) -> list[Any]:
        """What is felt of ``truth`` now (noise and quantisation, no delay).

        Returns
        -------
        list
            The :class:`Perception` fields after ``t_ns``, in order: the two
            contact flags, then α̂, α̂', α̂̇, α̂̇', F_2 (x, y), F_2' (x, y), r̂,
            r̂', θ̂, r̂̇, r̂̇', θ̂̇ (forces on the fingers, hand frame 2).
        """
        cu, cl = truth.contacts
        felt_u = cu.active and cu.normal_force > self.force_threshold
        felt_l = cl.active and cl.normal_force > self.force_threshold
        v = [
            cu.angle,
            cl.angle,
            cu.angle_rate,
            cl.angle_rate,
            cu.force_x,
            cu.force_y,
            cl.force_x,
            cl.force_y,
            truth.finger_upper,
            truth.finger_lower,
            truth.wrist_angle,
            truth.finger_upper_rate,
            truth.finger_lower_rate,
            truth.wrist_rate,
        ]
        if self.noisy:
            # always draw all 14 so the stream does not depend on which contacts are felt
            e = self.rng.standard_normal(14) * self.noise_std
            v = [a + b for a, b in zip(v, e.tolist())]
        if self.quantised:
            qa, qf, qp = self.q_angle, self.q_force, self.q_position
            v = [
                _quantise(v[0], qa),
                _quantise(v[1], qa),
                v[2],
                v[3],
                _quantise(v[4], qf),
                _quantise(v[5], qf),
                _quantise(v[6], qf),
                _quantise(v[7], qf),
                _quantise(v[8], qp),
                _quantise(v[9], qp),
                _quantise(v[10], qa),
                v[11],
                v[12],
                v[13],
            ]
        if not felt_u:
            v[0] = v[2] = v[4] = v[5] = NAN
        if not felt_l:
            v[1] = v[3] = v[6] = v[7] = NAN
        return [felt_u, felt_l] + v

    def sample(self, truth: PlantTruth) -> Perception:
        """The perception delivered at ``truth.t_ns``.

        Without a delay, what is sensed now; with one, the newest sample that
        has arrived (stamped with the time it was sensed), or the last one
        again when nothing newer arrived (the first sample counts as there
        from the start).
        """
        delivered, _ = self.line.send(Perception(truth.t_ns, *self.sense(truth)))
        return delivered
