"""The hand and the pen as a robot description (URDF), written from the configuration (no rclpy).

The one source of the numbers is the parameter file (``config/pen_hand.yaml``):
:func:`robot_description` writes the URDF of a :class:`~pen_common.core.params.Config`,
the simulator publishes it on ``/robot_description`` (the run's own configuration),
and the copy in the package's share directory (``src/pen_sim_node/urdf/pen_hand.urdf``,
installed to ``share/pen_sim_node/urdf/``) is the one of the default configuration,
checked against it by ``tests/test_robot_description.py`` and rewritten by
``python -m pen_common.core.urdf > src/pen_sim_node/urdf/pen_hand.urdf``.

The model (study section 2, Fig 2.2; frames and signs of :mod:`pen_common.core.records`):

* ``world`` (frame 0): origin on the wrist axis z0, x right, y up, gravity along -y;
  ``base_link``, the fixed base, sits on it (fixed joint).
* ``wrist_joint`` (θ, continuous, about z0): ``base_link`` -> ``hand`` (frame 2, the
  world frame turned by θ; the rotating base, inertia I_b).
* ``upper_finger_joint`` (r, prismatic along +y2) and ``lower_finger_joint``
  (r', prismatic along **-y2**: r' is measured along -y2, so both are positive in
  a grasp and a positive force opens either finger): ``hand`` -> ``upper_finger``,
  ``lower_finger``, each the whole finger the joint moves (mass m_f, inertia I_f),
  its origin at its fingertip's centre.
* ``upper_fingertip``, ``lower_fingertip`` (fixed on their fingers): the round
  fingertips of radius d, the frames of the fingertip wrenches (hand-frame-2 axes).
* ``pen_joint`` (planar, normal z): ``world`` -> ``pen`` (frame 1: at the pen's centre,
  x1 along its axis), the pen as its own body, a cylinder of length L and diameter w;
  its three coordinates are ``pen_x``, ``pen_y``, ``pen_yaw`` of ``/sim/joint_states``.

The hand's movable joints are :data:`pen_common.core.records.JOINT_NAMES`, the names
of ``/joint_states``, in that order.  The study gives the inertia about z only (the
model is planar): the other two diagonal entries are set to it, the pen's about its
own axis to a solid cylinder's, ``m w^2 / 8``.  The finger bodies and the wrist are
drawn schematically, as :mod:`pen_common.core.scene` draws them.  What the
configuration does not hold is named below, with why: the base's mass (no equation of
the model uses it: the rotating base's centre is on its fixed axis) and the joints'
position and speed limits (the simulator enforces none; URDF requires them).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

from pen_common.core.params import load_config
from pen_common.core.records import JOINT_NAMES
from pen_common.core.scene import FINGER_BODY_LENGTH, WRIST_RADIUS

__all__ = [
    "ROBOT_NAME",
    "WORLD",
    "BASE",
    "HAND",
    "PEN",
    "FINGER_LINKS",
    "FINGERTIP_LINKS",
    "PEN_JOINT",
    "BASE_MASS",
    "Joint",
    "joints",
    "links",
    "robot_description",
]

ROBOT_NAME = "pen_hand"
WORLD, BASE, HAND, PEN = "world", "base_link", "hand", "pen"
#: the whole fingers (moved by the prismatic joints) and their round tips, upper then lower
FINGER_LINKS = ("upper_finger", "lower_finger")
FINGERTIP_LINKS = ("upper_fingertip", "lower_fingertip")
PEN_JOINT = "pen_joint"
WRIST_JOINT, UPPER_JOINT, LOWER_JOINT = JOINT_NAMES
#: kg, the base's mass [T1] 158.7 g: not in the configuration, no equation of the model uses it
BASE_MASS = 0.1587
#: m/s and rad/s: URDF's required speed limit of the prismatic joints (the simulator enforces none)
SPEED_LIMIT = 10.0
#: m, the drawn fixed base behind the wrist (schematic): radius and thickness
BASE_RADIUS, BASE_THICKNESS = 0.02, 0.01


@dataclass(frozen=True)
class Joint:
    """One joint of the description: ``kind`` is URDF's joint type."""

    name: str
    kind: str  # fixed, continuous, prismatic, planar
    parent: str
    child: str
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)


def joints() -> tuple[Joint, ...]:
    """Every joint, parents before children (the frame tree /tf and /tf_static carry)."""
    return (
        Joint("world_to_base", "fixed", WORLD, BASE),
        Joint(WRIST_JOINT, "continuous", BASE, HAND),
        Joint(UPPER_JOINT, "prismatic", HAND, FINGER_LINKS[0], (0.0, 1.0, 0.0)),
        Joint(LOWER_JOINT, "prismatic", HAND, FINGER_LINKS[1], (0.0, -1.0, 0.0)),
        Joint("upper_fingertip_joint", "fixed", FINGER_LINKS[0], FINGERTIP_LINKS[0]),
        Joint("lower_fingertip_joint", "fixed", FINGER_LINKS[1], FINGERTIP_LINKS[1]),
        Joint(PEN_JOINT, "planar", WORLD, PEN),
    )


def links() -> tuple[str, ...]:
    """Every link (frame) of the description, the root ``world`` first."""
    return (WORLD, *(j.child for j in joints()))


def _f(x: float) -> str:
    """A number as URDF holds it: the shortest text that reads back as the same float."""
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _inertial(mass: float, ixx: float, iyy: float, izz: float) -> list[str]:
    return [
        "    <inertial>",
        '      <origin xyz="0 0 0" rpy="0 0 0"/>',
        f'      <mass value="{_f(mass)}"/>',
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>',
        "    </inertial>",
    ]


def _shape(tag: str, geometry: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), material: str = "") -> list[str]:
    out = [
        f"    <{tag}>",
        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
        f"      <geometry>{geometry}</geometry>",
    ]
    if material:
        out.append(f'      <material name="{material}"/>')
    out.append(f"    </{tag}>")
    return out


def _link(name: str, body: list[str]) -> list[str]:
    return [f'  <link name="{name}">', *body, "  </link>"] if body else [f'  <link name="{name}"/>']


def robot_description(cfg: Any) -> str:
    """The URDF of the hand and the pen with the dimensions and inertias of ``cfg``.

    Parameters
    ----------
    cfg : pen_common.core.params.Config
        Its ``pen.*``, ``finger.*``, ``base.inertia`` and ``hand.effort_limit.*`` are used.

    Returns
    -------
    str
        The URDF document (XML), deterministic: the same configuration gives the same text.
    """
    world, sim = cfg.world, cfg.sim
    length, width = float(world.pen.length), float(world.pen.width)
    pen_mass, pen_izz = float(world.pen.mass), float(world.pen.inertia)
    finger_mass, finger_izz = float(world.finger.mass), float(world.finger.inertia)
    tip = float(world.finger.tip_radius)
    base_izz = float(world.base.inertia)
    wrist_effort = float(sim.hand.effort_limit.wrist)
    finger_effort = float(sim.hand.effort_limit.finger)
    reach = float(sim.lost.max_distance)
    half_pi = 1.5707963267948966
    body_w = tip  # the drawn finger body's width and depth [m]
    lines = [
        '<?xml version="1.0"?>',
        "<!-- The pen-wiggling hand and its pen (study section 2, Table 1), written by pen_common.core.urdf",
        "     from config/pen_hand.yaml: do not edit, regenerate (python -m pen_common.core.urdf). -->",
        f'<robot name="{ROBOT_NAME}">',
        '  <material name="base"><color rgba="0.35 0.35 0.4 1"/></material>',
        '  <material name="wrist"><color rgba="0.5 0.5 0.55 1"/></material>',
        '  <material name="finger"><color rgba="0.8 0.65 0.5 1"/></material>',
        '  <material name="fingertip"><color rgba="0.95 0.75 0.6 1"/></material>',
        '  <material name="pen"><color rgba="0.1 0.3 0.9 1"/></material>',
    ]
    base_disc = f'<cylinder radius="{_f(BASE_RADIUS)}" length="{_f(BASE_THICKNESS)}"/>'
    wrist_disc = f'<cylinder radius="{_f(WRIST_RADIUS)}" length="{_f(BASE_THICKNESS)}"/>'
    behind = (0.0, 0.0, -(tip + 1.5 * BASE_THICKNESS))  # the base behind the plane of the pen
    wrist_at = (0.0, 0.0, -(tip + 0.5 * BASE_THICKNESS))
    tip_sphere = f'<sphere radius="{_f(tip)}"/>'
    body_box = f'<box size="{_vec((body_w, FINGER_BODY_LENGTH, body_w))}"/>'
    pen_rod = f'<cylinder radius="{_f(0.5 * width)}" length="{_f(length)}"/>'
    body = {
        WORLD: [],
        BASE: _shape("visual", base_disc, behind, material="base"),
        HAND: [
            *_inertial(BASE_MASS, base_izz, base_izz, base_izz),
            *_shape("visual", wrist_disc, wrist_at, material="wrist"),
        ],
        FINGERTIP_LINKS[0]: [
            *_shape("visual", tip_sphere, material="fingertip"),
            *_shape("collision", tip_sphere),
        ],
        FINGERTIP_LINKS[1]: [
            *_shape("visual", tip_sphere, material="fingertip"),
            *_shape("collision", tip_sphere),
        ],
        PEN: [
            *_inertial(pen_mass, pen_mass * width * width / 8.0, pen_izz, pen_izz),
            *_shape("visual", pen_rod, rpy=(0.0, half_pi, 0.0), material="pen"),
            *_shape("collision", pen_rod, rpy=(0.0, half_pi, 0.0)),
        ],
    }
    for link, sign in zip(FINGER_LINKS, (1.0, -1.0)):
        body[link] = [
            *_inertial(finger_mass, finger_izz, finger_izz, finger_izz),
            *_shape("visual", body_box, (0.0, sign * 0.5 * FINGER_BODY_LENGTH, 0.0), material="finger"),
        ]
    for name in links():
        lines += _link(name, body[name])
    for j in joints():
        lines += [
            f'  <joint name="{j.name}" type="{j.kind}">',
            f'    <parent link="{j.parent}"/>',
            f'    <child link="{j.child}"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        ]
        if j.kind != "fixed":
            lines.append(f'    <axis xyz="{_vec(j.axis)}"/>')
        if j.kind == "continuous":
            lines.append(f'    <limit effort="{_f(wrist_effort)}" velocity="{_f(SPEED_LIMIT)}"/>')
        elif j.kind == "prismatic":
            lines.append(
                f'    <limit lower="0.0" upper="{_f(reach)}" effort="{_f(finger_effort)}" velocity="{_f(SPEED_LIMIT)}"/>'
            )
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m pen_common.core.urdf [CONFIG]``: print the URDF of a parameter file (default: the default)."""
    args = sys.argv[1:] if argv is None else argv
    sys.stdout.write(robot_description(load_config(args[0] if args else None)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
