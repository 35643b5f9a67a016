"""Records that cross a node boundary, as plain dataclasses (no rclpy).

Every field is a Python float/int/bool in SI units.  What a node publishes is a
lossless copy of one of these records (float64 message fields), except the
pen's orientation, which a ``geometry_msgs/Pose`` carries as a quaternion; the
in-process runner applies the same quaternion round trip
(:mod:`pen_common.core.wire`) so that both paths compute the same numbers.

Frames and signs (docs/model.md, "Frames"):

* world frame 0: origin on the wrist axis z0, x right, y up, gravity along -y.
* hand frame 2: world frame rotated by the wrist angle θ.  The upper finger's
  centre sits at ``+r`` along y2, the lower finger's at ``-r'`` along y2
  (r' is measured along -y2, so both are positive in a grasp).
* pen frame 1: at the pen's centre, x1 along its axis, rotated by q.
* contact angle α = q - θ: where the contact sits on the fingertip, i.e. the
  angle of the pen relative to the hand (eq 4.1 uses q = θ + α).
* finger forces: positive opens the finger (increases r or r').
* wrist torque: positive anticlockwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "UPPER",
    "LOWER",
    "FINGERS",
    "JOINT_NAMES",
    "ContactTruth",
    "PlantTruth",
    "Perception",
    "Estimate",
    "Command",
]

UPPER, LOWER = 0, 1
FINGERS = ("upper", "lower")


@dataclass
class ContactTruth:
    """Ground truth of one fingertip-pen contact at an instant (simulator only).

    Attributes
    ----------
    active : bool
        Penetration δ >= 0 and the contact point lies on the pen.
    sticking : bool
        Friction state: adhesion (True) or sliding (False) [Fig 2.3].
    normal_force : float
        |F_n| = K δ^a >= 0 [N], eq 2.1 (magnitude; the study's sign is negative).
    tangential_force : float
        Friction force on the *pen* along the pen axis x1 [N], eqs 2.3/2.5.
    penetration : float
        δ [m] (negative when apart, 0 when inactive and unknown).
    penetration_rate : float
        δ̇ [m/s].
    slip_velocity : float
        v_x, tangential velocity of the pen's contact point relative to the finger's [m/s].
    spring : float
        s_x, adhesion spring displacement [m], eq 2.4.
    position_on_pen : float
        s, contact point's coordinate along x1 from the pen's centre [m].
    angle : float
        α, contact angle on the fingertip [rad] (= q - θ for this geometry).
    angle_rate : float
        α̇ [rad/s].
    force_x, force_y : float
        Force exerted by the pen *on the finger*, in the hand frame 2 [N]
        (what a force sensor in the fingertip measures).
    """

    active: bool = False
    sticking: bool = False
    normal_force: float = 0.0
    tangential_force: float = 0.0
    penetration: float = 0.0
    penetration_rate: float = 0.0
    slip_velocity: float = 0.0
    spring: float = 0.0
    position_on_pen: float = 0.0
    angle: float = 0.0
    angle_rate: float = 0.0
    force_x: float = 0.0
    force_y: float = 0.0


@dataclass
class PlantTruth:
    """The simulator's full state at time ``t_ns`` (ground truth, /sim namespace)."""

    t_ns: int
    pen_x: float
    pen_y: float
    pen_angle: float  # q [rad]
    pen_vx: float
    pen_vy: float
    pen_rate: float  # q̇ [rad/s]
    pen_accel: float  # q̈ [rad/s^2] of the last physics step
    wrist_angle: float  # θ [rad]
    finger_upper: float  # r [m]
    finger_lower: float  # r' [m]
    wrist_rate: float
    finger_upper_rate: float
    finger_lower_rate: float
    wrist_torque: float  # applied T [N m] (command after delay)
    finger_upper_force: float  # total applied joint force, servo included [N]
    finger_lower_force: float
    contacts: tuple[ContactTruth, ContactTruth] = field(default_factory=lambda: (ContactTruth(), ContactTruth()))

    @property
    def t(self) -> float:
        return self.t_ns * 1e-9


@dataclass
class Perception:
    """The 14 perceived variables of section 3.3 at time ``t_ns``.

    Contact quantities are NaN when that contact is not felt (no normal force).
    Forces are given as a fingertip force sensor gives them, in the hand frame
    2 (x2, y2): ``pen_common.core.perception.normal_force`` and ``tangential_force`` resolve them
    along the contact (variables 5-8).
    """

    t_ns: int
    contact_upper: bool
    contact_lower: bool
    alpha_upper: float  # α̂  (1)
    alpha_lower: float  # α̂' (2)
    alpha_rate_upper: float  # (3)
    alpha_rate_lower: float  # (4)
    force_upper_x: float  # force on the upper finger, frame 2 [N]
    force_upper_y: float
    force_lower_x: float
    force_lower_y: float
    finger_upper: float  # r̂  (9)
    finger_lower: float  # r̂' (10)
    wrist_angle: float  # θ̂  (11)
    finger_upper_rate: float  # (12)
    finger_lower_rate: float  # (13)
    wrist_rate: float  # (14)

    @property
    def t(self) -> float:
        return self.t_ns * 1e-9


@dataclass
class Estimate:
    """The estimator's belief about the pen at ``t_ns`` (eqs 4.1-4.18)."""

    t_ns: int
    detected: bool  # a normal force was felt this sample
    position_reliable: bool  # eq 4.12 was solvable (not a symmetric grasp)
    x: float
    y: float
    angle: float  # q̂
    vx: float
    vy: float
    rate: float  # dq̂/dt, eq 4.2
    accel: float  # d²q̂/dt², eq 4.3
    s_upper: float  # ŝ
    s_lower: float  # ŝ'


@dataclass
class Command:
    """Effort command for the hand: the shape of a ros2_control effort controller.

    ``as_list`` order is the joint order of :data:`JOINT_NAMES`.  ``t_ns`` is
    the time the command stands for: the control tick it was computed at (the
    sample it answers); the hand measures a command's age against it.
    """

    wrist_torque: float  # T [N m], eq 5.10
    finger_upper_force: float  # F_2 [N], eq 5.3 (positive opens)
    finger_lower_force: float  # F_2' [N]
    t_ns: int = 0  # the control tick it answers [ns]

    def answering(self, t_ns: int) -> Command:
        """These efforts as the answer to the tick ``t_ns`` (a held command re-emitted; itself if already so)."""
        if t_ns == self.t_ns:
            return self
        return Command(self.wrist_torque, self.finger_upper_force, self.finger_lower_force, int(t_ns))

    def as_list(self) -> list[float]:
        """The efforts [T, F, F'] in joint order."""
        return [self.wrist_torque, self.finger_upper_force, self.finger_lower_force]

    @classmethod
    def from_list(cls, values, t_ns: int = 0) -> Command:
        """A command of three efforts (ValueError naming the count otherwise)."""
        if len(values) != 3:
            raise ValueError(f"command must have 3 efforts (wrist, upper finger, lower finger), got {len(values)}")
        return cls(float(values[0]), float(values[1]), float(values[2]), int(t_ns))


JOINT_NAMES = ("wrist_joint", "upper_finger_joint", "lower_finger_joint")
