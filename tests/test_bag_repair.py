"""The recorder's bag writer and ``pen-hand bag repair`` without a graph (issue 11, item 4): a file
cut anywhere is repaired up to its last complete chunk, a failed write leaves no half record, and
bad input gets one line.  The graph-level proofs are in tests/integration/test_graph_bag_crash.py."""

from __future__ import annotations

import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pen_hand.ros.bag_repair import BagRepairError, bag_opens, repair_bag


def _clock(ts, sec: int) -> bytes:
    msg = ts.types["rosgraph_msgs/msg/Clock"](clock=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=0))
    return ts.serialize_cdr(msg, "rosgraph_msgs/msg/Clock")


#: the receive time the synthetic bags give message i [ns]: the recorder's wall clock, apart from the log time
RECEIVED_NS = 1_700_000_000_000_000_000


def _write(folder: Path, n: int, flush_every: int, snapshot_at: int | None = None) -> Path | None:
    """A bag of ``n`` /clock messages flushed every ``flush_every``, each with its receive time (RECEIVED_NS +
    3 ms per message, as the recorder writes it); a copy of the run folder as it was on disk after message
    ``snapshot_at`` (a crash there) is returned."""
    from rosbags.typesys import Stores, get_typestore

    from pen_hand.ros.bag_writer import BagWriter

    ts = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(folder / "bag", version=9)
    writer.open()
    conn = writer.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=ts)
    snapshot = None
    for i in range(n):
        writer.write_received(conn, i * 10_000_000, RECEIVED_NS + i * 3_000_000, _clock(ts, i))
        if i % flush_every == flush_every - 1:
            writer.flush()
        if i == snapshot_at:
            snapshot = folder.with_name(folder.name + "-crashed")
            shutil.copytree(folder, snapshot)
    writer.close()
    return snapshot


def _secs(bag: Path) -> list[int]:
    from pen_hand.ros.bag import read_messages

    return [m.clock.sec for _, _, m in read_messages(bag)]


def test_a_crash_keeps_every_flushed_chunk_and_repair_restores_them(tmp_path):
    crashed = _write(tmp_path / "run", n=3000, flush_every=1000, snapshot_at=2500)
    assert crashed is not None
    assert sorted(p.name for p in (crashed / "bag").iterdir()) == ["bag.mcap"]  # no metadata.yaml, no index
    assert bag_opens(crashed / "bag") is None
    report = repair_bag(crashed)
    assert report.status == "repaired" and report.messages == 2000 and report.chunks == 2
    assert _secs(crashed / "bag") == list(range(2000))  # every flushed message, in order
    assert (crashed / "bag.unrepaired" / "bag.mcap").exists()
    assert repair_bag(crashed).status == "intact"  # a second repair changes nothing
    assert bag_opens(tmp_path / "run" / "bag") == 3000  # the bag closed normally opens as ever


def test_a_file_cut_inside_a_chunk_is_repaired_up_to_the_chunk_before(tmp_path):
    _write(tmp_path / "run", n=3000, flush_every=1000)
    bag = tmp_path / "run" / "bag"
    (bag / "metadata.yaml").unlink()
    mcap = bag / "bag.mcap"
    with mcap.open("r+b") as fh:
        fh.truncate(mcap.stat().st_size * 2 // 3 - 1000)  # inside the third chunk
    report = repair_bag(tmp_path / "run")
    assert report.messages == 2000 and report.dropped_bytes > 0 and "cut short" in report.stopped_at
    assert _secs(bag) == list(range(2000))
    from mcap.reader import make_reader

    with mcap.open("rb") as fh:
        assert make_reader(fh).get_summary().statistics.message_count == 2000


def test_a_repair_keeps_each_message_s_receive_time(tmp_path):
    """The MCAP publish time holds the recorder's wall-clock receive time: the summary's wall_s and its
    receive-time figures come from it.  The repair wrote the log time there (a wall_s of the sim-time span)."""
    from mcap.reader import make_reader

    crashed = _write(tmp_path / "run", n=3000, flush_every=1000, snapshot_at=2500)
    assert crashed is not None
    repair_bag(crashed)
    with (crashed / "bag" / "bag.mcap").open("rb") as fh:
        times = [(m.log_time, m.publish_time) for _, _, m in make_reader(fh).iter_messages(log_time_order=False)]
    assert times == [(i * 10_000_000, RECEIVED_NS + i * 3_000_000) for i in range(2000)]


def _record_offsets(mcap: Path) -> list[tuple[str, int]]:
    """(record type, offset where it starts) of each record of an MCAP file, in file order."""
    from mcap.stream_reader import StreamReader

    out = []
    with mcap.open("rb") as fh:
        start = fh.tell()
        for record in StreamReader(fh, skip_magic=False, emit_chunks=True).records:
            out.append((type(record).__name__, start))
            start = fh.tell()
    return out


def test_a_file_cut_inside_a_chunk_s_message_index_is_repaired_up_to_that_chunk(tmp_path):
    """A cut inside the message indexes after a chunk (or just before DataEnd) made the stream reader raise
    ``struct.error``, which the repair did not catch: a traceback (found by a review, 8 of 62 cut points)."""
    _write(tmp_path / "run", n=3000, flush_every=1000)
    bag = tmp_path / "run" / "bag"
    (bag / "metadata.yaml").unlink()
    mcap = bag / "bag.mcap"
    records = _record_offsets(mcap)
    second = [i for i, (kind, _) in enumerate(records) if kind == "Chunk"][1]
    index = next(at for kind, at in records[second:] if kind == "MessageIndex")
    with mcap.open("r+b") as fh:
        fh.truncate(index + 3)  # inside the second chunk's first message index
    report = repair_bag(tmp_path / "run")
    assert report.messages == 2000 and "cut short" in report.stopped_at, report
    assert _secs(bag) == list(range(2000))


FILL = """
import sys
from pathlib import Path
from rosbags.typesys import Stores, get_typestore
from pen_hand.ros.bag_writer import BagWriter
ts = get_typestore(Stores.ROS2_JAZZY)
clock = ts.types["rosgraph_msgs/msg/Clock"]; time = ts.types["builtin_interfaces/msg/Time"]
w = BagWriter(Path(sys.argv[1]), version=9); w.open()
c = w.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=ts)
payload = ts.serialize_cdr(clock(clock=time(sec=1, nanosec=0)), "rosgraph_msgs/msg/Clock")
for i in range(100000):
    w.write(c, i, payload)
    if i % 500 == 499:
        try:
            w.flush()
        except OSError as exc:
            print("closed" if w.close_after_failure() else "open", exc.errno)
            break
"""


def test_a_failed_write_leaves_no_half_record_and_closes_the_bag_if_it_fits(tmp_path):
    """A file-size limit (RLIMIT_FSIZE in a child: EFBIG, as ENOSPC would) stops the writer: the
    file is cut back to its last complete chunk and closed with its index."""
    limit = 200_000

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / "bag"
    done = subprocess.run(
        [sys.executable, "-c", FILL, str(bag)], capture_output=True, text=True, preexec_fn=limited, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["closed", "27"], done.stdout  # EFBIG, then closed with its index
    n = bag_opens(bag)
    assert n is not None and n % 500 == 0 and n > 0
    assert (bag / "bag.mcap").stat().st_size <= limit


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda p: p / "absent", "does not exist"),
        (lambda p: (p / "file").write_text("x") and p / "file", "is not a folder"),
        (lambda p: (p / "empty").mkdir() or p / "empty", "no MCAP bag"),
        (
            lambda p: (
                (p / "junk" / "bag").mkdir(parents=True)
                or (p / "junk/bag/bag.mcap").write_bytes(b"x" * 99)
                and p / "junk"
            ),
            "nothing to recover",
        ),
        (lambda p: (p / "dir" / "bag" / "bag.mcap").mkdir(parents=True) or p / "dir", "is not a file"),
    ],
)
def test_bad_input_gets_one_line_and_exit_2(tmp_path, make, needle):
    folder = make(tmp_path)
    with pytest.raises(BagRepairError, match=needle):
        repair_bag(folder)
    done = subprocess.run(
        [sys.executable, "-m", "pen_hand", "bag", "repair", str(folder)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("pen-hand: error: "), done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("mode, pairing", [("realtime", "stamp"), ("lockstep", "order"), (None, "order")])
def test_a_bag_cut_before_the_final_word_is_paced_as_its_grasp_status_says(mode, pairing):
    """A real-time run's bag repaired after a SIGKILL has no end-of-run status; rebuilt as lockstep (by order)
    its skipped samples were a SampleLoss or shifted pairs.  The grasp status, sent all along, carries the
    clock mode; a bag without it (cut before its first, or of an older version) is lockstep as before."""
    from types import SimpleNamespace as Msg

    from pen_common.core.params import load_config
    from pen_common.ros import graph
    from pen_hand.ros import bag

    values = [Msg(key="grasp", value="held"), Msg(key="commands_held", value="0")]
    if mode is not None:
        values.append(Msg(key="clock_mode", value=repr(mode)))
    status = Msg(status=[Msg(name=graph.GRASP_STATUS, values=values)])
    traj, _, _ = bag.trajectory_from_messages([(graph.DIAGNOSTICS_TOPIC, 50_000_000, status)], load_config())
    assert traj.meta["pairing"] == pairing


GOOD_END = {"samples": "0", "t_end": "0.0", "pen_lost": "False", "t_lost": "None", "lost_reason": "None"}


@pytest.mark.parametrize(
    "edit",
    [{}, {"t_end": "'abc'"}, {"t_end": "1e300"}, {"pen_lost": "'no'"}, {"samples": "-1"}, {"t_lost": "nan"}],
)
def test_a_final_word_that_does_not_hold_is_refused_as_none(edit):
    """The simulator's end-of-run values in a bag are untrusted bytes: ``t_end='abc'`` raised a bare
    conversion error, ``pen_lost='no'`` read as lost, ``t_end=1e300`` became the run's duration (a review)."""
    from types import SimpleNamespace as Msg

    from pen_common.core.params import load_config
    from pen_common.ros import graph
    from pen_hand.ros import bag

    values = [Msg(key=k, value=v) for k, v in {**GOOD_END, **edit}.items()]
    status = Msg(status=[Msg(name=graph.RUN_STATUS, values=values)])
    _, _, extras = bag.trajectory_from_messages([(graph.DIAGNOSTICS_TOPIC, 0, status)], load_config())
    if edit:
        assert "samples" not in extras["outcome"] and extras["refused"] == {graph.DIAGNOSTICS_TOPIC: 1}
    else:
        assert extras["outcome"]["samples"] == 0 and extras["refused"] == {}


def test_a_stray_copy_beside_a_bag_s_file_is_no_part_of_it(tmp_path):
    """A bag is the files its metadata.yaml lists: a ``.mcap`` copied beside them was read and joined on, and
    the doubled samples were called a message lost (a review); without metadata.yaml the folder's files count."""
    from pen_hand.ros.bag import read_sourced_messages

    _write(tmp_path / "run", n=300, flush_every=100)
    bag = tmp_path / "run" / "bag"
    shutil.copy(bag / "bag.mcap", bag / "bag_copy.mcap")
    assert len(list(read_sourced_messages(bag))) == 300
    (bag / "metadata.yaml").unlink()
    assert len(list(read_sourced_messages(bag))) == 600


def test_a_listed_file_outside_the_bag_folder_is_none_of_the_bag_s(tmp_path):
    """metadata.yaml is read from the bag: a listed name that is a path (``../other.mcap``) is not followed."""
    import yaml

    from pen_hand.ros.bag import bag_files

    _write(tmp_path / "run", n=10, flush_every=5)
    bag = tmp_path / "run" / "bag"
    (tmp_path / "other.mcap").write_bytes((bag / "bag.mcap").read_bytes())
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"] = ["../../other.mcap"]
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert bag_files(bag) == [bag / "bag.mcap"]
