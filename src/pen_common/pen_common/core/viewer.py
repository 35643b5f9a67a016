"""What a viewer (RViz, Foxglove) is sent of one sample: frames and markers, from the state alone (no rclpy).

Pure functions of one recorded state (a :class:`~pen_common.core.records.PlantTruth`,
or the same columns of a trajectory's ``truth``): the ROS layer
(:mod:`pen_sim_node.ros.scene_msgs`) only copies what they return into
``tf2_msgs/TFMessage`` and ``visualization_msgs/MarkerArray``.

Frames: the links of the robot description (:mod:`pen_common.core.urdf`).  Its fixed
joints are :func:`static_transforms` (``/tf_static``, published once); its moving
joints, the wrist θ, the fingers r and r' and the pen's planar joint, are
:func:`transforms` of a state (``/tf``, every sample).  Every frame a message of the
graph names (``world``, ``upper_fingertip``, ``lower_fingertip``) is one of them.

Markers (:func:`markers`), all in ``world`` so that a viewer whose fixed frame is
``world`` needs nothing else: the pen (its L x w body), the fingertips (discs of
radius d), the finger bodies and the wrist (schematic, as :mod:`pen_common.core.scene`
draws them for ``pen-hand animate``: one geometry for every picture of a run), each
contact's force as an arrow pointing at the contact point (its length
:data:`FORCE_SCALE` per newton; green sticking, orange slipping; removed when the
contact is open), and, once the pen is lost, the pen greyed out and a "pen lost" text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pen_common.core.records import FINGERS, PlantTruth
from pen_common.core.scene import CONTACT_COLUMNS, STATE_COLUMNS, Dimensions
from pen_common.core.urdf import BASE, FINGER_LINKS, HAND, PEN, WORLD, joints

__all__ = [
    "FORCE_SCALE",
    "STICK_RGBA",
    "SLIP_RGBA",
    "PEN_RGBA",
    "LOST_RGBA",
    "Transform",
    "MarkerSpec",
    "state_columns",
    "static_transforms",
    "transforms",
    "frames",
    "markers",
]

#: length of a contact force arrow per newton of force [m/N] (the default grasp's F_n ~ 0.2 N: ~2 cm)
FORCE_SCALE = 0.1
STICK_RGBA = (0.1, 0.8, 0.2, 1.0)
SLIP_RGBA = (1.0, 0.5, 0.0, 1.0)
PEN_RGBA = (0.1, 0.3, 0.9, 1.0)
LOST_RGBA = (0.5, 0.5, 0.5, 0.5)
TIP_RGBA = (0.95, 0.75, 0.6, 0.9)
FINGER_RGBA = (0.8, 0.65, 0.5, 1.0)
WRIST_RGBA = (0.5, 0.5, 0.55, 1.0)
TEXT_RGBA = (1.0, 0.2, 0.2, 1.0)
#: the namespaces of :func:`markers`, each with its marker ids
NAMESPACES = {
    "pen": (0,),
    "fingertips": (0, 1),
    "finger_bodies": (0, 1),
    "wrist": (0,),
    "contact_forces": (0, 1),
    "status": (0,),
}


@dataclass(frozen=True)
class Transform:
    """``child``'s pose in ``parent``: a translation [m] and a rotation about z [rad] (the model is planar)."""

    parent: str
    child: str
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def quaternion(self) -> tuple[float, float, float, float]:
        """(x, y, z, w) of the rotation."""
        return (0.0, 0.0, math.sin(0.5 * self.yaw), math.cos(0.5 * self.yaw))


@dataclass(frozen=True)
class MarkerSpec:
    """One ``visualization_msgs/Marker`` as plain data, in ``world``.

    ``kind``: cube, sphere, cylinder, arrow or text (Marker's types); ``action``:
    add or delete.  ``position``, ``yaw``, ``scale`` as Marker's pose and scale;
    an arrow is drawn from ``points[0]`` to ``points[1]`` (its scale: shaft
    diameter, head diameter, head length).
    """

    ns: str
    id: int
    kind: str
    action: str = "add"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = ()
    text: str = ""


def state_columns(truth: PlantTruth) -> dict[str, float]:
    """The columns of one state a scene is drawn from (:data:`pen_common.core.scene.STATE_COLUMNS`
    and ``contact_<finger>_<name>``), as a trajectory's ``truth`` names them."""
    out: dict[str, float] = {name: float(getattr(truth, name)) for name in STATE_COLUMNS}
    for finger, c in zip(FINGERS, truth.contacts):
        for name in CONTACT_COLUMNS:
            out[f"contact_{finger}_{name}"] = float(getattr(c, name))
    return out


def static_transforms() -> tuple[Transform, ...]:
    """The description's fixed joints (``/tf_static``): identity transforms, parent to child."""
    return tuple(Transform(j.parent, j.child) for j in joints() if j.kind == "fixed")


def transforms(state: Mapping[str, Any]) -> tuple[Transform, ...]:
    """The description's moving joints at one state (``/tf``): wrist, fingers, pen.

    ``state``: :func:`state_columns` (or any mapping with :data:`~pen_common.core.scene.STATE_COLUMNS`).
    """
    return (
        Transform(BASE, HAND, yaw=float(state["wrist_angle"])),
        Transform(HAND, FINGER_LINKS[0], y=float(state["finger_upper"])),
        Transform(HAND, FINGER_LINKS[1], y=-float(state["finger_lower"])),
        Transform(WORLD, PEN, x=float(state["pen_x"]), y=float(state["pen_y"]), yaw=float(state["pen_angle"])),
    )


def frames() -> set[str]:
    """Every frame :func:`static_transforms` and :func:`transforms` define (their children and ``world``)."""
    moving = transforms({k: 0.0 for k in STATE_COLUMNS})
    return {WORLD} | {t.child for t in (*static_transforms(), *moving)}


def _geometry(state: Mapping[str, Any], dims: Dimensions):
    """The scene of one state, in plain floats (the simulator draws one every sample: numpy's per-call
    cost would be most of it).  The formulas are :mod:`pen_common.core.scene`'s, which
    ``tests/test_viewer.py`` checks this against (:func:`pen_common.core.scene.scene_of`)."""
    x, y, q = float(state["pen_x"]), float(state["pen_y"]), float(state["pen_angle"])
    th = float(state["wrist_angle"])
    e2 = (-math.sin(th), math.cos(th))
    u, n = (math.cos(q), math.sin(q)), (-math.sin(q), math.cos(q))
    tips: list[tuple[float, float]] = []
    bodies: list[tuple[float, float]] = []
    contacts: list[tuple[tuple[float, float], tuple[float, float], bool] | None] = []
    for finger, r, sign in zip(FINGERS, (float(state["finger_upper"]), float(state["finger_lower"])), (1.0, -1.0)):
        c = (sign * r * e2[0], sign * r * e2[1])
        tips.append(c)
        half = 0.5 * dims.finger_length * sign  # the body's middle: from the centre outwards along ±y2
        bodies.append((c[0] + half * e2[0], c[1] + half * e2[1]))
        if not bool(state[f"contact_{finger}_active"]):
            contacts.append(None)
            continue
        dx, dy = c[0] - x, c[1] - y
        along = dx * u[0] + dy * u[1]
        sigma = 1.0 if dx * n[0] + dy * n[1] >= 0.0 else -1.0
        half_w = sigma * 0.5 * dims.pen_width
        point = (x + along * u[0] + half_w * n[0], y + along * u[1] + half_w * n[1])
        fn, ft = float(state[f"contact_{finger}_normal_force"]), float(state[f"contact_{finger}_tangential_force"])
        force = (-sigma * fn * n[0] + ft * u[0], -sigma * fn * n[1] + ft * u[1])
        sticking = bool(state[f"contact_{finger}_sticking"])
        contacts.append((point, force, sticking))
    return tips, bodies, contacts


def markers(state: Mapping[str, Any], dims: Dimensions, lost: bool = False) -> list[MarkerSpec]:
    """The markers of one state (see the module docstring), every id of :data:`NAMESPACES` once, in order.

    Parameters
    ----------
    state : mapping
        :func:`state_columns` of the state.
    dims : Dimensions
        :meth:`pen_common.core.scene.Dimensions.from_config` of the run's configuration.
    lost : bool
        The pen is lost (the simulator's verdict): drawn greyed out, with a "pen lost" text.
    """
    tips, bodies, contacts = _geometry(state, dims)
    x, y, q, th = (float(state[k]) for k in ("pen_x", "pen_y", "pen_angle", "wrist_angle"))
    d, w = dims.tip_radius, dims.pen_width
    out = [
        MarkerSpec(
            "pen",
            0,
            "cube",
            position=(x, y, 0.0),
            yaw=q,
            scale=(dims.pen_length, w, w),
            rgba=LOST_RGBA if lost else PEN_RGBA,
        )
    ]
    for i, c in enumerate(tips):
        out.append(
            MarkerSpec("fingertips", i, "cylinder", position=(c[0], c[1], 0.0), scale=(2 * d, 2 * d, w), rgba=TIP_RGBA)
        )
    for i, b in enumerate(bodies):
        out.append(
            MarkerSpec(
                "finger_bodies",
                i,
                "cube",
                position=(b[0], b[1], 0.0),
                yaw=th,
                scale=(d, dims.finger_length, d),
                rgba=FINGER_RGBA,
            )
        )
    r = dims.wrist_radius
    out.append(
        MarkerSpec(
            "wrist", 0, "cylinder", position=(0.0, 0.0, -(d + 0.5 * r)), scale=(2 * r, 2 * r, r), rgba=WRIST_RGBA
        )
    )
    for i, contact in enumerate(contacts):
        if contact is None:
            out.append(MarkerSpec("contact_forces", i, "arrow", action="delete"))
            continue
        (px, py), (fx, fy), sticking = contact
        # the arrow points at the contact, from the finger's side: the push of the finger on the pen
        tail = (px - FORCE_SCALE * fx, py - FORCE_SCALE * fy, 0.0)
        out.append(
            MarkerSpec(
                "contact_forces",
                i,
                "arrow",
                points=(tail, (px, py, 0.0)),
                scale=(0.1 * d, 0.25 * d, 0.3 * d),
                rgba=STICK_RGBA if sticking else SLIP_RGBA,
            )
        )
    if lost:
        out.append(
            MarkerSpec(
                "status",
                0,
                "text",
                position=(x, y + 4 * d, 0.0),
                scale=(0.0, 0.0, 2 * d),
                rgba=TEXT_RGBA,
                text="pen lost",
            )
        )
    else:
        out.append(MarkerSpec("status", 0, "text", action="delete"))
    return out
