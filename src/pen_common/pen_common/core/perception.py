"""What a perceived sample says about its contacts: the fingertip force of
:class:`~pen_common.core.records.Perception` resolved along the contact (the
normal and tangential forces, variables 5-8 of study section 3.3).

Pure functions, no rclpy: used by the sensor layer, the estimator side and the
message converters alike.
"""

from __future__ import annotations

import math

from pen_common.core.records import LOWER, UPPER, Perception


def contact_axes(alpha: float) -> tuple[float, float, float, float]:
    """Pen axis u and pen normal n in the hand frame 2 for contact angle α.

    The pen is turned by α = q - θ relative to the hand, so
    ``u = (cos α, sin α)`` and ``n = (-sin α, cos α)`` in frame 2.
    """
    c, s = math.cos(alpha), math.sin(alpha)
    return c, s, -s, c


def resolve_force(fx: float, fy: float, alpha: float, finger: int) -> tuple[float, float]:
    """Normal and tangential force felt by a finger (variables 5-8).

    Parameters
    ----------
    fx, fy : float
        Force of the pen on the finger in the hand frame 2 [N].
    alpha : float
        Contact angle α of that finger [rad].
    finger : {UPPER, LOWER}

    Returns
    -------
    (normal, tangential) : tuple of float
        ``normal`` = F̂_n, the magnitude pushing the finger open (>= 0 in a
        contact); ``tangential`` = F̂_t, the component along the pen axis x1
        of the force on the finger (the friction on the pen is -F̂_t).
    """
    ux, uy, nx, ny = contact_axes(alpha)
    along_n = fx * nx + fy * ny
    normal = along_n if finger == UPPER else -along_n  # the upper finger sits on +n, the lower on -n
    return normal, fx * ux + fy * uy


def normal_force(perception: Perception, finger: int) -> float:
    """F̂_n (upper, variable 6) or F̂_n' (lower, variable 8) [N]; NaN when not felt."""
    if finger == UPPER:
        return resolve_force(perception.force_upper_x, perception.force_upper_y, perception.alpha_upper, UPPER)[0]
    return resolve_force(perception.force_lower_x, perception.force_lower_y, perception.alpha_lower, LOWER)[0]


def tangential_force(perception: Perception, finger: int) -> float:
    """F̂_t (upper, variable 5) or F̂_t' (lower, variable 7) [N]; NaN when not felt."""
    if finger == UPPER:
        return resolve_force(perception.force_upper_x, perception.force_upper_y, perception.alpha_upper, UPPER)[1]
    return resolve_force(perception.force_lower_x, perception.force_lower_y, perception.alpha_lower, LOWER)[1]
