"""The hand and the pen as geometry in the world frame, from the state alone (no rclpy).

One home for where every body is, so that every picture of a run (the
animation of ``pen-hand animate``, markers of a viewer) draws the same scene
from the same numbers.  Frames and signs are those of
:mod:`pen_common.core.records` (docs/model.md, "Frames"):

* the wrist axis z0 is the world origin; the hand frame 2 is the world frame
  turned by θ, with ``e1 = (cos θ, sin θ)`` and ``e2 = (-sin θ, cos θ)``;
* the upper fingertip's centre is ``+r e2``, the lower one's ``-r' e2`` (r′ is
  measured along -y2: both are positive in a grasp), each a disc of radius d;
* the pen is the rectangle of length L and width w centred at (x, y), its
  axis ``u = (cos q, sin q)`` and normal ``n = (-sin q, cos q)``;
* a contact touches the pen's face on the fingertip's side, at
  ``p + s u + σ (w/2) n`` with ``s = (c - p)·u`` and ``σ = sign((c - p)·n)``;
  the force of the finger on the pen there is ``-σ F_n n + F_t u``
  (F_n the normal force's magnitude, F_t the friction on the pen along x1: the
  kernel's own law, :mod:`pen_sim_node.core.kernel`).

Every function takes numpy arrays (one entry per instant) or scalars and
returns arrays of the same leading shape.  The finger bodies and the wrist are
schematic (the study gives their masses and inertias, not their shapes):
:data:`FINGER_BODY_LENGTH` and :data:`WRIST_RADIUS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "FINGER_BODY_LENGTH",
    "WRIST_RADIUS",
    "STATE_COLUMNS",
    "CONTACT_COLUMNS",
    "Dimensions",
    "hand_axes",
    "fingertip_centres",
    "finger_bodies",
    "pen_corners",
    "pen_outline",
    "contact_geometry",
    "Scene",
    "scene_of",
]

#: length of a drawn finger body, from its fingertip's centre outwards along ±y2 [m] (schematic)
FINGER_BODY_LENGTH = 0.03
#: radius of the drawn wrist (the rotating base on z0, behind the plane of the pen) [m] (schematic)
WRIST_RADIUS = 0.006
#: the state columns a scene is drawn from (names of the truth record and of the plant's fine rows)
STATE_COLUMNS = ("pen_x", "pen_y", "pen_angle", "wrist_angle", "finger_upper", "finger_lower")
#: per fingertip (``contact_<finger>_<name>``): the contact's state a scene draws
CONTACT_COLUMNS = ("active", "sticking", "normal_force", "tangential_force")
FINGERS = ("upper", "lower")


@dataclass(frozen=True)
class Dimensions:
    """The sizes a scene needs [m]: the study's pen and fingertip, the schematic finger body and wrist."""

    pen_length: float
    pen_width: float
    tip_radius: float
    finger_length: float = FINGER_BODY_LENGTH
    wrist_radius: float = WRIST_RADIUS
    pen_end_radius: float = 0.0  # ρ: the outline's corners rounded by it (0: flat ends, the study's)

    @classmethod
    def from_config(cls, cfg: Any) -> Dimensions:
        """The dimensions of a run's configuration (``pen.length``, ``pen.width``, ``pen.end_radius``,
        ``finger.tip_radius``)."""
        world = cfg.world
        return cls(
            pen_length=float(world.pen.length),
            pen_width=float(world.pen.width),
            tip_radius=float(world.finger.tip_radius),
            pen_end_radius=float(world.pen.end_radius),
        )


def hand_axes(theta) -> tuple[np.ndarray, np.ndarray]:
    """The hand frame's axes ``e1``, ``e2`` (world frame) at wrist angle ``theta``: two (..., 2) arrays."""
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)


def fingertip_centres(theta, r_upper, r_lower) -> tuple[np.ndarray, np.ndarray]:
    """Centres of the upper (``+r e2``) and lower (``-r' e2``) fingertips: two (..., 2) arrays [m]."""
    _, e2 = hand_axes(theta)
    return np.asarray(r_upper, dtype=float)[..., None] * e2, -np.asarray(r_lower, dtype=float)[..., None] * e2


def finger_bodies(theta, r_upper, r_lower, dims: Dimensions) -> tuple[np.ndarray, np.ndarray]:
    """Each finger body as a segment (..., 2, 2) from its fingertip's centre outwards along ±y2 [m]."""
    _, e2 = hand_axes(theta)
    up, lo = fingertip_centres(theta, r_upper, r_lower)
    return np.stack([up, up + dims.finger_length * e2], axis=-2), np.stack([lo, lo - dims.finger_length * e2], axis=-2)


def pen_corners(x, y, q, dims: Dimensions) -> np.ndarray:
    """The pen's outline, its four corners (..., 4, 2) in order around it [m]."""
    qa = np.asarray(q, dtype=float)
    u = np.stack([np.cos(qa), np.sin(qa)], axis=-1)
    n = np.stack([-np.sin(qa), np.cos(qa)], axis=-1)
    p = np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=-1)
    a, b = 0.5 * dims.pen_length, 0.5 * dims.pen_width
    return np.stack([p + a * u + b * n, p - a * u + b * n, p - a * u - b * n, p + a * u - b * n], axis=-2)


def pen_outline(x, y, q, dims: Dimensions, arc_points: int = 6) -> np.ndarray:
    """The pen's outline as a polygon (..., m, 2) [m]: :func:`pen_corners` when its ends are flat, else
    each corner replaced by a quarter circle of radius ``dims.pen_end_radius`` (``arc_points`` per corner)."""
    rho = min(max(dims.pen_end_radius, 0.0), 0.5 * dims.pen_width)
    if rho <= 0.0:
        return pen_corners(x, y, q, dims)
    a, b = 0.5 * dims.pen_length - rho, 0.5 * dims.pen_width - rho
    local = []
    for (cx, cy), start in (((a, b), 0.0), ((-a, b), 0.5 * np.pi), ((-a, -b), np.pi), ((a, -b), 1.5 * np.pi)):
        for phi in start + np.linspace(0.0, 0.5 * np.pi, arc_points):
            local.append((cx + rho * np.cos(phi), cy + rho * np.sin(phi)))
    pts = np.asarray(local)  # (m, 2) in the pen frame
    qa = np.asarray(q, dtype=float)[..., None]
    c, s = np.cos(qa), np.sin(qa)
    px = np.asarray(x, dtype=float)[..., None] + c * pts[:, 0] - s * pts[:, 1]
    py = np.asarray(y, dtype=float)[..., None] + s * pts[:, 0] + c * pts[:, 1]
    return np.stack([px, py], axis=-1)


def contact_geometry(x, y, q, centre, normal_force, tangential_force, dims: Dimensions):
    """Where a fingertip touches the pen and the force it applies there.

    Parameters
    ----------
    x, y, q : array_like
        The pen's pose [m, m, rad].
    centre : ndarray (..., 2)
        The fingertip's centre [m] (:func:`fingertip_centres`).
    normal_force, tangential_force : array_like
        |F_n| [N] and F_t, the friction on the pen along its axis [N] (0 when apart).

    Returns
    -------
    (point, force) : two (..., 2) arrays
        The contact point on the pen's face on the fingertip's side [m], and the
        force of the finger on the pen there, world frame [N].
    """
    qa = np.asarray(q, dtype=float)
    u = np.stack([np.cos(qa), np.sin(qa)], axis=-1)
    n = np.stack([-np.sin(qa), np.cos(qa)], axis=-1)
    p = np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=-1)
    d = np.asarray(centre, dtype=float) - p
    s = np.sum(d * u, axis=-1)
    sigma = np.where(np.sum(d * n, axis=-1) >= 0.0, 1.0, -1.0)
    point = p + s[..., None] * u + (sigma * 0.5 * dims.pen_width)[..., None] * n
    fn = np.asarray(normal_force, dtype=float)
    ft = np.asarray(tangential_force, dtype=float)
    force = (-sigma * fn)[..., None] * n + ft[..., None] * u
    return point, force


@dataclass(frozen=True)
class Scene:
    """The scene at every instant of a series (first axis: time), world frame [m, N].

    ``pen``: (n, m, 2) outline (:func:`pen_outline`: the 4 corners when the ends are flat); ``tips``: (n, 2, 2) fingertip centres (upper,
    lower); ``bodies``: (n, 2, 2, 2) finger body segments; ``e2``: (n, 2) the
    hand's y2 axis; ``contact_point`` and ``contact_force``: (n, 2, 2) per
    fingertip; ``active``, ``sticking``: (n, 2) bool; ``t``: (n,) [s].
    """

    t: np.ndarray
    pen: np.ndarray
    pen_centre: np.ndarray
    pen_angle: np.ndarray
    wrist_angle: np.ndarray
    tips: np.ndarray
    bodies: np.ndarray
    e2: np.ndarray
    contact_point: np.ndarray
    contact_force: np.ndarray
    active: np.ndarray
    sticking: np.ndarray
    dims: Dimensions

    def __len__(self) -> int:
        return len(self.t)


def scene_of(t, columns: Mapping[str, Any], dims: Dimensions) -> Scene:
    """The :class:`Scene` of a series of states.

    Parameters
    ----------
    t : array_like
        Times [s], one per row.
    columns : mapping
        :data:`STATE_COLUMNS` and ``contact_<finger>_<name>`` for each of
        :data:`CONTACT_COLUMNS`: the names of a trajectory's ``truth`` and of
        the plant's fine rows (:data:`pen_sim_node.core.layout.REC_COLUMNS`) alike.

    Raises
    ------
    KeyError
        A column is missing (named).
    """
    missing = [
        k for k in (*STATE_COLUMNS, *(f"contact_{f}_{c}" for f in FINGERS for c in CONTACT_COLUMNS)) if k not in columns
    ]
    if missing:
        raise KeyError(f"scene columns missing: {', '.join(missing)}")
    col = {k: np.asarray(v) for k, v in columns.items()}
    x, y, q, th = (col[k].astype(float) for k in ("pen_x", "pen_y", "pen_angle", "wrist_angle"))
    ru, rl = col["finger_upper"].astype(float), col["finger_lower"].astype(float)
    up, lo = fingertip_centres(th, ru, rl)
    bu, bl = finger_bodies(th, ru, rl, dims)
    _, e2 = hand_axes(th)
    points, forces, active, sticking = [], [], [], []
    for finger, centre in zip(FINGERS, (up, lo)):
        on = col[f"contact_{finger}_active"].astype(bool)
        fn = np.where(on, col[f"contact_{finger}_normal_force"].astype(float), 0.0)
        ft = np.where(on, col[f"contact_{finger}_tangential_force"].astype(float), 0.0)
        pt, fo = contact_geometry(x, y, q, centre, fn, ft, dims)
        points.append(pt)
        forces.append(fo)
        active.append(on)
        sticking.append(on & col[f"contact_{finger}_sticking"].astype(bool))
    return Scene(
        t=np.asarray(t, dtype=float),
        pen=pen_outline(x, y, q, dims),
        pen_centre=np.stack([x, y], axis=-1),
        pen_angle=q,
        wrist_angle=th,
        tips=np.stack([up, lo], axis=1),
        bodies=np.stack([bu, bl], axis=1),
        e2=e2,
        contact_point=np.stack(points, axis=1),
        contact_force=np.stack(forces, axis=1),
        active=np.stack(active, axis=1),
        sticking=np.stack(sticking, axis=1),
        dims=dims,
    )
