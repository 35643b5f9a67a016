"""The collocated wrist servo, a reading of eq 5.10 (docs/model.md [A-readings]), by bandwidth and damping.

``manipulation.feedback: wrist`` with ``rate_reference: false`` is the servo
``T = K (q_r - θ̂) - D θ̂̇``; written as a second-order loop of bandwidth ω_w and
damping ratio ζ on the hand-and-pen inertia J it is ``K = J ω_w²``, ``D = 2 ζ J ω_w``.
"""

from __future__ import annotations

__all__ = ["servo_inertia", "SERVO_INERTIA_KEYS", "servo_overrides", "servo_gain"]

#: the parameters :func:`servo_inertia` reads, by how their dotted names end (a caller that caches J per set
#: keys it on these)
SERVO_INERTIA_KEYS = ("base.inertia", "finger.inertia", "finger.mass", "pen.inertia", "initial.finger_upper")


def servo_inertia(cfg, base_inertia: float | None = None) -> float:
    """J = I_b + 2 (I_f + m_f r0²) + I_z,p: base, fingers (at the initial grasp r0) and pen about the wrist axis [kg m²].

    ``base_inertia``: I_b instead of the configuration's (a set that fits only I_b, without a configuration of its own).
    """
    world = cfg.world
    r0 = cfg.sim.initial.finger_upper
    i_b = world.base.inertia if base_inertia is None else base_inertia
    return i_b + 2.0 * (world.finger.inertia + world.finger.mass * r0 * r0) + world.pen.inertia


def servo_overrides(cfg, omega_w: float, zeta: float) -> dict:
    """The servo of bandwidth ω_w [rad/s] and damping ratio ζ as parameter overrides (gains in N m/rad)."""
    j = servo_inertia(cfg)
    return {
        "pen_controller.manipulation.feedback": "wrist",
        "pen_controller.manipulation.rate_reference": False,
        "pen_controller.manipulation.gain_units": "N_m_per_rad",
        "pen_controller.manipulation.stiffness": j * omega_w**2,
        "pen_controller.manipulation.damping": 2.0 * zeta * j * omega_w,
    }


def servo_gain(omega: float, omega_w: float, zeta: float) -> float:
    """|θ/q_r| of the servo on J alone (no pen contact) at the forcing frequency ω."""
    return omega_w**2 / abs(complex(omega_w**2 - omega**2, 2.0 * zeta * omega_w * omega))
