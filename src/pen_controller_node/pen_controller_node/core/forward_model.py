"""The predictive controller's forward model, compiled (numba; no rclpy).

:func:`roll` is the inner loop of
:meth:`pen_controller_node.core.predictive.PredictiveController.predict`: the
two-mass model of the pen and the wrist rolled forward under the torques
already sent, each acting from its issue time plus a latency.  The online
latency identifier rolls it once per candidate latency per sample (26 rolls
of up to 0.25 s in 1 ms steps each), which in Python cost more than the whole
plant; compiled it is the same arithmetic in the same order (no fast-math, so
no fused multiply-adds: the trajectories are bit for bit those of the Python
loop it replaces).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["roll", "roll_many", "torque_history", "warm_up"]


def torque_history(sent) -> tuple[np.ndarray, np.ndarray]:
    """The sent commands as arrays: issue times [ns] (int64) and wrist torques [N m]."""
    if not sent:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    issued, values = zip(*sent, strict=True)
    return np.asarray(issued, dtype=np.int64), np.asarray(values, dtype=np.float64)


@njit(cache=True)
def roll(
    th, thd, q, qd, t0_ns, t1_ns, issued, values, latency_ns, kc, cc, pen_inertia, inertia, step_ns
):  # pragma: no cover
    """(θ, θ̇, q, q̇) rolled from ``t0_ns`` to ``t1_ns`` by semi-implicit Euler in steps of at most ``step_ns``.

    The torque of the hand on the pen is ``kc (θ - q) + cc (θ̇ - q̇)``; the
    wrist torque is piecewise constant, ``values[i]`` from ``issued[i] +
    latency_ns`` (``issued`` increasing), 0 before the first.
    """
    if t1_ns <= t0_ns:
        return th, thd, q, qd
    n = issued.size
    torque = 0.0
    idx = 0
    while idx < n and issued[idx] + latency_ns <= t0_ns:
        torque = values[idx]
        idx += 1
    t = t0_ns
    while t < t1_ns:
        nxt = t1_ns
        if idx < n and issued[idx] + latency_ns < nxt:
            nxt = issued[idx] + latency_ns
        while t < nxt:
            h_ns = min(step_ns, nxt - t)
            h = h_ns * 1e-9
            tau = kc * (th - q) + cc * (thd - qd)
            thd += h * (torque - tau) / inertia
            qd += h * tau / pen_inertia
            th += h * thd
            q += h * qd
            t += h_ns
        while idx < n and issued[idx] + latency_ns <= t:
            torque = values[idx]
            idx += 1
    return th, thd, q, qd


@njit(cache=True)
def roll_many(
    th, thd, q, qd, t0_ns, t1_ns, issued, values, latencies_ns, kc, cc, pen_inertia, inertia, step_ns
):  # pragma: no cover
    """:func:`roll` once per latency of ``latencies_ns``: the (θ, θ̇) each ends at, as two arrays."""
    n = latencies_ns.size
    th_out = np.empty(n)
    thd_out = np.empty(n)
    for j in range(n):
        a, b, _, _ = roll(
            th, thd, q, qd, t0_ns, t1_ns, issued, values, latencies_ns[j], kc, cc, pen_inertia, inertia, step_ns
        )
        th_out[j] = a
        thd_out[j] = b
    return th_out, thd_out


_warm = False


def warm_up() -> None:
    """Load (or compile) :func:`roll` and :func:`roll_many` now, with the argument types the controller
    passes: the first call costs 0.2 s (cache load) to minutes (a compile), which a real-time
    controller must not pay on its first sample (it did: 474 ms late, 47 commands behind)."""
    global _warm
    if _warm:
        return
    issued, values = np.zeros(1, dtype=np.int64), np.zeros(1)
    roll(0.0, 0.0, 0.0, 0.0, 0, 10, issued, values, 0, 1.0, 0.1, 1e-5, 1e-5, 100_000)
    roll_many(0.0, 0.0, 0.0, 0.0, 0, 10, issued, values, np.zeros(2, dtype=np.int64), 1.0, 0.1, 1e-5, 1e-5, 100_000)
    _warm = True
