"""The timing table's closed loops (docs/model.md, "Timing"; ``scripts/timing_table.py`` prints them).

Sensing, estimation and control at the physics rate, at 1 kHz and at 100 Hz (sensor period =
control period), with eq 5.1's finger servo in the hand (physics rate, the default) or in the
controller (at the control rate, hand servo off); and the grasp loop's gain margin, eq 5.3's
K_p,δ scaled up until the grasp is lost.  Each is one in-process run of the default oscillation,
independent of the others, so they run on :func:`pen_lab.core.executor.executor`'s workers: the
same runs, in the same order, whatever the workers.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Iterator

from pen_common.core.params import Config
from pen_hand.core.inprocess import run
from pen_lab.core.executor import Backend, executor

__all__ = ["MARGIN_FACTORS", "RATES", "SERVO_IN_CONTROLLER", "margin_overrides", "run_summaries", "variants"]

#: the overrides that move eq 5.1's servo from the hand into the controller
SERVO_IN_CONTROLLER = {
    "pen_sim.hand.servo.center_stiffness": 0.0,
    "pen_sim.hand.servo.center_damping": 0.0,
    "pen_sim.hand.servo.finger_damping": 0.0,
    "pen_controller.finger_servo.enabled": True,
}
#: the gain margin's factors m on eq 5.3's K_p,δ
MARGIN_FACTORS = (1, 2, 3, 4, 5, 6, 8)
#: the rows' sensor = control rates, by label (None: the physics step of the configuration)
RATES = {"physics rate": None, "1 kHz": 1e-3, "100 Hz": 1e-2}


def variants(physics_step: float, labels: tuple[str, ...] = tuple(RATES)) -> Iterator[tuple[str, str, float, dict]]:
    """(servo placement, rate label, period [s], overrides) of each row of the rates table."""
    for servo in ("hand", "controller"):
        for label, period in RATES.items():
            if label not in labels:
                continue
            period = physics_step if period is None else period
            over = {"timing.sensor_period": period, "timing.control_period": period}
            if servo == "controller":
                over.update(SERVO_IN_CONTROLLER)
            yield servo, label, period, over


def margin_overrides(gain: float) -> Iterator[tuple[float, float, dict]]:
    """(factor m, period [s], overrides) of each cell of the gain-margin table, row by row."""
    for m in MARGIN_FACTORS:
        for period in (1e-2, 1e-3):
            yield (
                m,
                period,
                {
                    "timing.sensor_period": period,
                    "timing.control_period": period,
                    "pen_controller.grasp.gain": m * gain,
                },
            )


def _summary(cfg: Config, duration: float) -> dict:
    return run(cfg, duration=duration).summary()


def run_summaries(
    configs: list[Config], duration: float, jobs: int | Backend | None = None
) -> Iterator[tuple[int, dict]]:
    """The in-process run of each configuration, in the order of ``configs``.

    Parameters
    ----------
    configs : list of Config
        One validated configuration per run.
    duration : float
        Simulated seconds of each run [s] (a lost pen ends a run sooner).
    jobs : int or Backend, optional
        Local worker processes (default: every core, at most one per run), 1 in this process, or a
        :class:`~pen_lab.core.executor.Backend` (a Dask cluster).

    Yields
    ------
    tuple of (int, dict)
        ``(i, summary)``: :meth:`pen_hand.core.trajectory.Trajectory.summary` of ``configs[i]``'s
        run, each as soon as it and every run before it are done.  The same numbers whatever
        ``jobs``, but ``wall_s`` and ``realtime_factor`` (the run's own loop, where it ran).

    Raises
    ------
    Exception
        A run's own, once the runs under way have ended; the runs not started are cancelled
        (and so they are when the consumer stops early).
    """
    done: dict[int, dict] = {}
    following = 0
    with executor(jobs, tasks=len(configs)) as ex:
        for i, summary in ex.imap_unordered(_summary, [(cfg, duration) for cfg in configs]):
            done[i] = summary
            while following in done:
                yield following, done.pop(following)
                following += 1
