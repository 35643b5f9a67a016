"""State, measurement and input layout of the linear loop model.

Names and index tuples shared by the continuous and the discrete model: the
12 perturbation states ``x = [θ, q, p_x, p_y, r, r', θ̇, q̇, ṗ_x, ṗ_y, ṙ, ṙ']``,
the 6 measurements the controller sees, the 3 inputs, and which of them
belong to the angle block and to the grasp block.
"""

from __future__ import annotations

__all__ = [
    "STATE_NAMES",
    "MEASUREMENT_NAMES",
    "INPUT_NAMES",
    "TH",
    "Q",
    "PX",
    "PY",
    "RU",
    "RL",
    "NQ",
    "ANGLE_STATES",
    "GRASP_STATES",
    "ANGLE_MEAS",
    "GRASP_MEAS",
    "ANGLE_INPUTS",
    "GRASP_INPUTS",
]

STATE_NAMES = (
    "theta",
    "q",
    "p_x",
    "p_y",
    "r",
    "r_prime",
    "theta_dot",
    "q_dot",
    "p_x_dot",
    "p_y_dot",
    "r_dot",
    "r_prime_dot",
)
#: what the controller sees (exact, delayed): pen angle and rate, wrist angle
#: and rate, mean penetration δ̂ and its rate.
MEASUREMENT_NAMES = ("q", "q_dot", "theta", "theta_dot", "delta", "delta_dot")
#: wrist torque T, upper and lower finger force (positive opens).
INPUT_NAMES = ("T", "F_u", "F_l")

TH, Q, PX, PY, RU, RL = range(6)
NQ = 6
ANGLE_STATES = (TH, Q, PX, TH + NQ, Q + NQ, PX + NQ)
GRASP_STATES = (PY, RU, RL, PY + NQ, RU + NQ, RL + NQ)
ANGLE_MEAS = (0, 1, 2, 3)
GRASP_MEAS = (4, 5)
ANGLE_INPUTS = (0,)
GRASP_INPUTS = (1, 2)
