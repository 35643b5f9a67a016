"""Where one calibration evaluation's time goes: timers around the parts of every closed-loop run.

Used by ``scale_speed.py --breakdown``.  The kernel module's ``advance`` is wrapped (so every
call the plant makes is timed: the physics steps of each sensor period, and the zero-step
contact evaluation of :meth:`pen_sim_node.core.plant.Plant.truth`), and so are the sweep
point's configuration, run and row (:mod:`pen_lab.core.experiments.sweep_point`).  The
timers are ``time.perf_counter`` (a system call per read of the CPU clock would cost more
than the small parts); each part is then given as its share of the evaluation's CPU time.
"""

from __future__ import annotations

import time
from contextlib import contextmanager


@contextmanager
def _wrapped(module, name: str, make):
    original = getattr(module, name)
    setattr(module, name, make(original))
    try:
        yield
    finally:
        setattr(module, name, original)


def breakdown(tasks, evaluate) -> dict:
    """CPU seconds per evaluation of ``evaluate(*task)`` over ``tasks``, by part.

    Returns
    -------
    dict
        ``cpu_s_per_eval``; ``parts``, each in CPU seconds per evaluation: ``kernel_steps``
        (physics steps), ``kernel_truth`` (the zero-step contact evaluation per sample),
        ``loop_python`` (the rest of the closed loop's per-sample work: the truth record,
        senses, estimator, wire round trip, controller, command line, loss test),
        ``run_setup_and_arrays`` (building the plant, senses, estimator and controller, and the
        trajectory's arrays), ``point_config``, ``row_metrics`` (the sweep row: period
        classes, spectrum, squareness, penetration, resonance) and ``scoring`` (the claims,
        and what else the evaluation does); ``samples`` and ``steps`` per evaluation.
    """
    from pen_lab.core.experiments import sweep_point
    from pen_sim_node.core import kernel

    pc = time.perf_counter
    acc = dict.fromkeys(("kernel_steps", "kernel_truth", "loop", "run", "point_config", "row_metrics"), 0.0)
    counts = {"samples": 0, "steps": 0}

    def timed_advance(advance):
        def call(*args):
            t0 = pc()
            out = advance(*args)
            dt = pc() - t0
            if args[4][kernel.P_DT] == 0.0:  # the parameters P with a zero step: Plant.truth's evaluation
                acc["kernel_truth"] += dt
                counts["samples"] += 1
            else:
                acc["kernel_steps"] += dt
                counts["steps"] += out[1]
            return out

        return call

    def timed(key, fn, loop=False):
        def call(*a, **k):
            t0 = pc()
            out = fn(*a, **k)
            acc[key] += pc() - t0
            if loop:
                acc["loop"] += out.wall_s
            return out

        return call

    with (
        _wrapped(kernel, "advance", timed_advance),
        _wrapped(sweep_point, "run", lambda f: timed("run", f, loop=True)),
        _wrapped(sweep_point, "point_config", lambda f: timed("point_config", f)),
        _wrapped(sweep_point, "evaluate", lambda f: timed("row_metrics", f)),
    ):
        c0, w0 = time.process_time(), pc()
        for task in tasks:
            evaluate(*task)
        cpu, wall = time.process_time() - c0, pc() - w0
    n = len(tasks)
    kernel_s = acc["kernel_steps"] + acc["kernel_truth"]
    parts = {
        "kernel_steps": acc["kernel_steps"],
        "kernel_truth": acc["kernel_truth"],
        "loop_python": acc["loop"] - kernel_s,
        "run_setup_and_arrays": acc["run"] - acc["loop"],
        "point_config": acc["point_config"],
        "row_metrics": acc["row_metrics"],
    }
    parts["scoring"] = wall - sum(parts.values())
    # wall-clock timers, scaled to the CPU time the evaluations took (a loaded machine stretches all alike)
    scale = cpu / wall if wall > 0 else 1.0
    return {
        "cpu_s_per_eval": round(cpu / n, 4),
        "parts": {k: round(v * scale / n, 4) for k, v in parts.items()},
        "samples": counts["samples"] // n,
        "steps": counts["steps"] // n,
    }
