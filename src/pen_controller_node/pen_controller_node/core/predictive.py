"""A delay-tolerant grasp and pen-angle controller (beyond the study, §7.2).

Why this file is over 300 lines: about a third of it is this docstring, the design record
(the equations and where every gain comes from); the code is one class.

Plain Python, no rclpy.  :class:`PredictiveController` has the interface of
:class:`~pen_controller_node.controller.ImpedanceController` plus the
controller's own clock ``now_ns``; it is meant to replace the study's
controller when the hand has sensory (inbound) and motor (outbound) latency.

Design
------
Timing contract.  ``perception.t_ns`` and ``estimate.t_ns`` are the instants
the data *stand for* (when they were sensed); ``now_ns`` is the control tick.
The sensory age ``a = now - t_s`` is therefore observed; the motor latency
``τ_m`` (a command issued now acts from ``now + τ_m``) is not: it is a prior
(gain ``motor_latency``) refined online by system identification (item 4).
The command computed now is held for one control period, so the instant it
stands for is ``t* = now + τ_m + λ T_c`` (``λ`` = ``hold_lead``).

1. **Grasp: feed-forward squeeze, low-gain correction.**  Per finger
   ``F = -F_ff + K_g (δ̂ - δ_ff)`` (positive opens), with
   ``F_ff = σ m_p g / (2 μ_d)`` (eq 5.5 times a safety factor σ) and
   ``δ_ff = (F_ff / k)^(1/a)`` the penetration that force makes in a still
   contact (eq 5.6 with F_ff).  In contact the finger (mass m_f, damping
   K_v,f of eq 5.1) presses on the contact spring ``k_n = dF_n/dδ =
   a k δ^(a-1)`` (2.7e3 N/m at δ_ff); that second-order lag is over-damped,
   so ``|L(jω)| <= K_g / k_n`` and with K_g / k_n = 0.18 < 1 the grasp loop is
   stable for *any* delay (small-gain theorem).  The study's eq 5.3 is the
   same law with ``K_g = K_p,δ = 2630 N/m``, above k_n = 2150 N/m at its δ*:
   static loop gain 1.22, crossover ≈ 230 rad/s, phase margin 120°, i.e. a
   delay margin of ≈ 9 ms (minus the hold's 5 ms).
2. **Forward model (state predictor).**  The pen and wrist are the two-mass
   system of §6.1: ``I_w θ̈ = T - k_c(θ - q) - c_c(θ̇ - q̇)``,
   ``I_p q̈ = k_c(θ - q) + c_c(θ̇ - q̇)`` with
   ``I_w = I_b + 2 I_f + m_f (r̂² + r̂'²)`` and the rolling stiffness
   ``k_c = 2 k δ^a (d + w/2 - δ)`` of eq 6.6 at δ_ff (``I_p ω_r² = k_c``,
   ω_r = 23 rad/s).  Each control tick it is integrated from the sensed
   state (θ̂, θ̂̇, q̂, q̂̇ at ``t_s``) to ``t*`` under the wrist torques already
   sent (each from its issue time + τ_m): a cerebellar forward model /
   finite-spectrum state predictor (a Smith predictor re-anchored on every
   measurement, so model error cannot accumulate beyond one horizon).  With
   ``a = τ_m = λ = 0`` the predicted state *is* the measured one.
3. **Wrist: impedance on the predicted pen angle plus wrist damping.**
   ``T = K_T (q_r - q_p) + D_T (q̇_r - q̇_p) - D_θ (θ̇_p - ρ q̇_r) - K_θ (θ_p - ρ q_r)``
   with the reference at ``t*``.  Closed around the linear model (ρ-terms are
   feed-forward) the characteristic polynomial is
   ``I_w I_p s⁴ + [D_θ I_p + (I_w+I_p) c_c] s³ + [(I_w+I_p) k_c + (D_θ+D_T) c_c] s²
   + [(D_θ+D_T) k_c + K_T c_c] s + K_T k_c`` (K_θ = 0).  With c_c = 0 and
   D_θ = 0 (the study's law, no dissipation) the s³ term vanishes: unstable
   (roots 6.3 ± 26.7j); the friction dissipation c_c (fitted, 1.4e-4 N m s/rad)
   alone makes it stable; D_θ moves the rolling-mode pair from -6.0 to
   -9.4 ± 26.8j and, for the undelayed loop, lifts the phase margin of the
   pen-angle loop from 46° at 19.5 rad/s (delay margin 42 ms) to 92° at
   13.5 rad/s (119 ms).  The nonlinear plant does not keep that: without the
   predictor the pen is lost from 30 ms (measured); the predictor is what
   removes the delay from the loop.
4. **Motor-latency identification.**  For each candidate latency
   0, T_s, …, ``latency_search`` the forward model is rolled from the
   previous sensed sample to the new one under the torques sent; the
   candidate with the least exponentially averaged (θ, θ̇ T_s) prediction
   error is used after ``latency_warmup``.  The wrist's own response to the
   torques it was sent is what makes the outbound latency identifiable.
5. **Soft start.**  The reference amplitude rises over ``ramp_time`` (the
   study's q̇_r(0) = Aω hits a pen at rest; the start-up transient is what
   otherwise leaves the pen off-centre along its axis).

Rates: q̂̇ and θ̂̇ are sensed rates (eq 4.2: θ̂̇ + α̂̇), not 100 Hz finite
differences; nothing here differentiates, so no filter is needed on the
default (noise-free) sensors; ``rate_filter`` (a first-order low-pass time
constant, 0 = off) is there for noisy ones.  When no contact is felt the
estimator holds the pose; the predictor then runs from the held pose.

Gains
-----
Every gain and assumption is a parameter, ``pen_controller.predictive.*`` in
config/pen_hand.yaml (typed as :class:`pen_common.core.sections.Predictive`,
here ``PredictiveGains``).  Where each default comes from (measurements:
in-process, A = 0.7 rad, ω = 19 rad/s, 20 s, calibrated plant defaults):

* ``mu_dynamic`` = 0.3: the friction the squeeze is sized for; the
  controller node cannot see ``pen_sim.friction``, so it is an assumption
  here (the study's μ_d, §5.2, which with a = 1.5 gives eq 5.6's δ*).
* ``squeeze_factor`` σ = 2: safety factor on eq 5.5.  Measured: the
  study's controller, oscillating at 19 rad/s, squeezes with a mean felt
  normal force of 0.146 N, 2.0x eq 5.5's 0.074 N; σ = 2 keeps that
  squeeze and so the rolling mode of eq 6.6 (23 rad/s).  σ = 4 holds
  better against command jitter but the pen then hardly turns in the
  hand (q_max ≈ θ_max) and drifts 8-16 mm along its axis.
* ``contact_stiffness`` k = 2e5 N/m^a and ``contact_exponent`` a = 1.5:
  the contact law the hand's designer assumes (eq 2.1, §2.2.1 and
  docs/model.md [A-exponent]); used for δ_ff and k_c only.
* ``grasp_gain`` K_g = 500 N/m: grasp loop gain K_g / k_n = 0.18 (k_n =
  a k δ_ff^(a-1) = 2.7e3 N/m), inside the small-gain bound 1 with margin
  for the still larger k_n of a deeper dynamic penetration.  With the
  study's 2630 N/m instead (everything else as here) the pen is lost
  from 30 ms (measured).
* ``motor_latency`` τ_m = 0.05 s: prior for the outbound latency (the
  middle of the 0-100 ms specified); used until the identifier has
  0.2 s of data.  Priors 0 and 0.1 s give the same kept set.
* ``hold_lead`` λ = 0.5: the zero-order hold's mean lag, half a period.
* ``stiffness`` K_T, ``damping`` D_T: the calibrated eq 5.10 gains
  (config/pen_hand.yaml [A-calibrated]), kept so that the wiggle is the
  calibrated plant's; 1.46x both still keeps the 0-200 ms scan (every
  20 ms), 1.95x loses its 200 ms point (not tried under jitter).
* ``wrist_damping`` D_θ = 4e-4 N m s/rad: measured choice among 0, 1e-4,
  2e-4, 4e-4, 8e-4, 2e-3 (earlier versions of this class: before the soft
  start and the identifier).  0 gives a larger wiggle (q_max 0.92 at 0 ms)
  but kept none of the 0-100 ms runs with command jitter; 2e-3 (above the
  friction-free Routh bound D_T I_w/I_p ≈ 1.5e-3) damps the wiggle to
  q_max ≈ 0.2; 8e-4 was no better than 4e-4 under jitter.
* ``wrist_ratio`` ρ = 0.7: the wrist damping brakes only the wrist's
  departure from ρ q̇_r, so it does not fight the wiggle (the study's
  zero-delay wiggle has θ_max / q_max = 0.78).  Measured choice among
  0, 0.5, 0.7, 1: ρ = 1 gives a larger wiggle (q_max 0.95) but kept 1 of 3
  zero-delay runs with command jitter (ρ = 0.7: 3 of 3).
* ``wrist_stiffness`` K_θ = 0: not needed (the wrist has no drift in the
  runs).
* ``coupling_damping`` c_c = 1.4e-4 N m s/rad: least-squares fit of
  ``I_p q̈ = k_c(θ - q) + c_c(θ̇ - q̇)`` to the plant's 1 kHz truth in
  zero-delay runs (1.38e-4 and 1.53e-4 with this and the study's
  controller; k_c fits 3.7e-3 and 2.7e-3, eq 6.6 at δ_ff gives 3.77e-3).  It halves the
  forward model's 100 ms prediction error of q (0.27 -> 0.045 rad rms).
* ``coupling_scale`` = 1: multiplier on eq 6.6's k_c (a calibration knob;
  0.7 and 1.5 both predict worse).
* ``ramp_time`` = 0.5 s: about 1.5 periods at 19 rad/s; without it the
  start-up transient leaves the pen 6 mm off-centre and a 160 ms run was
  lost after 13 s.
* ``latency_search`` = 0.25 s, ``latency_memory`` = 0.5 s,
  ``latency_warmup`` = 0.2 s: the identifier's range (covers the 200 ms
  motor-only case; 0.15 s lost it from 180 ms), memory and start.
* ``rate_filter`` = 0: off (the default sensors are noise-free and no
  finite difference is used).
* ``max_horizon`` = 0.3 s: longest prediction; the 200 ms cases need 0.21 s.
* ``model_step`` = 1 ms: ω dt ≈ 0.03 at the 27 rad/s two-mass mode;
  semi-implicit Euler is accurate there.
* ``max_squeeze`` = 1 N: bound on the closing force per finger, ~7 F_ff.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from pen_common.core.params import Config, steps_per
from pen_common.core.records import Command, Estimate, Perception
from pen_common.core.sections import Predictive as PredictiveGains
from pen_controller_node.core.controller import estimated_penetration
from pen_controller_node.core.forward_model import roll, roll_many, torque_history, warm_up

__all__ = ["PredictiveGains", "PredictiveController", "squeeze_force"]


def squeeze_force(mass: float, gravity: float, gains: PredictiveGains) -> float:
    """Feed-forward normal force per finger, σ m_p g / (2 μ_d) [N] (eq 5.5 × σ)."""
    return gains.squeeze_factor * mass * gravity / (2.0 * gains.mu_dynamic)


class PredictiveController:
    """Feed-forward grasp and predicted-state wrist impedance for a delayed hand.

    Parameters
    ----------
    cfg : Config
        Validated configuration; reads the shared geometry, masses and
        timing, ``pen_controller.reference`` and ``pen_controller.predictive``.
    gains : PredictiveGains, optional
        Gains and assumptions instead of the configuration's.
    """

    kind = "predictive"
    #: what :meth:`reset` sets: the state a live change keeps (``tests/test_controller_live.py`` checks the list)
    STATE = (
        "count",
        "held",
        "sent",
        "rates",
        "last_rate_ns",
        "penetration",
        "reference_value",
        "predicted",
        "horizon",
        "latency_ns",
        "candidates",
        "candidate_cost",
        "_candidates_ns",
        "last_measured",
        "seen_s",
    )
    #: the live parameters it reads: the study's grasp and manipulation gains are not its own
    LIVE = ("reference.amplitude", "reference.frequency")

    def __init__(self, cfg: Config, gains: PredictiveGains | None = None):
        c = cfg.controller
        w = c.world
        self.gains = g = c.predictive if gains is None else gains
        self.reach = float(w.finger.tip_radius) + 0.5 * float(w.pen.width)  # d + w/2
        self.pen_mass = float(w.pen.mass)
        self.pen_inertia = float(w.pen.inertia)
        self.gravity = float(w.gravity)
        self.base_inertia = float(w.base.inertia)
        self.finger_mass = float(w.finger.mass)
        self.finger_inertia = float(w.finger.inertia)
        self.amplitude = float(c.reference.amplitude)
        self.frequency = float(c.reference.frequency)
        self.phase = 0.0  # φ of q_r = A sin(ωt + φ) (a live change of ω; ImpedanceController.phase)
        self.sensor_period = float(w.timing.sensor_period)
        self.control_period = float(w.timing.control_period)
        self.samples_per_update = steps_per(self.control_period, self.sensor_period)
        self.squeeze = squeeze_force(self.pen_mass, self.gravity, g)  # F_ff
        self.squeeze_penetration = (self.squeeze / g.contact_stiffness) ** (1.0 / g.contact_exponent)  # δ_ff
        d = self.squeeze_penetration
        # eq 6.6: I_p ω_r² = 2 k δ^a (d + w/2 - δ)
        self.coupling = 2.0 * g.contact_stiffness * d**g.contact_exponent * (self.reach - d)  # k_c
        warm_up()  # the forward model ready before the first sample, not on it
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the command history, the filters and the held command."""
        self.count = 0
        self.held = Command(0.0, 0.0, 0.0, 0)
        self.sent: deque = deque()  # (issue time [ns], wrist torque [N m]) of past commands
        self.rates: tuple[float, float] | None = None  # filtered (θ̇, q̇)
        self.last_rate_ns: int | None = None
        self.penetration = (0.0, 0.0)
        self.reference_value = (0.0, 0.0)
        self.predicted = (0.0, 0.0, 0.0, 0.0)  # θ, θ̇, q, q̇ at t*
        self.horizon = 0.0
        self.latency_ns = int(round(self.gains.motor_latency * 1e9))  # τ_m in use
        period_ns = int(round(self.sensor_period * 1e9))
        n = int(math.floor(self.gains.latency_search / self.sensor_period + 1e-9))
        self.candidates = [j * period_ns for j in range(n + 1)] if self.gains.latency_search > 0 else []
        self.candidate_cost = [0.0] * len(self.candidates)
        self._candidates_ns = np.asarray(self.candidates, dtype=np.int64)
        # (t_ns, state, inertia) of the previous new sample
        self.last_measured: tuple[int, tuple[float, float, float, float], float] | None = None
        self.seen_s = 0.0

    def reference(self, t: float) -> tuple[float, float]:
        """q_r = e(t) A sin(ωt) and its rate [rad, rad/s] (§5.4).

        e(t) is 1, or with ``ramp_time`` T_r > 0 the smoothstep
        3x² - 2x³ of x = t/T_r for t < T_r (a soft start: the study's
        reference demands q̇_r = Aω at t = 0 from a pen at rest).
        """
        wt = self.frequency * t
        if self.phase:
            wt += self.phase
        q, qd = self.amplitude * math.sin(wt), self.amplitude * self.frequency * math.cos(wt)
        tr = self.gains.ramp_time
        if tr > 0.0 and t < tr:
            x = max(0.0, t / tr)
            e, de = x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / tr
            return e * q, e * qd + de * q
        return q, qd

    # ------------------------------------------------------------- the parts
    def estimated_penetration(self, perception: Perception, estimate: Estimate) -> tuple[float, float]:
        """δ̂, δ̂' of the upper and lower fingertip from the estimated pose [m] (as eq 5.3)."""
        return estimated_penetration(perception, estimate, self.reach)

    def grasp(self, perception: Perception, estimate: Estimate) -> tuple[float, float]:
        """Finger forces ``-F_ff + K_g (δ̂ - δ_ff)`` [N] (positive opens), closing force bounded."""
        g = self.gains
        d_u, d_l = self.estimated_penetration(perception, estimate)
        self.penetration = (d_u, d_l)
        lo = -g.max_squeeze
        f_u = max(lo, -self.squeeze + g.grasp_gain * (d_u - self.squeeze_penetration))
        f_l = max(lo, -self.squeeze + g.grasp_gain * (d_l - self.squeeze_penetration))
        return f_u, f_l

    def wrist_inertia(self, perception: Perception) -> float:
        """I_w = I_b + 2 I_f + m_f (r̂² + r̂'²) [kg m²] about the wrist axis."""
        r, rp = perception.finger_upper, perception.finger_lower
        return self.base_inertia + 2.0 * self.finger_inertia + self.finger_mass * (r * r + rp * rp)

    def torque_at(self, t_ns: int) -> float:
        """The wrist torque acting on the hand at ``t_ns`` by the assumed motor latency."""
        lat = self.latency_ns
        torque = 0.0
        for issued, value in self.sent:
            if issued + lat <= t_ns:
                torque = value
            else:
                break
        return torque

    def predict(
        self,
        state: tuple[float, float, float, float],
        t0_ns: int,
        t1_ns: int,
        inertia: float,
        latency_ns: int | None = None,
        history: tuple | None = None,
    ) -> tuple[float, float, float, float]:
        """Roll (θ, θ̇, q, q̇) from ``t0_ns`` to ``t1_ns`` under the torques already sent.

        Semi-implicit Euler on the two-mass model of the module docstring, in
        steps of at most ``model_step``; the torque is piecewise constant
        (each sent command from its issue time + τ_m).  ``history``: the sent
        commands as :func:`.forward_model.torque_history` arrays, when the
        caller rolls several times over the same history.
        """
        g = self.gains
        lat = self.latency_ns if latency_ns is None else latency_ns
        issued, values = torque_history(self.sent) if history is None else history
        th, thd, q, qd = roll(
            float(state[0]),
            float(state[1]),
            float(state[2]),
            float(state[3]),
            int(t0_ns),
            int(t1_ns),
            issued,
            values,
            int(lat),
            self.coupling * g.coupling_scale,
            g.coupling_damping,
            self.pen_inertia,
            float(inertia),
            max(1, int(round(g.model_step * 1e9))),
        )
        return th, thd, q, qd

    def _filtered_rates(self, wrist_rate: float, pen_rate: float, t_ns: int) -> tuple[float, float]:
        tau = self.gains.rate_filter
        if tau <= 0.0 or self.rates is None or self.last_rate_ns is None:
            self.rates = (wrist_rate, pen_rate)
        elif t_ns != self.last_rate_ns:
            dt = max(0.0, (t_ns - self.last_rate_ns) * 1e-9)
            b = dt / (tau + dt)
            self.rates = (
                self.rates[0] + b * (wrist_rate - self.rates[0]),
                self.rates[1] + b * (pen_rate - self.rates[1]),
            )
        self.last_rate_ns = t_ns
        return self.rates

    def identify_latency(self, t_ns: int, state: tuple[float, float, float, float], inertia: float) -> None:
        """Update the motor-latency estimate from a newly sensed sample.

        For each candidate latency the forward model is rolled from the
        previous sample to this one under the torques sent; the candidate
        whose prediction of (θ, θ̇) matches best on average (exponential
        memory ``latency_memory``) is used, once ``latency_warmup`` of data
        has been seen (the prior ``motor_latency`` until then).
        """
        if not self.candidates:
            return
        last = self.last_measured
        if last is not None and t_ns > last[0]:
            t0, s0, i0 = last
            dt = (t_ns - t0) * 1e-9
            b = min(1.0, dt / max(self.gains.latency_memory, dt))
            issued, values = torque_history(self.sent)
            g = self.gains
            ths, thds = roll_many(
                float(s0[0]),
                float(s0[1]),
                float(s0[2]),
                float(s0[3]),
                int(t0),
                int(t_ns),
                issued,
                values,
                self._candidates_ns,
                self.coupling * g.coupling_scale,
                g.coupling_damping,
                self.pen_inertia,
                float(i0),
                max(1, int(round(g.model_step * 1e9))),
            )
            for j in range(len(self.candidates)):
                th, thd = float(ths[j]), float(thds[j])
                err = ((thd - state[1]) * dt) ** 2 + (th - state[0]) ** 2
                self.candidate_cost[j] += b * (err - self.candidate_cost[j])
            self.seen_s += dt
            if self.seen_s >= self.gains.latency_warmup:
                best = min(range(len(self.candidates)), key=self.candidate_cost.__getitem__)
                self.latency_ns = self.candidates[best]
        if last is None or t_ns > last[0]:
            self.last_measured = (t_ns, state, inertia)

    def compute(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        """The command for the tick ``now_ns`` from data sensed at ``perception.t_ns``."""
        g = self.gains
        f_u, f_l = self.grasp(perception, estimate)
        t_s = perception.t_ns
        inertia = self.wrist_inertia(perception)
        thd0, qd0 = self._filtered_rates(perception.wrist_rate, estimate.rate, t_s)
        measured = (perception.wrist_angle, thd0, estimate.angle, qd0)
        self.identify_latency(t_s, measured, inertia)
        lead_ns = self.latency_ns + int(round(g.hold_lead * self.control_period * 1e9))
        t_star = now_ns + lead_ns
        max_ns = int(round(g.max_horizon * 1e9))
        t_from = max(t_s, t_star - max_ns)
        th, thd, q, qd = self.predict(measured, t_from, t_star, inertia)
        self.predicted = (th, thd, q, qd)
        self.horizon = (t_star - t_s) * 1e-9
        q_r, q_r_rate = self.reference(t_star * 1e-9)
        self.reference_value = (q_r, q_r_rate)
        torque = (
            g.stiffness * (q_r - q)
            + g.damping * (q_r_rate - qd)
            - g.wrist_damping * (thd - g.wrist_ratio * q_r_rate)
            - g.wrist_stiffness * (th - g.wrist_ratio * q_r)
        )
        # remember what was sent (for the forward model); drop what can no longer matter
        self.sent.append((now_ns, torque))
        longest = max([self.latency_ns] + self.candidates)
        keep_ns = now_ns - max_ns - longest - 4 * int(round(self.control_period * 1e9))
        while len(self.sent) > 1 and self.sent[1][0] < keep_ns:
            self.sent.popleft()
        return Command(torque, f_u, f_l, now_ns)

    def notes(self) -> dict[str, int]:
        """Inner state to log per sample [ns]: the motor latency in use (identified, or the prior
        τ_m) and the last prediction's horizon (from the sensed instant to the instant predicted for)."""
        return {"motor_latency_ns": int(self.latency_ns), "horizon_ns": int(round(self.horizon * 1e9))}

    def update(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command:
        """Command for this sensor period: a fresh one every control period, else the held one.

        Parameters
        ----------
        perception : Perception
            Stamped with the instant it was sensed.
        estimate : Estimate
            The estimator's belief at the same instant.
        now_ns : int
            The controller's clock (the control tick) [ns].

        Returns
        -------
        Command
            Wrist torque T [N m] and finger forces [N] (positive opens).
        """
        if self.count % self.samples_per_update == 0:
            self.held = self.compute(perception, estimate, int(now_ns))
        self.count += 1
        return self.held.answering(now_ns)
