"""The plant's array layouts, without numba: the one definition of every index (no rclpy).

* the state vector ``y`` (float64[12]): pen x, y, q, ẋ, ẏ, q̇; wrist θ, fingers r, r', θ̇, ṙ, ṙ';
* a recorded row (float64[NREC]): t, the 12 states, then per finger (upper, lower)
  active, sticking, F_n, F_t, δ.  :data:`REC_COLUMNS` names the columns and
  :data:`REC` maps a name to its column: code that reads rows uses the names.

:mod:`pen_sim_node.core.kernel` (numba) re-exports these; analyses that only
read rows import this module and need no compiler.
"""

from __future__ import annotations

__all__ = [
    "X",
    "Y",
    "Q",
    "VX",
    "VY",
    "VQ",
    "TH",
    "RU",
    "RL",
    "VTH",
    "VRU",
    "VRL",
    "NSTATE",
    "STATE_NAMES",
    "REC_PER_FINGER",
    "REC_COLUMNS",
    "REC",
    "NREC",
]

X, Y, Q, VX, VY, VQ, TH, RU, RL, VTH, VRU, VRL = range(12)
NSTATE = 12
STATE_NAMES = (
    "pen_x",
    "pen_y",
    "pen_angle",
    "pen_vx",
    "pen_vy",
    "pen_rate",
    "wrist_angle",
    "finger_upper",
    "finger_lower",
    "wrist_rate",
    "finger_upper_rate",
    "finger_lower_rate",
)
REC_PER_FINGER = ("active", "sticking", "normal_force", "tangential_force", "penetration")
REC_COLUMNS = (
    ("t",) + STATE_NAMES + tuple(f"contact_{finger}_{name}" for finger in ("upper", "lower") for name in REC_PER_FINGER)
)
NREC = len(REC_COLUMNS)
REC = {name: j for j, name in enumerate(REC_COLUMNS)}
