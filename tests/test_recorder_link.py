"""The orchestrator's side of the recorder process: its status pipe, its report, the run's outcome and drops.

No ROS: the pipe is written here as the recorder writes it (one JSON line per state).
"""

from __future__ import annotations

import json
import os
import time

from pen_common.ros import graph
from pen_hand.ros.recorder_link import (
    REPORT_NAME,
    STOPPED_SUFFIX,
    RecorderLink,
    fewer_than_samples,
    sim_outcome_path,
    sim_stopped_report,
)

SIM_TOPICS = [t.name for t in graph.TOPICS if t.per_sample and t.publisher == graph.SIM]
PER_SAMPLE = [t.name for t in graph.TOPICS if t.per_sample]


def _state(**kw) -> dict:
    return {"mono": time.monotonic(), "wall_ns": time.time_ns(), "counts": {}, "closed": False, **kw}


def _send(link: RecorderLink, text: bytes) -> None:
    os.write(link.write_fd, text)


def test_lockstep_judges_every_per_sample_topic_real_time_the_simulator_s_only():
    counts = {name: 10 for name in PER_SAMPLE} | {graph.CLOCK_TOPIC: 7, "/joint_states": 8}
    assert fewer_than_samples(counts, 10, lockstep=True) == {graph.CLOCK_TOPIC: 3, "/joint_states": 2}
    assert fewer_than_samples(counts, 10, lockstep=False) == {graph.CLOCK_TOPIC: 3}  # a stage may skip
    assert fewer_than_samples(counts, 10, lockstep=True, unpinned=[graph.SENSORS]) == {graph.CLOCK_TOPIC: 3}
    assert fewer_than_samples(counts, None, lockstep=True) == {}


def test_the_latest_whole_status_line_is_kept_and_a_broken_one_skipped(tmp_path):
    link = RecorderLink(tmp_path)
    try:
        assert link.unmatched() == ["the recorder (pen_hand) has not started"] and not link.started
        _send(link, (json.dumps(_state(counts={graph.CLOCK_TOPIC: 1}, started=True)) + "\n").encode())
        _send(link, b'{"counts": {"/clock": 99\n')  # written in part (a full pipe): skipped
        assert link.poll(1.0)
        assert link.started and link.counts[graph.CLOCK_TOPIC] == 1
        _send(link, (json.dumps(_state(counts={graph.CLOCK_TOPIC: 5})) + "\n").encode()[:20])  # not yet whole
        assert not link.poll(0.2) and link.counts[graph.CLOCK_TOPIC] == 1
        _send(link, (json.dumps(_state(counts={graph.CLOCK_TOPIC: 5})) + "\n").encode()[20:])
        assert link.poll(1.0) and link.counts[graph.CLOCK_TOPIC] == 5
        link.spawned()  # the write end closed: the end of file closes the read end too
        link.poll(1.0)
        assert link.read_fd == -1
    finally:
        link.close()


def test_silence_is_measured_on_the_recorder_s_own_clock(tmp_path):
    link = RecorderLink(tmp_path)
    try:
        said = time.time_ns() - 60 * 10**9  # said a minute ago (then stopped): it had just received
        _send(link, (json.dumps(_state(wall_ns=said, last_ns=said - 10**9)) + "\n").encode())
        link.poll(1.0)
        assert abs(link.silent_for() - 1.0) < 1e-6
    finally:
        link.close()


def test_the_outcome_is_pen_sim_s_own_report_when_the_recorder_missed_its_final_word(tmp_path):
    link = RecorderLink(tmp_path)
    try:
        counts = {name: 100 for name in PER_SAMPLE} | {name: 60 for name in SIM_TOPICS}
        _send(link, (json.dumps(_state(counts=counts)) + "\n").encode())
        link.poll(1.0)
        assert link.run_status is None and link.dropped() == {} and link.missing() == {}
        path = sim_outcome_path(tmp_path)
        path.parent.mkdir()
        path.write_text(json.dumps({"samples": 100, "pen_lost": False, "clock_mode": "realtime"}))
        assert link.run_status == {"samples": 100, "pen_lost": False, "clock_mode": "realtime"}
        assert link.recorded_outcome is None
        assert link.dropped() == {name: 40 for name in SIM_TOPICS} and link.missing() == {}
        # in lockstep the same counts are a bag that misses messages (the run fails)
        path.write_text(json.dumps({"samples": 100, "clock_mode": "lockstep"}))
        link._sim_outcome = None
        assert link.missing() == {name: 40 for name in SIM_TOPICS} and link.dropped() == {}
    finally:
        link.close()


def test_a_stopped_simulator_s_report_gives_counts_but_does_not_end_the_run(tmp_path):
    link = RecorderLink(tmp_path)
    try:
        assert sim_stopped_report(tmp_path) is None  # none written: a run that ended by itself, or killed
        path = sim_outcome_path(tmp_path, STOPPED_SUFFIX)
        path.parent.mkdir()
        path.write_text(json.dumps({"samples": 42, "commands_foreign": 3, "clock_mode": "lockstep"}))
        assert sim_stopped_report(tmp_path) is None  # not a stopped node's report: no "stopped"
        path.write_text(json.dumps({"samples": 42, "commands_foreign": 3, "stopped": "asked to stop"}))
        assert sim_stopped_report(tmp_path)["commands_foreign"] == 3
        # the run is not over for that: no outcome, no run status, no judgement of a complete bag
        assert link.outcome() is None and link.run_status is None and link.missing() == {}
        from pen_sim_node.ros import sim_node

        assert sim_node.STOPPED_SUFFIX == STOPPED_SUFFIX  # where pen_sim writes it
    finally:
        link.close()


def test_the_end_of_recording_report_stands_in_for_a_lost_last_line(tmp_path):
    link = RecorderLink(tmp_path)
    try:
        _send(link, (json.dumps(_state(counts={graph.CLOCK_TOPIC: 3})) + "\n").encode())
        link.poll(1.0)
        (tmp_path / REPORT_NAME).write_text(json.dumps(_state(counts={graph.CLOCK_TOPIC: 9}, closed=True)))
        link.read_report()
        assert link.closed and link.counts[graph.CLOCK_TOPIC] == 9
    finally:
        link.close()


def test_the_bag_holds_each_message_s_receive_time_as_its_publish_time(tmp_path):
    from rosbags.typesys import Stores, get_typestore

    from pen_hand.ros import bag
    from pen_hand.ros.bag_writer import BagWriter

    ts = get_typestore(Stores.ROS2_JAZZY)
    clock = ts.types["rosgraph_msgs/msg/Clock"]
    time_t = ts.types["builtin_interfaces/msg/Time"]
    writer = BagWriter(tmp_path / "bag", version=9)
    writer.open()
    conn = writer.add_connection(graph.CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", typestore=ts)
    for i in range(3):
        raw = ts.serialize_cdr(clock(clock=time_t(sec=i, nanosec=0)), "rosgraph_msgs/msg/Clock")
        writer.write_received(conn, i * 10**9, 1_700_000_000_000_000_000 + i, bytes(raw))
    writer.close()
    got = list(bag.read_sourced_messages(tmp_path / "bag", receive_times=True))
    assert [(t, recv) for _, t, _, _, recv in got] == [(i * 10**9, 1_700_000_000_000_000_000 + i) for i in range(3)]
    assert [m.clock.sec for _, _, m, _, _ in got] == [0, 1, 2]
    assert [m for _, _, m, _ in bag.read_sourced_messages(tmp_path / "bag", decode=frozenset())][0][:1] == b"\x00"


def test_every_topic_s_drops_are_counted_by_the_publishers_sequence_numbers(tmp_path):
    """Real time: what a late recorder lost of any topic (not only pen_sim's) is counted, by the sequence
    numbers of the run's publishers as the recorder followed them; pen_sim's topics at least by its samples."""
    link = RecorderLink(tmp_path)
    try:
        counts = {name: 100 for name in PER_SAMPLE} | {name: 60 for name in SIM_TOPICS}
        in_sequence = {"/pen/pose_estimate": 7, "/rosout": 2, graph.CLOCK_TOPIC: 30}
        _send(link, (json.dumps(_state(counts=counts, dropped_in_sequence=in_sequence)) + "\n").encode())
        link.poll(1.0)
        path = sim_outcome_path(tmp_path)
        path.parent.mkdir()
        path.write_text(json.dumps({"samples": 100, "pen_lost": False, "clock_mode": "realtime"}))
        dropped = link.dropped()
        assert dropped["/pen/pose_estimate"] == 7 and dropped["/rosout"] == 2
        # the sample count's figure includes the gaps and the samples lost at the end: the larger one stands
        assert {t: dropped[t] for t in SIM_TOPICS} == {t: 40 for t in SIM_TOPICS}
    finally:
        link.close()


def test_sequence_gaps_count_what_was_published_between_two_taken_and_never_taken():
    from pen_common.ros.identified import _note_sequence, sequence_gaps

    seq: dict[str, list[int]] = {}
    for n in [*range(1, 11), *range(16, 21), 12]:  # 11, 13, 14, 15 never taken; 12 out of order
        _note_sequence(seq, "a" * 32, n)
    for n in range(5, 9):  # a publisher first heard at 5: what came before it is not a gap
        _note_sequence(seq, "b" * 32, n)
    assert sequence_gaps(seq) == 4
    assert sequence_gaps(seq, {"b" * 32}) == 0
    _note_sequence(seq, "c" * 32, (1 << 64) - 1)  # an rmw that does not number its samples: not followed
    assert "c" * 32 not in seq
