"""What the messages carry, as pure functions (no rclpy).

The node graph carries every record field as a float64 message field, which is
lossless, except the pen's orientation: ``geometry_msgs/Pose`` holds it as a
unit quaternion.  A planar pose turned by the yaw ``q`` about z is the
quaternion ``(x, y, z, w) = (0, 0, sin(q/2), cos(q/2))``; reading it back gives
``q`` only modulo 2π and only to a few ulp.  The in-process runner passes every
estimate through :func:`estimate_roundtrip` and the ROS converters
(``ros_conversions.py``) use these same functions, so that both paths compute
bit-identical numbers (docs/architecture.md, step 3).
"""

from __future__ import annotations

import math

from pen_common.core.records import Estimate


def yaw_to_quaternion(yaw: float) -> tuple[float, float]:
    """Quaternion (z, w) of a rotation by ``yaw`` about z (x = y = 0).

    Parameters
    ----------
    yaw : float
        Angle about z [rad], e.g. the pen angle q̂ of eq 4.1.

    Returns
    -------
    (z, w) : tuple of float
        ``(sin(yaw/2), cos(yaw/2))``, a unit quaternion.
    """
    half = 0.5 * float(yaw)
    return math.sin(half), math.cos(half)


def quaternion_to_yaw(z: float, w: float) -> float:
    """Yaw about z of the quaternion (0, 0, z, w), in (-π, π].

    ``2·atan2(z, w)`` is exact for unnormalised quaternions too and, unlike the
    general ``atan2(2(wz + xy), 1 - 2(y² + z²))``, keeps full relative accuracy
    near zero.  The result is wrapped into (-π, π]: a Pose cannot say how many
    turns the pen has made.
    """
    yaw = 2.0 * math.atan2(float(z), float(w))
    if yaw > math.pi:
        yaw -= 2.0 * math.pi
    elif yaw <= -math.pi:
        yaw += 2.0 * math.pi
    return yaw


def yaw_roundtrip(yaw: float) -> float:
    """``yaw`` as it comes back out of a Pose message: :func:`yaw_to_quaternion`, then
    :func:`quaternion_to_yaw`, the same operations written out (this runs every sample)."""
    half = 0.5 * float(yaw)
    out = 2.0 * math.atan2(math.sin(half), math.cos(half))
    if out > math.pi:
        out -= 2.0 * math.pi
    elif out <= -math.pi:
        out += 2.0 * math.pi
    return out


def estimate_roundtrip(estimate: Estimate) -> Estimate:
    """The estimate as the controller receives it through the node graph.

    The angle goes through the quaternion of a ``PoseStamped``; position,
    velocities (``TwistStamped``), ŝ, ŝ' and the flags are float64 or bool
    fields and come back exact.

    Parameters
    ----------
    estimate : Estimate

    Returns
    -------
    Estimate
        A new record; ``estimate`` is not modified.
    """
    # a field-for-field copy (3x faster than dataclasses.replace: this runs every sample)
    out = object.__new__(Estimate)
    out.__dict__.update(estimate.__dict__)
    out.angle = yaw_roundtrip(estimate.angle)
    return out
