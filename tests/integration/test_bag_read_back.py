"""A real lockstep run's bag read back after damage (found by a review): a repair keeps the run's wall time,
a summary the orchestrator could not compute is rebuilt, and a bag that opens but whose content does not add
up (a topic's messages missing, a message that does not decode) is refused in one line, never read short."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import REPO

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _copy(lockstep, tmp_path: Path, name: str) -> Path:
    run = tmp_path / name
    shutil.copytree(lockstep["out"], run)
    return run


def _repair(run: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pen_hand", "bag", "repair", str(run), "--summary"]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300)


def _rewrite(bag: Path, keep) -> int:
    """Rewrite ``bag``'s MCAP file with only the messages ``keep(topic, log_time)`` accepts; how many left out."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    mcap = next(bag.glob("*.mcap"))
    out = mcap.with_suffix(".new")
    dropped = 0
    with mcap.open("rb") as src, out.open("wb") as dst:
        reader = make_reader(src)
        summary = reader.get_summary()
        assert summary is not None
        writer = Writer(dst, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        schemas = {k: writer.register_schema(v.name, v.encoding, v.data) for k, v in summary.schemas.items()}
        channels = {
            k: writer.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
            for k, c in summary.channels.items()
        }
        for _, channel, m in reader.iter_messages(log_time_order=False):
            if keep(channel.topic, m.log_time):
                writer.add_message(channels[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
            else:
                dropped += 1
        writer.finish()
    out.replace(mcap)
    (bag / "metadata.yaml").unlink()  # its counts no longer hold: the repair writes it again
    return dropped


def test_a_repaired_bag_gives_the_run_s_wall_time_and_figures(lockstep, tmp_path):
    """Without metadata.yaml (the recorder's wall marks) the summary's wall_s comes from each message's
    receive time, which the repair keeps; before, it wrote the log time there (wall_s: the sim-time span)."""
    run = _copy(lockstep, tmp_path, "cut")
    for name in ("summary.json", "trajectory.npz", "bag/metadata.yaml"):
        (run / name).unlink()
    done = _repair(run)
    assert done.returncode == 0, done.stderr
    s, before = json.loads((run / "summary.json").read_text()), lockstep["summary"]
    # the run's own wall time to the microsecond (before: the log-time span, (samples - 1) x 10 ms of sim time)
    assert s["wall_s"] == pytest.approx(before["wall_s"], abs=1e-6)
    assert s["q_max"] == before["q_max"] and s["samples"] == before["samples"]


def test_a_summary_the_orchestrator_could_not_compute_is_rebuilt_by_repair(lockstep, tmp_path):
    """After a failed summary the orchestrator writes one with ``summary_error`` and no figures; a repair kept
    it ("kept the existing summary.json") and the figures never came back."""
    run = _copy(lockstep, tmp_path, "failed")
    (run / "summary.json").write_text(json.dumps({"summary_error": "MemoryError: ", "failure": None}))
    done = _repair(run)
    assert done.returncode == 0, done.stderr
    s = json.loads((run / "summary.json").read_text())
    assert s["q_max"] == lockstep["summary"]["q_max"] and s["summary_error_before_repair"] == "MemoryError: "


def test_a_topic_s_messages_missing_are_a_sample_loss_not_a_short_trajectory(lockstep, tmp_path):
    """The second half of ``/sim/pen/accel`` left out: every truth after it is partial.  Read back, the
    trajectory was silently half the run (exit 0, ``run_complete`` true, q_max of half the run)."""
    from pen_hand.ros import bag

    run = _copy(lockstep, tmp_path, "half")
    half_ns = int(lockstep["summary"]["duration_sim_s"] * 0.5e9)
    assert _rewrite(run / "bag", lambda topic, t: topic != "/sim/pen/accel" or t < half_ns) > 10
    with pytest.raises(bag.SampleLoss, match="truth messages make no complete sample"):
        bag.summary_from_bag(run)
    (run / "summary.json").unlink()
    done = _repair(run)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and "no summary from it" in done.stderr, done.stderr
    assert not (run / "summary.json").exists()


def test_fewer_samples_than_the_simulator_published_are_refused(lockstep, tmp_path):
    """Every topic's last samples gone alike (the rows add up): only the simulator's final word shows it."""
    from pen_hand.ros import bag

    run = _copy(lockstep, tmp_path, "short")
    published = lockstep["summary"]["samples"]
    end_ns = int((published - 5) * 1e7)
    per_sample = set(bag.PER_SAMPLE) | {"/clock", "/hand_effort_controller/commands_stamped"}
    assert _rewrite(run / "bag", lambda topic, t: topic not in per_sample or t < end_ns) > 0
    with pytest.raises(bag.SampleLoss, match=f"the simulator published {published} samples"):
        bag.summary_from_bag(run)


def test_a_message_that_does_not_decode_is_named_in_one_line(lockstep, tmp_path):
    """A damaged string length in one ``/sim/joint_states``: a rosbags traceback before, and the advice to
    repair a bag a repair copies as it is."""
    from mcap.reader import make_reader

    run = _copy(lockstep, tmp_path, "damaged")
    mcap = next((run / "bag").glob("*.mcap"))
    with mcap.open("rb") as fh:
        _, _, first = next(make_reader(fh).iter_messages(topics=["/sim/joint_states"]))
    data = bytearray(mcap.read_bytes())
    at = data.index(first.data)
    assert data.find(first.data, at + 1) < 0  # the bag is uncompressed: its bytes are there once
    # CDR: 4 bytes of encapsulation, the header's stamp (8), then its frame_id's length (u32)
    data[at + 12 : at + 16] = (0x7FFFFFFF).to_bytes(4, "little")
    mcap.write_bytes(bytes(data))
    for name in ("summary.json", "trajectory.npz"):
        (run / name).unlink()
    done = _repair(run)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert "does not decode" in done.stderr and "/sim/joint_states" in done.stderr, done.stderr
    cmd = [sys.executable, "-m", "pen_hand", "animate", str(run), "--out", str(tmp_path / "x.gif")]
    shown = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300)
    assert shown.returncode == 2 and "does not decode" in shown.stderr, shown.stderr
    assert "bag repair" not in shown.stderr, shown.stderr
