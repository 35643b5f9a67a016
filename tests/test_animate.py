"""``pen-hand animate`` and the scene it draws; the Foxglove layout's paths (issue 14, items 4 and 6)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.scene import Dimensions, contact_geometry, fingertip_centres, pen_corners

REPO = Path(__file__).resolve().parents[1]
LAYOUT = REPO / "config" / "foxglove" / "pen_hand_layout.json"


def test_scene_geometry_follows_the_frames_of_the_model():
    dims = Dimensions(pen_length=0.132, pen_width=0.008, tip_radius=0.00889)
    up, lo = fingertip_centres(math.pi / 2, 0.0128, 0.0130)  # θ = 90°: y2 points along -x
    assert up == pytest.approx([-0.0128, 0.0]) and lo == pytest.approx([0.0130, 0.0])
    corners = pen_corners(0.01, 0.0, 0.0, dims)
    assert corners[:, 0].max() == pytest.approx(0.01 + 0.066) and corners[:, 1].max() == pytest.approx(0.004)
    # the upper finger above a level pen pushes it down at the pen's upper face; friction along x1
    point, force = contact_geometry(0.0, 0.0, 0.0, np.array([0.02, 0.0128]), 0.3, 0.05, dims)
    assert point == pytest.approx([0.02, 0.004]) and force == pytest.approx([0.05, -0.3])


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("animate") / "run"
    from pen_hand.cli import main

    assert main(["run", "--in-process", "--duration", "0.6", "--out", str(out), "--json"]) == 0
    return out


def _frames(path: Path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames


def test_animate_writes_a_gif_with_the_expected_number_of_frames(run_folder, tmp_path, capsys):
    from pen_hand.cli import main
    from pen_hand.core.trajectory import Trajectory

    out = tmp_path / "a.gif"
    assert main(["animate", str(run_folder), "--out", str(out), "--speed", "0.5", "--fps", "10", "--end", "0.4"]) == 0
    t0 = float(Trajectory.load(run_folder / "trajectory.npz").fine["t"][0])
    expected = math.floor((0.4 - t0) * 10 / 0.5 + 1e-9) + 1  # frames at t0 + i·speed/fps up to --end
    assert _frames(out) == expected
    assert re.search(rf"{expected} frames, 10 fps, speed 0.5", capsys.readouterr().out)


def test_a_folder_with_neither_trajectory_nor_bag_is_refused(run_folder, tmp_path):
    """(The bag route itself: tests/integration/test_animate_bag.py, on a real graph run's bag.)"""
    from pen_hand.cli.animate import main as animate_main

    folder = tmp_path / "bag-only"
    folder.mkdir()
    (folder / "config.yaml").write_text((run_folder / "config.yaml").read_text())
    with pytest.raises(ValueError, match="neither trajectory.npz nor bag/"):
        animate_main(_args(folder, tmp_path / "b.gif"))


def _args(folder, out, **kw):
    import argparse

    base = {"run_folder": str(folder), "out": str(out), "speed": "1", "fps": "20", "start": None, "end": None}
    return argparse.Namespace(**{**base, **kw, "no_progress": True})


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--speed", "0"], r"--speed 0.0: allowed: a number > 0"),
        (["--speed", "fast"], r"--speed 'fast': not a number"),
        (["--fps", "0"], r"--fps 0: allowed: an integer from 1 to 60"),
        (["--out", "x.avi"], r"--out 'x.avi': unknown format '.avi'; allowed: FILE.gif, FILE.mp4"),
        (["--start", "2", "--end", "1"], r"--end 1.0: allowed: a time after --start 2.0"),
    ],
)
def test_bad_options_are_refused_in_one_line_before_anything_is_drawn(run_folder, argv, message):
    proc = subprocess.run(
        [sys.executable, "-m", "pen_hand", "animate", str(run_folder), *argv],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), proc.stderr


def test_mp4_without_ffmpeg_names_the_option(run_folder, monkeypatch):
    import shutil

    from pen_hand.core.animation_request import check_animation_request

    monkeypatch.setattr(shutil, "which", lambda name: None)  # a machine without ffmpeg
    with pytest.raises(ValueError, match=r"--out 'x.mp4': an MP4 needs ffmpeg .* --out FILE.gif"):
        check_animation_request(out="x.mp4", speed=1.0, fps=20)


def test_foxglove_layout_plots_topics_the_graph_has():
    from pen_common.ros import graph
    from pen_hand.ros.foxglove_bridge import REFERENCE_TOPIC
    from pen_sim_node.ros.truth_msgs import SIM_CONTACT_NAMES, SIM_JOINT_NAMES

    layout = json.loads(LAYOUT.read_text())
    topics = set(graph.TOPIC) | {REFERENCE_TOPIC}
    panels = layout["configById"]
    assert panels["3D!scene"]["followTf"] == graph.WORLD
    paths = [s["value"] for cfg in panels.values() for s in cfg.get("paths", ())]
    for value in paths:
        assert value.split(".")[0] in topics, value
    # the indices name what the plots' labels say
    assert SIM_JOINT_NAMES[0] == "wrist_joint"
    for index, name in ((0, "upper_fingertip_contact"), (2, "upper_fingertip_friction")):
        assert SIM_CONTACT_NAMES[index] == name
    for index, name in ((6, "lower_fingertip_contact"), (8, "lower_fingertip_friction")):
        assert SIM_CONTACT_NAMES[index] == name
    wanted = {"q": "/sim/pen/pose.", "q̂": "/pen/pose_estimate.", "θ": "/sim/joint_states.position[0]"}
    for what, prefix in wanted.items():
        assert any(p.startswith(prefix) for p in paths), what
    # q_r as the controller sent it (position [q_r] of /pen/reference, a graph topic)
    assert any(p.startswith("/sim/contacts.effort") for p in paths) and f"{REFERENCE_TOPIC}.position[0]" in paths
    assert REFERENCE_TOPIC in graph.TOPIC


@pytest.mark.parametrize("port", ["-1", "65536", "http", "1.5"])
def test_foxglove_port_is_checked(port):
    from pen_hand.ros.foxglove_bridge import check_port

    with pytest.raises(ValueError, match=r"--foxglove-port .*: allowed: an integer from 0 \(any free port\) to 65535"):
        check_port(port)


def test_dimensions_come_from_the_config():
    cfg = load_config()
    d = Dimensions.from_config(cfg)
    assert (d.pen_length, d.pen_width, d.tip_radius) == (0.132, 0.008, 0.00889)


@pytest.mark.skipif(__import__("shutil").which("ffprobe") is None, reason="no ffmpeg/ffprobe on this machine")
def test_animate_writes_an_mp4_when_ffmpeg_is_there(run_folder, tmp_path):
    from pen_hand.cli import main

    out = tmp_path / "a.mp4"
    assert main(["animate", str(run_folder), "--out", str(out), "--fps", "10", "--end", "0.3", "--no-progress"]) == 0
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0"]
        + ["-show_entries", "stream=nb_read_frames,codec_name", "-of", "csv=p=0", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    codec, frames = probe.stdout.strip().split(",")
    assert codec == "h264" and int(frames) == 3  # t0 + 0, 0.1, 0.2 (t0 = the first fine row, 1 ms)


def test_a_taken_foxglove_port_is_refused_before_anything_starts(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = subprocess.run(
            [sys.executable, "-m", "pen_hand", "run", "--foxglove", "--foxglove-port", str(port)]
            + ["--out", str(tmp_path / "run")],
            capture_output=True,
            text=True,
            cwd=REPO,
        )
    assert proc.returncode == 2
    assert re.fullmatch(
        rf"pen-hand: error: --foxglove-port {port}: cannot listen on 127\.0\.0\.1:{port} \(.*in use.*\); "
        r"allowed: a free port, or 0 for any free port",
        proc.stderr.strip(),
    ), proc.stderr
    assert not (tmp_path / "run").exists()  # no run folder, no process
