"""Sensing stalls in the in-process loop (no rclpy): does the pen survive when samples stop
arriving for a while?  [A-control-clock]

In the real-time graph on a busy machine the sensing pipeline stalls now and then (gaps of about
100 ms between ``pen_sim`` and ``pen_sensors`` were measured, ``benchmarks/realtime_load.py
--keep DIR``).  :class:`StalledSensors` reproduces that deterministically: from ``START_S``, for
the first ``stall_s`` of every ``every_s``, no new sample is delivered (the newest one stays the
last delivered).  Two schedulings of the same controller core are compared by :func:`one`:

* ``answers samples`` (:class:`AnswersSamples`): a command only when a new sample arrives; in
  between the hand holds the last command (the real-time ``pen_controller`` before its control
  clock);
* ``control clock``: a command at every tick from the newest sample, predicted forward over its
  age (what the in-process loop always does, and the real-time node does with its control clock).

``scripts/stall_study.py`` is the command line.
"""

from __future__ import annotations

from pen_common.core.records import Command, Estimate, Perception
from pen_controller_node.core.select import Controller, make_controller
from pen_hand.core.inprocess import run
from pen_sim_node.core.sensors import SensorLayer

__all__ = ["START_S", "SCHEDULINGS", "StalledSensors", "AnswersSamples", "one"]

#: the two schedulings :func:`one` compares
SCHEDULINGS = ("answers samples", "control clock")

#: s, no stall before the grasp has settled
START_S = 1.0


class StalledSensors(SensorLayer):
    """A sensor layer whose delivery stalls for ``stall_s`` of every ``every_s`` from ``START_S``."""

    def __init__(self, cfg, stall_s: float, every_s: float):
        super().__init__(cfg)
        self.stall_s, self.every_s = stall_s, every_s

    def reset(self) -> None:
        super().reset()
        self.delivered: Perception | None = None
        self.stalled_samples = 0

    def sample(self, truth) -> Perception:
        fresh = super().sample(truth)  # sensed (and its noise drawn) whether delivered or not
        t = truth.t_ns * 1e-9
        if self.delivered is not None and t >= START_S and (t - START_S) % self.every_s < self.stall_s:
            self.stalled_samples += 1
            return self.delivered
        self.delivered = fresh
        return fresh


class AnswersSamples:
    """The wrapped controller, run only when a new sample arrives (the hand holds its last command)."""

    def __init__(self, inner: Controller):
        self.inner = inner
        self.kind = inner.kind

    def reset(self) -> None:
        self.inner.reset()
        self.last_t_ns: int | None = None
        self.last: Command | None = None

    def reference(self, t: float) -> tuple[float, float]:
        return self.inner.reference(t)

    def update(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        if self.last is not None and perception.t_ns == self.last_t_ns:
            return self.last  # the same stamp: the hand sees nothing new and holds
        self.last_t_ns = perception.t_ns
        self.last = self.inner.update(perception, estimate, now_ns)
        return self.last


def one(cfg, stall_ms: int, every: float, duration: float, scheduling: str) -> dict:
    """One in-process run of ``duration`` s with stalls of ``stall_ms`` every ``every`` s; its outcome."""
    if scheduling not in SCHEDULINGS:
        raise ValueError(f"scheduling {scheduling!r}: allowed: {', '.join(SCHEDULINGS)}")
    sensors = StalledSensors(cfg, stall_ms * 1e-3, every)
    inner = make_controller(cfg)
    controller = AnswersSamples(inner) if scheduling == "answers samples" else inner
    traj = run(cfg, duration, record_rate_hz=None, controller=controller, sensors=sensors)
    s = traj.summary()
    return {
        "stall_ms": stall_ms,
        "every_s": every,
        "scheduling": scheduling,
        "kind": cfg.controller.kind,
        "pen_lost": bool(s["pen_lost"]),
        "t_lost": s.get("t_lost"),
        "held_s": s["t_lost"] if s["pen_lost"] else s["duration_sim_s"],
        "q_max": s["q_max"],
        "stalled_samples": sensors.stalled_samples,
    }
