"""Impedance control of the grasp and of the pen's angle: study section 5.

Plain Python, no rclpy: :class:`ImpedanceController` runs in-process and behind
the ``pen_controller`` node.  Per control period it commands

* each finger's grasp force, eq 5.3: ``F_2 = -K_p,δ (δ_r - δ̂)`` (positive opens
  the finger), with δ̂ the penetration of that fingertip into the pen as the
  estimated pose (p̂_1, q̂, eqs 4.1-4.18) and the perceived finger positions and
  wrist angle place them;
* the wrist torque, eq 5.10: ``T = K_T (q_r - q̂) + D_T (q̇_r - q̂̇)`` with the
  reference ``q_r = A sin(ωt)`` (§5.4), t the control tick ``now`` (the
  perception's stamp when nothing delays it).

The finger position servo of eq 5.1 runs in the hand (``pen_sim.hand.servo``,
physics rate), as a real hand's joint drivers do (docs/model.md, "Timing").
For the timing study only, ``pen_controller.finger_servo.enabled`` adds eq 5.1
here, at the control period, from the perceived r̂, r̂' and their rates.

The controller is called once per sensor period; it recomputes the command
every ``timing.control_period`` (a whole number of sensor periods, validated)
and re-emits the held command in between (zero-order hold).

Readings of eq 5.10 where the study's text leaves room (``pen_controller.manipulation.*``,
docs/model.md "[A-readings]"; the defaults are the literal reading):

* ``feedback``: what is fed back, q̂ (``pen``, as written), θ̂ and θ̂̇ (``wrist``:
  ``T = K_T (q_r - θ̂) + D_T (q̇_r - θ̂̇)``, a collocated servo), or
  ``w q̂ + (1 - w) θ̂`` and the same of the rates (``blend``, w = ``blend_weight``);
* ``rate_reference``: D_T on ``q̇_r`` minus the fed-back rate (as written) or on
  minus the rate alone (``T = K_T (q_r - θ̂) - D_T θ̂̇``, a plain PD servo);
* ``gain_units``: the values of K_T, D_T in N m/rad (as written) or N mm/rad (times 1e-3);
* ``rate``: ``sampled`` (the hold above) or ``continuous``: the runner asks
  :meth:`ImpedanceController.between_samples` at every physics step, which
  evaluates eqs 5.3 and 5.10 at that step's time on the latest sample (only q_r(t)
  and q̇_r(t) move between samples).
"""

from __future__ import annotations

import math

from pen_common.core.params import Config, steps_per
from pen_common.core.records import Command, Estimate, Perception
from pen_common.core.schema import live_keys
from pen_common.core.timebase import ns_to_s

__all__ = ["ImpedanceController", "estimated_penetration", "GAIN_SCALE"]

#: SI value of one unit of ``manipulation.gain_units`` [N m/rad per unit] (same factor for D_T)
GAIN_SCALE = {"N_m_per_rad": 1.0, "N_mm_per_rad": 1e-3}


def estimated_penetration(perception: Perception, estimate: Estimate, reach: float) -> tuple[float, float]:
    """δ̂, δ̂' of the upper and lower fingertip from the estimated pose [m] (δ̂ of eq 5.3).

    The fingertip centres are at ``+r̂ y2`` and ``-r̂' y2`` (θ̂ from the
    perception); the pen's axis passes through p̂_1 with direction q̂.  Each
    fingertip penetrates by ``reach - |(c - p̂_1)·n̂|`` with reach = d + w/2;
    negative means apart (then eq 5.3 closes that finger towards the believed pen).
    """
    ct, st = math.cos(perception.wrist_angle), math.sin(perception.wrist_angle)
    nx, ny = -math.sin(estimate.angle), math.cos(estimate.angle)
    # (c - p̂)·n̂ with c = ±r (-sin θ, cos θ)
    e2n = -st * nx + ct * ny
    pn = estimate.x * nx + estimate.y * ny
    h_upper = perception.finger_upper * e2n - pn
    h_lower = -perception.finger_lower * e2n - pn
    return reach - abs(h_upper), reach - abs(h_lower)


class ImpedanceController:
    """Grasp impedance (eq 5.3) and pen-angle impedance (eq 5.10): ``pen_controller.kind: study``.

    Parameters
    ----------
    cfg : Config
        Validated configuration; reads the ``pen_controller`` section and the
        shared geometry and timing.
    """

    kind = "study"
    #: what :meth:`reset` sets: the state a live change keeps (``tests/test_controller_live.py`` checks the list)
    STATE = ("count", "held", "penetration", "reference_value")
    #: the live parameters it reads: every one the section declares live
    LIVE = tuple(sorted(live_keys("pen_controller")))

    def __init__(self, cfg: Config):
        c = cfg.controller
        w = c.world
        self.reach = float(w.finger.tip_radius) + 0.5 * float(w.pen.width)  # d + w/2
        self.penetration_ref = float(c.grasp.penetration_ref)  # δ_r, eq 5.3
        self.grasp_gain = float(c.grasp.gain)  # K_p,δ, eq 5.3
        m = c.manipulation
        scale = GAIN_SCALE[m.gain_units]  # [A-readings]
        self.stiffness = float(m.stiffness) * scale  # K_T, eq 5.10 [N m/rad]
        self.damping = float(m.damping) * scale  # D_T, eq 5.10 [N m s/rad]
        self.feedback = str(m.feedback)  # pen | wrist | blend [A-readings]
        self.blend_weight = float(m.blend_weight)
        self.rate_reference = bool(m.rate_reference)  # D_T on q̇_r - rate (eq 5.10), or on -rate alone
        self.continuous = m.rate == "continuous"
        self.amplitude = float(c.reference.amplitude)  # A
        self.frequency = float(c.reference.frequency)  # ω
        #: φ of q_r = A sin(ωt + φ): 0 from the start; a live change of ω sets it so that the phase goes on
        #: (:func:`pen_controller_node.core.select.changed_live`)
        self.phase = 0.0
        self.servo = bool(c.finger_servo.enabled)
        self.servo_kp = float(c.finger_servo.center_stiffness)  # K_p,f, eq 5.1
        self.servo_kd = float(c.finger_servo.center_damping)  # K_d,f
        self.servo_kv = float(c.finger_servo.finger_damping)  # K_v,f
        self.samples_per_update = steps_per(w.timing.control_period, w.timing.sensor_period)
        self.reset()

    def reset(self) -> None:
        """Forget the held command; the next call computes a fresh one."""
        self.count = 0
        self.held = Command(0.0, 0.0, 0.0, 0)
        self.penetration = (0.0, 0.0)  # δ̂, δ̂' of the last update
        self.reference_value = (0.0, 0.0)  # q_r, q̇_r of the last update

    def reference(self, t: float) -> tuple[float, float]:
        """q_r = A sin(ωt) and q̇_r = Aω cos(ωt) [rad, rad/s] (§5.4); ωt + φ after a live change of ω."""
        wt = self.frequency * t
        if self.phase:
            wt += self.phase
        return self.amplitude * math.sin(wt), self.amplitude * self.frequency * math.cos(wt)

    def estimated_penetration(self, perception: Perception, estimate: Estimate) -> tuple[float, float]:
        """δ̂, δ̂' of the upper and lower fingertip from the estimated pose [m] (:func:`estimated_penetration`)."""
        return estimated_penetration(perception, estimate, self.reach)

    def compute(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        """The command of eqs 5.3 and 5.10 (plus 5.1 when enabled) at the tick ``now_ns``."""
        t = ns_to_s(now_ns)
        q_r, q_r_rate = self.reference(t)
        self.reference_value = (q_r, q_r_rate)
        angle, rate = self.fed_back(perception, estimate)
        if self.rate_reference:
            torque = self.stiffness * (q_r - angle) + self.damping * (q_r_rate - rate)  # eq 5.10
        else:  # a plain PD servo: the reference's rate is not fed forward [A-readings]
            torque = self.stiffness * (q_r - angle) - self.damping * rate
        d_u, d_l = self.estimated_penetration(perception, estimate)
        self.penetration = (d_u, d_l)
        f_u = -self.grasp_gain * (self.penetration_ref - d_u)  # eq 5.3, positive opens
        f_l = -self.grasp_gain * (self.penetration_ref - d_l)
        if self.servo:
            # eq 5.1 with r_r = ṙ_r = 0; the lower finger's mirror image (r' along -y2)
            centre = 0.5 * (perception.finger_upper - perception.finger_lower)
            centre_rate = 0.5 * (perception.finger_upper_rate - perception.finger_lower_rate)
            f_u += -self.servo_kp * centre - self.servo_kd * centre_rate - self.servo_kv * perception.finger_upper_rate
            f_l += self.servo_kp * centre + self.servo_kd * centre_rate - self.servo_kv * perception.finger_lower_rate
        return Command(torque, f_u, f_l, now_ns)

    def fed_back(self, perception: Perception, estimate: Estimate) -> tuple[float, float]:
        """The angle and rate eq 5.10 compares with q_r, q̇_r [rad, rad/s] (``manipulation.feedback``).

        ``pen``: q̂, q̂̇ (the study's text); ``wrist``: θ̂, θ̂̇ (collocated: the wrist's
        own joint sense, section 3.2); ``blend``: ``w q̂ + (1 - w) θ̂`` and the same of the rates.
        """
        if self.feedback == "pen":
            return estimate.angle, estimate.rate
        if self.feedback == "wrist":
            return perception.wrist_angle, perception.wrist_rate
        w = self.blend_weight
        return (
            w * estimate.angle + (1.0 - w) * perception.wrist_angle,
            w * estimate.rate + (1.0 - w) * perception.wrist_rate,
        )

    def between_samples(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        """``rate: continuous``: the command at a physics step ``now_ns`` between two samples.

        Eqs 5.3 and 5.10 evaluated at ``now_ns`` on the latest sample (perception and
        estimate as the last :meth:`update` received them): the reference q_r(t), q̇_r(t)
        is the only input that moves, as in a continuous-time simulation whose sensing
        is sampled.  The zero-order hold of :meth:`update` does not apply.
        """
        return self.compute(perception, estimate, now_ns)

    def notes(self) -> dict[str, int]:
        """Inner state to log per sample: none (eqs 5.3 and 5.10 keep nothing the command does not show)."""
        return {}

    def update(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        """Command for this sensor period: a fresh one every control period, else the held one.

        Parameters
        ----------
        perception : Perception
            The newest perceived sample (``t_ns``: when it was sensed).
        estimate : Estimate
            As received (after :func:`pen_common.core.wire.estimate_roundtrip`).
        now_ns : int
            The control tick [ns]: the reference's time and the command's stamp.

        Returns
        -------
        Command
            Wrist torque T [N m] and finger forces F_2, F_2' [N] (positive opens),
            stamped ``now_ns``.
        """
        if self.count % self.samples_per_update == 0:
            self.held = self.compute(perception, estimate, now_ns)
        self.count += 1
        return self.held.answering(now_ns)
