"""A ``trajectory.npz`` changed or damaged since it was saved is refused on load, naming the file and what is
wrong; before, plotting it failed with numpy's words (a missing key, a shape, a type: found by a review).
An unchanged file loads as it was saved."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    from pen_common.core.params import load_config
    from pen_hand.core import inprocess

    traj = inprocess.run(load_config(), duration=0.1)
    path = tmp_path_factory.mktemp("traj") / "trajectory.npz"
    traj.save(path)
    with np.load(path, allow_pickle=False) as z:
        return path, {k: z[k] for k in z.files}


def _meta(arrays, **changes):
    meta = json.loads(str(arrays["meta_json"]))
    meta.update(changes)
    return {**arrays, "meta_json": np.array(json.dumps(meta))}


CHANGES = {
    "a truth series missing": (lambda a: {k: v for k, v in a.items() if k != "truth/pen_angle"}, "no truth/pen_angle"),
    "times reversed": (lambda a: {**a, "t": a["t"][::-1].copy()}, "increasing series"),
    "times not numbers": (lambda a: {**a, "t": a["t"].astype(str)}, "increasing series"),
    "a series short": (lambda a: {**a, "truth/pen_x": a["truth/pen_x"][:-1]}, "truth/pen_x is not a numeric series"),
    "a series of two columns": (
        lambda a: {**a, "truth/pen_x": np.stack([a["truth/pen_x"]] * 2, 1)},
        "truth/pen_x is not a numeric series",
    ),
    "t_lost text": (lambda a: _meta(a, t_lost="soon"), "t_lost = 'soon'"),
    "pen_lost text": (lambda a: _meta(a, pen_lost="no"), "no pen_lost of True or False"),
    "wall_s infinite": (lambda a: _meta(a, wall_s=float("inf")), "wall_s = inf"),
}


@pytest.mark.parametrize("change", list(CHANGES))
def test_a_changed_trajectory_is_refused_naming_the_file_and_what(saved, tmp_path, change):
    from pen_hand.core.trajectory import Trajectory

    _, arrays = saved
    edit, needle = CHANGES[change]
    path = tmp_path / "trajectory.npz"
    np.savez(path, **edit(arrays))
    with pytest.raises(ValueError, match="trajectory.npz") as err:
        Trajectory.load(path)
    assert needle in str(err.value), err.value


def test_an_unchanged_trajectory_loads_as_saved(saved):
    from pen_hand.core.trajectory import Trajectory

    path, arrays = saved
    traj = Trajectory.load(path)
    assert np.array_equal(traj.t, arrays["t"]) and np.array_equal(traj.truth["pen_angle"], arrays["truth/pen_angle"])
