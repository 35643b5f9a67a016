"""What a viewer is sent of a state (pen_common.core.viewer): frames and markers (issue 14).

The markers are drawn with the scene's geometry (pen_common.core.scene, the
one ``pen-hand animate`` draws), the frames put the fingertips where the
model has them, contacts are arrows coloured stick / slip, and a lost pen is
shown as such.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pen_common.core import viewer
from pen_common.core.params import load_config
from pen_common.core.records import FINGERS, ContactTruth, PlantTruth
from pen_common.core.scene import CONTACT_COLUMNS, STATE_COLUMNS, Dimensions, scene_of


@pytest.fixture(scope="module")
def dims():
    return Dimensions.from_config(load_config())


def _random_state(rng) -> dict:
    state = {
        "pen_x": rng.uniform(-0.02, 0.02),
        "pen_y": rng.uniform(-0.02, 0.02),
        "pen_angle": rng.uniform(-1.5, 1.5),
        "wrist_angle": rng.uniform(-1.0, 1.0),
        "finger_upper": rng.uniform(0.005, 0.03),
        "finger_lower": rng.uniform(0.005, 0.03),
    }
    for f in FINGERS:
        state[f"contact_{f}_active"] = float(rng.uniform() < 0.7)
        state[f"contact_{f}_sticking"] = float(rng.uniform() < 0.5)
        state[f"contact_{f}_normal_force"] = rng.uniform(0.0, 0.5)
        state[f"contact_{f}_tangential_force"] = rng.uniform(-0.3, 0.3)
    return state


def _by_id(markers):
    return {(m.ns, m.id): m for m in markers}


def test_markers_are_the_scenes_geometry(dims):
    rng = np.random.default_rng(3)
    for _ in range(50):
        state = _random_state(rng)
        sc = scene_of([0.0], {k: [v] for k, v in state.items()}, dims)
        m = _by_id(viewer.markers(state, dims))
        assert np.allclose(m["pen", 0].position[:2], sc.pen_centre[0], atol=1e-15)
        for i in range(2):
            assert np.allclose(m["fingertips", i].position[:2], sc.tips[0, i], atol=1e-15)
            assert np.allclose(m["finger_bodies", i].position[:2], sc.bodies[0, i].mean(axis=0), atol=1e-15)
            arrow = m["contact_forces", i]
            if sc.active[0, i]:
                head, tail = np.array(arrow.points[1][:2]), np.array(arrow.points[0][:2])
                assert np.allclose(head, sc.contact_point[0, i], atol=1e-15)
                assert np.allclose((head - tail) / viewer.FORCE_SCALE, sc.contact_force[0, i], atol=1e-12)
                assert arrow.rgba == (viewer.STICK_RGBA if sc.sticking[0, i] else viewer.SLIP_RGBA)
            else:
                assert arrow.action == "delete"


def test_every_marker_id_once_in_world_sizes_of_the_study(dims):
    state = _random_state(np.random.default_rng(0))
    ms = viewer.markers(state, dims)
    ids = [(m.ns, m.id) for m in ms]
    assert ids == [(ns, i) for ns, idx in viewer.NAMESPACES.items() for i in idx]
    pen = _by_id(ms)["pen", 0]
    assert pen.scale[:2] == (0.132, 0.008) and pen.kind == "cube"
    assert _by_id(ms)["fingertips", 0].scale[0] == 2 * dims.tip_radius


def test_a_lost_pen_is_shown_as_lost(dims):
    state = _random_state(np.random.default_rng(1))
    fine, lost = _by_id(viewer.markers(state, dims)), _by_id(viewer.markers(state, dims, lost=True))
    assert fine["status", 0].action == "delete" and fine["pen", 0].rgba == viewer.PEN_RGBA
    assert lost["status", 0].action == "add" and lost["status", 0].text == "pen lost"
    assert lost["pen", 0].rgba == viewer.LOST_RGBA


def _compose(chain):
    """Pose (x, y, yaw) of the last child of a parent-to-child chain of planar transforms."""
    x = y = yaw = 0.0
    for t in chain:
        x, y = x + math.cos(yaw) * t.x - math.sin(yaw) * t.y, y + math.sin(yaw) * t.x + math.cos(yaw) * t.y
        yaw += t.yaw
    return x, y, yaw


def test_frames_put_the_fingertips_and_the_pen_where_the_model_has_them(dims):
    contact = ContactTruth(active=True, sticking=True, normal_force=0.2, tangential_force=0.01)
    truth = PlantTruth(
        t_ns=10_000_000,
        pen_x=0.003,
        pen_y=-0.002,
        pen_angle=0.4,
        pen_vx=0.0,
        pen_vy=0.0,
        pen_rate=0.0,
        pen_accel=0.0,
        wrist_angle=0.25,
        finger_upper=0.0128,
        finger_lower=0.0131,
        wrist_rate=0.0,
        finger_upper_rate=0.0,
        finger_lower_rate=0.0,
        wrist_torque=0.0,
        finger_upper_force=0.0,
        finger_lower_force=0.0,
        contacts=(contact, ContactTruth()),
    )
    state = viewer.state_columns(truth)
    assert set(state) == set(STATE_COLUMNS) | {f"contact_{f}_{c}" for f in FINGERS for c in CONTACT_COLUMNS}
    tf = {t.child: t for t in (*viewer.static_transforms(), *viewer.transforms(state))}
    parent_of = {c: t.parent for c, t in tf.items()}

    def chain(frame):
        out = []
        while frame != "world":
            out.append(tf[frame])
            frame = parent_of[frame]
        return out[::-1]

    sc = scene_of([0.0], {k: [v] for k, v in state.items()}, dims)
    for i, tip in enumerate(("upper_fingertip", "lower_fingertip")):
        x, y, yaw = _compose(chain(tip))
        assert np.allclose((x, y), sc.tips[0, i], atol=1e-15)
        assert yaw == pytest.approx(truth.wrist_angle)  # hand-frame-2 axes: the wrenches' frame
    assert _compose(chain("pen")) == pytest.approx((truth.pen_x, truth.pen_y, truth.pen_angle))
    q = viewer.Transform("a", "b", yaw=0.7).quaternion()
    assert q == pytest.approx((0.0, 0.0, math.sin(0.35), math.cos(0.35)))
