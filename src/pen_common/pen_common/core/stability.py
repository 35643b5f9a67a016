"""The largest physics step the semi-implicit Euler integrator can take with given parameters (no rclpy).

docs/model.md, "Integrator stability", derives it.  Each stiff mode of the
plant is a mass m on a spring k with a damper c; semi-implicit (symplectic)
Euler, v += dt (-k x - c v)/m, x += dt v, is stable iff ω² dt² + 2 γ dt < 4
(ω² = k/m, γ = c/m: the Jury conditions of its 2×2 step matrix, whose
determinant is 1 - γ dt), i.e. dt < 4 / (γ + sqrt(γ² + 4 ω²)).  The modes:

* **contact** (eqs 2.1-2.2) of the held pen: at the grasp's penetration δ* of
  eq 5.6 (friction carries the pen: 2 μ_d k δ*^a = m_p g), stiffness
  a k δ*^(a-1) and damping k β δ*^a / δ̇₋ with δ̇₋ at its floor (a contact
  present from t = 0 has no approach speed), on the pen against the finger,
  1/m = 1/m_p + 1/m_f (a contact at the pen's centre: the heaviest effective
  mass, so a step above this bound is unstable wherever the contact sits);
* **adhesion spring** (eqs 2.3-2.4): both contacts' K_s on the pen's mass (its axial
  mode), s_x advanced semi-implicitly with the updated slip speed like the positions;
* **finger servo** (eq 5.1): K_p,f and K_d,f + K_v,f on the finger's mass.

A config whose step exceeds the bound is refused
(:func:`pen_common.core.params.cross_check`): it is a necessary condition,
not a guarantee of accuracy (that is the convergence study's, docs/model.md
"Integrator").  With the defaults the contact mode binds at 1.94e-4 s
(the default ε = 0.2); the default step 2e-5 s is 9.7× below it.
"""

from __future__ import annotations

import math

from pen_common.core.sections import SimParams, World

__all__ = ["MODES", "mode_limit", "step_limits", "step_bound"]

#: what each mode's limit rests on (the parameters a refusal names)
MODES = {
    "contact": "pen_sim.contact.stiffness, exponent, restitution, approach_speed_floor and friction.mu_dynamic "
    "against pen.mass and finger.mass",
    "adhesion spring": "2 x pen_sim.friction.stick_stiffness against pen.mass",
    "finger servo": "pen_sim.hand.servo.* against finger.mass",
}


def mode_limit(stiffness: float, damping: float, mass: float) -> float:
    """The largest stable semi-implicit Euler step of m x'' + c x' + k x = 0 [s] (inf: no limit)."""
    if not mass > 0.0:
        return 0.0
    gamma, omega2 = damping / mass, stiffness / mass
    denom = gamma + math.sqrt(gamma * gamma + 4.0 * omega2)
    return math.inf if denom <= 0.0 else 4.0 / denom


def step_limits(world: World, sim: SimParams) -> dict[str, float]:
    """The step limit of each stiff mode [s], by name (β: ``sim.beta``, as the plant uses it)."""
    m_p = world.pen.mass
    m_f, g = world.finger.mass, world.gravity
    k, a = sim.contact.stiffness, sim.contact.exponent
    floor, mu_d = sim.contact.approach_speed_floor, sim.friction.mu_dynamic
    beta = sim.beta
    out: dict[str, float] = {}
    if sim.friction.enabled and mu_d > 0.0 and g > 0.0:
        delta = (m_p * g / (2.0 * mu_d * k)) ** (1.0 / a)  # eq 5.6's δ*
        inv_m = 1.0 / m_p + 1.0 / m_f  # a contact at the pen's centre: the heaviest, most benign case
        out["contact"] = mode_limit(a * k * delta ** (a - 1.0), k * beta * delta**a / floor, 1.0 / inv_m)
        # both contacts' springs hold the pen along its axis: 2 K_s on m_p (the 150 Hz axial mode)
        out["adhesion spring"] = mode_limit(2.0 * sim.friction.stick_stiffness, 0.0, m_p)
    servo = sim.hand.servo
    servo_c = servo.center_damping + servo.finger_damping
    out["finger servo"] = mode_limit(servo.center_stiffness, servo_c, m_f)
    return out


def step_bound(world: World, sim: SimParams) -> tuple[float, str]:
    """The binding limit [s] and its mode's name."""
    limits = step_limits(world, sim)
    name = min(limits, key=lambda n: limits[n])
    return limits[name], name
