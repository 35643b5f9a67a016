"""Pose of the pen from the perceived variables only: study section 4, eqs 4.1-4.18.

Plain Python, no rclpy: :class:`PoseEstimator` runs in-process and behind the
``pen_estimator`` node.  It sees a :class:`~pen_common.core.records.Perception` (the
14 variables of §3.3) and knows what §4 grants the hand: the pen's width,
length and inertia and the fingertip radius.  It never sees ground truth.

Decisions on the study's text (docs/model.md, "Estimator"):

* Sign of α: q = θ + α (eq 4.1), i.e. α = q - θ, the angle of the pen relative
  to the hand.  Section 6.1 writes α = θ - q; that is the same linearisation
  with the opposite sign and does not change ω_r (eq 6.6).
* Eq 4.11's last term "+F̂_1" is a typo for the lower contact's moment ŝ'F̂'_n.
  Eq 4.10 is solved here exactly as written, with the *signed* pen-frame
  components of eqs 4.5-4.6, F̂_1 = (F̂_t, F̂_n) and F̂'_1 = (F̂'_t, F̂'_n):
  ``I q̈ = ŝ F̂_n - (w/2) F̂_t + ŝ' F̂'_n + (w/2) F̂'_t`` with ŝ = λ + ŝ' (4.7), so
  ``ŝ' = (I q̈ + (w/2) F̂_t - λ F̂_n - (w/2) F̂'_t) / (F̂_n + F̂'_n)``.  The
  numerator is the study's eq 4.12 term for term; its denominator
  "F̂_n - F̂'_n" matches neither convention consistently: with the signed
  components (F̂_n = -|F_n| on the upper contact, F̂'_n = +|F'_n| on the
  lower) eq 4.10 gives F̂_n + F̂'_n = |F'_n| - |F_n|, which the study's form
  equals only up to sign when read with magnitudes.  Solving 4.10 directly
  settles it (tests/test_estimator.py recovers the centre exactly).
* That denominator vanishes in a symmetric grasp: equal and opposite normal
  forces make a couple that cannot locate the pen along its axis.  Below
  ``pen_estimator.min_force_difference`` ŝ' is held at its last value (the
  estimate stays finite) and ``position_reliable`` is False.  ŝ and ŝ' are
  also clamped to the pen (|s| <= L/2: a contact beyond the pen's end cannot
  be felt), which likewise marks the position unreliable.
* h of eq 4.15, sqrt((λ/2)² + (d + w/2)²) = (d + w/2)/cos α̂, *is* the distance
  along y₂ from the fingertip centre to the pen axis (the fingertip centre is
  d + w/2 from the axis when δ ≈ 0, and y₂ makes the angle α̂ with the pen's
  normal), i.e. from the fingertip centre to M: eq 4.16 is consistent with Υ
  measured along y₂.  The slant length is the centre-to-contact distance
  d + w/2, not h.
* No contact felt: the pose is held where it was last detected (§4); the rate
  is held too (a free pen keeps its angular rate: no torque acts on it) and
  q̈ is reported as 0, so eq 4.3 is right again on the next contact.  Before
  the first contact the belief is the hand's home: the pen at rest, centred on
  the wrist axis, along x0.
* Two options, both off by default (the study's reading; docs/model.md,
  "[A-estimator-midpoint]"): ``pen_estimator.acceleration_instant: midpoint``
  reads eq 4.3's backward difference as what it is, a centred estimate of q̈
  at t_k - T_s/2, and solves eq 4.10 there, with the mean of this and the
  previous sample's felt forces and contact angle;
  ``hold_offset_when_unsolvable`` holds M's last offset (ŝ + ŝ')/2 along the
  pen where eq 4.12 has no usable solution, instead of holding ŝ' and
  clamping at ±L/2.  :data:`READINGS` names the two readings as overrides.
"""

from __future__ import annotations

import math

from pen_common.core.params import Config
from pen_common.core.records import Estimate, Perception

__all__ = ["READINGS", "PoseEstimator"]

#: The two readings of section 4 as configuration overrides: the study's (the default) and the
#: midpoint reading with the offset held where eq 4.12 is unsolvable [A-estimator-midpoint].
READINGS: dict[str, dict[str, str | bool]] = {
    "study": {"pen_estimator.acceleration_instant": "end", "pen_estimator.hold_offset_when_unsolvable": False},
    "midpoint": {"pen_estimator.acceleration_instant": "midpoint", "pen_estimator.hold_offset_when_unsolvable": True},
}


class PoseEstimator:
    """Estimated pen pose from perception (eqs 4.1-4.18).

    Parameters
    ----------
    cfg : Config
        Validated configuration; reads the shared geometry and inertia and
        ``pen_estimator.min_force_difference``, ``.acceleration_instant`` and
        ``.hold_offset_when_unsolvable``.
    """

    def __init__(self, cfg: Config):
        e = cfg.estimator
        w = e.world
        self.width = float(w.pen.width)  # w
        self.half_length = 0.5 * float(w.pen.length)  # L/2
        self.inertia = float(w.pen.inertia)  # I_z,p
        self.tip_radius = float(w.finger.tip_radius)  # d
        self.reach = self.tip_radius + 0.5 * self.width  # d + w/2
        self.min_force_difference = float(e.min_force_difference)
        self.sample_period = float(w.timing.sensor_period)  # T_s of eq 4.3
        # eq 4.3's q̈ stands for t_k (the study) or for t_k - T_s/2 (the middle of its interval)
        self.midpoint = e.acceleration_instant == "midpoint"
        # eq 4.12 unsolvable: hold M's last offset along the pen (True) or ŝ' / the clamp at L/2 (False)
        self.hold_offset = bool(e.hold_offset_when_unsolvable)
        self.reset()

    def reset(self) -> None:
        """Back to the home belief (pen centred on the wrist axis, no contact yet)."""
        self.x = 0.0
        self.y = 0.0
        self.angle = 0.0
        self.rate = 0.0
        self.s_upper = 0.0
        self.s_lower = 0.0
        self.last_t_ns: int | None = None
        self.ever_detected = False
        self.last_estimate: Estimate | None = None
        self.stale = 0  # perceptions not newer than the last one: the estimate was held
        # the previous sample's felt angle (None: nothing felt) and felt forces (0 where not felt),
        # for the midpoint reading of eq 4.3
        self.prev_alpha: float | None = None
        self.prev_felt = (False, False)
        self.prev_forces = (0.0, 0.0, 0.0, 0.0)

    # ----------------------------------------------------------------- pieces
    def _solve_positions(
        self, alpha: float, accel: float, felt_u: bool, felt_l: bool, f1x: float, f1y: float, g1x: float, g1y: float
    ) -> tuple[float, float, bool]:
        """ŝ, ŝ' from the torque balance (eqs 4.7-4.12) and whether they were solvable.

        ``(f1x, f1y)`` and ``(g1x, g1y)`` are F̂_1 and F̂'_1, the forces on the
        pen in the pen frame (eqs 4.5-4.6).
        """
        lam = 2.0 * self.reach * math.tan(alpha)  # λ, eq 4.4
        hw = 0.5 * self.width
        torque = self.inertia * accel  # I_z,p q̈, left side of eq 4.10
        eps = self.min_force_difference
        reliable = True
        if felt_u and felt_l:
            den = f1y + g1y  # |F'_n| - |F_n| (eq 4.12, see module doc)
            if abs(den) >= eps:
                s_lower = (torque + hw * f1x - lam * f1y - hw * g1x) / den
            else:
                s_lower, reliable = self.s_lower, False  # symmetric grasp: a couple, hold ŝ'
            s_upper = lam + s_lower  # eq 4.7
        elif felt_u:
            # eq 4.10 with the upper contact alone: I q̈ = ŝ F̂_n - (w/2) F̂_t
            if abs(f1y) >= eps:
                s_upper = (torque + hw * f1x) / f1y
            else:
                s_upper, reliable = self.s_upper, False
            s_lower = s_upper - lam
        else:
            # the lower contact alone: I q̈ = ŝ' F̂'_n + (w/2) F̂'_t
            if abs(g1y) >= eps:
                s_lower = (torque - hw * g1x) / g1y
            else:
                s_lower, reliable = self.s_lower, False
            s_upper = lam + s_lower
        # a contact lies on the pen: keep both within its half length
        lim = self.half_length
        on_pen = -lim <= s_upper <= lim and -lim <= s_lower <= lim
        if self.hold_offset and not (reliable and on_pen):
            # eq 4.12 gave nothing usable: the centre is held where it was on the pen, i.e. M's
            # last offset (ŝ + ŝ')/2 along it, with the contacts λ apart about it (eq 4.7)
            held = 0.5 * (self.s_upper + self.s_lower)
            return held + 0.5 * lam, held - 0.5 * lam, False
        if not on_pen:
            reliable = False
            s_upper = min(max(s_upper, -lim), lim)
            s_lower = min(max(s_lower, -lim), lim)
        return s_upper, s_lower, reliable

    def _solve_at_midpoint(self, per: Perception, alpha: float, accel: float) -> tuple[float, float, bool]:
        """ŝ, ŝ' at t_k - T_s/2, the instant eq 4.3's backward difference is centred on.

        Eq 4.10 is solved (eqs 4.4-4.12, :meth:`_solve_positions`) with the mean of this and
        the previous sample's contact angle and felt forces: a contact felt in either sample
        takes part, with no force in the sample where it was not felt.  After a sample
        without contact there is no previous angle and this one's is used.
        """
        felt_u, felt_l = per.contact_upper, per.contact_lower
        pux, puy, plx, ply = self.prev_forces
        ux, uy = (per.force_upper_x, per.force_upper_y) if felt_u else (0.0, 0.0)
        lx, ly = (per.force_lower_x, per.force_lower_y) if felt_l else (0.0, 0.0)
        a = alpha if self.prev_alpha is None else 0.5 * (alpha + self.prev_alpha)
        ux, uy, lx, ly = 0.5 * (ux + pux), 0.5 * (uy + puy), 0.5 * (lx + plx), 0.5 * (ly + ply)
        # eqs 4.5-4.6 at the mean angle
        ca, sa = math.cos(a), math.sin(a)
        f1x, f1y = -(ca * ux + sa * uy), -(-sa * ux + ca * uy)
        g1x, g1y = -(ca * lx + sa * ly), -(-sa * lx + ca * ly)
        prev_u, prev_l = self.prev_felt
        return self._solve_positions(a, accel, felt_u or prev_u, felt_l or prev_l, f1x, f1y, g1x, g1y)

    # ----------------------------------------------------------------- update
    def update(self, perception: Perception) -> Estimate:
        """Estimate at ``perception.t_ns`` (eqs 4.1-4.18).

        Parameters
        ----------
        perception : Perception

        Returns
        -------
        Estimate
            ``detected`` is False (and the pose held) when no contact is felt.
        """
        per = perception
        t_ns = per.t_ns
        if self.last_estimate is not None and self.last_t_ns is not None and t_ns <= self.last_t_ns:
            # the same sample again (nothing newer arrived through a delayed channel) or an older
            # one: no new information, the belief is held
            self.stale += 1
            return self.last_estimate
        est = self._update(per)
        self.last_estimate = est
        return est

    def _update(self, per: Perception) -> Estimate:
        t_ns = per.t_ns
        last_t_ns = self.last_t_ns
        has_history = last_t_ns is not None
        dt = (t_ns - last_t_ns) * 1e-9 if last_t_ns is not None else self.sample_period
        self.last_t_ns = t_ns
        felt_u, felt_l = per.contact_upper, per.contact_lower
        theta = per.wrist_angle
        if not (felt_u or felt_l):
            # §4: the pen is where it was last detected; its rate is held, no torque acts
            self.prev_alpha, self.prev_felt, self.prev_forces = None, (False, False), (0.0, 0.0, 0.0, 0.0)
            return Estimate(
                t_ns, False, False, self.x, self.y, self.angle, 0.0, 0.0, self.rate, 0.0, self.s_upper, self.s_lower
            )
        # contact angle and its rate: the mean of the felt contacts (equal for a straight pen)
        if felt_u and felt_l:
            alpha = 0.5 * (per.alpha_upper + per.alpha_lower)
            alpha_rate = 0.5 * (per.alpha_rate_upper + per.alpha_rate_lower)
        elif felt_u:
            alpha, alpha_rate = per.alpha_upper, per.alpha_rate_upper
        else:
            alpha, alpha_rate = per.alpha_lower, per.alpha_rate_lower
        angle = theta + alpha  # q̂ = θ̂ + α̂, eq 4.1
        rate = per.wrist_rate + alpha_rate  # eq 4.2
        # eq 4.3: finite difference over the sample period against the previous (or held)
        # rate; at a run's first sample there is no history
        accel = (rate - self.rate) / dt if (has_history and dt > 0.0) else 0.0
        # eqs 4.5-4.6: force on the pen = -(felt force), rotated from frame 2 to frame 1 (by -α̂)
        ca, sa = math.cos(alpha), math.sin(alpha)
        f1x = f1y = g1x = g1y = 0.0
        if felt_u:
            fx, fy = -per.force_upper_x, -per.force_upper_y
            f1x, f1y = ca * fx + sa * fy, -sa * fx + ca * fy
        if felt_l:
            fx, fy = -per.force_lower_x, -per.force_lower_y
            g1x, g1y = ca * fx + sa * fy, -sa * fx + ca * fy
        if self.midpoint:
            s_upper, s_lower, reliable = self._solve_at_midpoint(per, alpha, accel)
        else:
            s_upper, s_lower, reliable = self._solve_positions(alpha, accel, felt_u, felt_l, f1x, f1y, g1x, g1y)
        self.prev_alpha, self.prev_felt = alpha, (felt_u, felt_l)
        self.prev_forces = (
            per.force_upper_x if felt_u else 0.0,
            per.force_upper_y if felt_u else 0.0,
            per.force_lower_x if felt_l else 0.0,
            per.force_lower_y if felt_l else 0.0,
        )
        # eqs 4.14-4.16: Υ, the y2 coordinate of M (where the line of the fingers crosses x1)
        if felt_u and felt_l:
            upsilon = 0.5 * (per.finger_upper - per.finger_lower)  # eq 4.14
        else:
            h = self.reach / math.cos(alpha)  # eq 4.15 = sqrt((λ/2)² + (d + w/2)²)
            upsilon = per.finger_upper - h if felt_u else h - per.finger_lower  # eq 4.16
        # eq 4.17 (M in the world) + eq 4.13 (from M back to the centre along -x1) = eq 4.18
        ct, st = math.cos(theta), math.sin(theta)
        cq, sq = math.cos(angle), math.sin(angle)
        back = -0.5 * (s_upper + s_lower)
        x = -st * upsilon + cq * back
        y = ct * upsilon + sq * back
        vx = vy = 0.0
        if self.ever_detected and dt > 0.0:
            vx, vy = (x - self.x) / dt, (y - self.y) / dt
        self.x, self.y, self.angle, self.rate = x, y, angle, rate
        self.s_upper, self.s_lower = s_upper, s_lower
        self.ever_detected = True
        return Estimate(t_ns, True, reliable, x, y, angle, vx, vy, rate, accel, s_upper, s_lower)
