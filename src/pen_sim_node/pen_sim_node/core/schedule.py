"""Which samples a run has and when it ends: the one rule for every runner (no rclpy).

A run of ``duration`` has ``n = round(duration / T_s)`` samples k = 0 .. n - 1
(duration × rate of them).  After sample k is out, its command drives the
plant one sensor period, to t_{k+1}; the run ends

* when the plant reaches t_n = duration (not sampled: the last command's period is simulated),
* when the pen is found lost after a period: that sample is the last one
  (recorded, its command computed but never applied), or
* when the plant faults (the state turned non-finite).

The in-process loop (``pen_hand.core.inprocess.run``) and the simulator node
(``pen_sim``) both ask a :class:`RunSchedule`, so a run of the node graph has
exactly the samples of the in-process run.
"""

from __future__ import annotations

__all__ = ["RunSchedule"]


class RunSchedule:
    """The end-of-run rule (see the module docstring).

    Parameters
    ----------
    n_samples : int or None
        Samples of the run; None: unbounded (until stopped or the pen is lost).
    """

    def __init__(self, n_samples: int | None):
        self.n_samples = n_samples

    @classmethod
    def for_duration(cls, duration: float, sensor_period: float) -> RunSchedule:
        """The schedule of ``duration`` seconds (0 or less: unbounded)."""
        if duration <= 0.0:
            return cls(None)
        return cls(max(1, int(round(duration / sensor_period))))

    def advance_after_sample(self, lost_reason: str | None) -> bool:
        """After a sample is out: does its command drive the plant? Not once the pen is lost."""
        return lost_reason is None

    def sample_after_advance(self, k: int) -> bool:
        """After the plant reached t_k: is sample k taken? Not at t_n (the end)."""
        return self.n_samples is None or k < self.n_samples
