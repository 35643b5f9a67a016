"""Whose messages count (pen_common.core.sources.Senders), how the bag says who sent each message
(pen_hand.ros.bag_writer channel metadata, read back by pen_hand.ros.bag.read_sourced_messages), and
the bag reader's refusal to drop a sample the bag holds (pen_hand.ros.bag.SampleLoss).

The real graph is exercised in tests/integration/test_graph_impostors.py and test_graph_inputs.py."""

from __future__ import annotations

import pytest

from pen_common.core.sources import MAX_SENDERS, OTHER_SENDERS, Publisher, Senders, sender_slot

OURS = {"/pen_sim", "/pen_sensors", "/pen_estimator", "/pen_controller", "/pen_hand"}


def _gid(participant: int, entity: int = 1) -> str:
    return bytes([participant] * 12 + [0, 0, 0, entity]).hex()


def test_the_expected_node_is_pinned_by_name_and_everyone_else_is_a_stranger():
    s = Senders(OURS)
    expected = {"/pen_sensors"}
    assert s.accepts(_gid(2), expected) is None  # nothing named yet: unknown
    s.update([Publisher("/pen_sensors", _gid(2))])
    assert s.identified(expected)
    assert s.accepts(_gid(2), expected) is True
    assert s.accepts(_gid(2, entity=7), expected) is True  # another endpoint of the same participant
    assert s.accepts(_gid(9), expected) is False  # an unknown participant, once the expected one is known
    s.update([Publisher("/pen_sim", _gid(1))])
    assert s.accepts(_gid(1), expected) is False  # one of the run's nodes, but not this topic's publisher


def test_a_named_stranger_is_refused_before_the_expected_node_is_known():
    s = Senders(OURS)
    s.update([Publisher("/stranger", _gid(9))])
    assert s.accepts(_gid(9), {"/pen_estimator"}) is False
    assert s.accepts(_gid(8), {"/pen_estimator"}) is None  # unnamed: held until the graph tells


def test_two_participants_with_a_run_s_name_pin_neither_and_a_later_one_is_a_second_node():
    s = Senders(OURS)
    s.update([Publisher("/pen_estimator", _gid(3)), Publisher("/pen_estimator", _gid(4))])
    assert not s.identified({"/pen_estimator"})
    assert "2 participants host a node named /pen_estimator" in s.not_identified({"/pen_estimator"})[0]
    s2 = Senders(OURS)
    s2.update([Publisher("/pen_estimator", _gid(3))])
    s2.update([Publisher("/pen_estimator", _gid(4))])  # an impostor after the pin
    assert s2.accepts(_gid(4), {"/pen_estimator"}) is False
    assert ("/pen_estimator", _gid(4)[:24]) in s2.second


def test_strangers_are_counted_per_topic_and_sender_within_a_bound():
    s = Senders(OURS)
    for p in range(MAX_SENDERS + 5):
        s.count_foreign("/joint_states", _gid(100 + p))
    s.count_foreign("/joint_states", _gid(100))
    counts = s.foreign_counts()["/joint_states"]
    assert len(counts) == MAX_SENDERS + 1 and counts[OTHER_SENDERS] == 5
    assert counts[f"[not named by the graph] (participant {_gid(100)[:24]})"] == 2


def test_the_bag_says_who_sent_each_message(tmp_path):
    """A topic's expected and stranger channels in one bag: rosbags reads every message of the topic,
    the sourced reader tells them apart by the channel metadata."""
    from rosbags.typesys import Stores, get_typestore

    from pen_hand.ros.bag import EXPECTED, STRANGER, read_messages, read_sourced_messages, sender_metadata
    from pen_hand.ros.bag_writer import BagWriter

    store = get_typestore(Stores.ROS2_JAZZY)
    Clock, Time = store.types["rosgraph_msgs/msg/Clock"], store.types["builtin_interfaces/msg/Time"]
    writer = BagWriter(tmp_path / "bag")
    writer.open()
    ours = writer.add_connection(
        "/clock", "rosgraph_msgs/msg/Clock", typestore=store, channel_metadata=sender_metadata(EXPECTED, "/pen_sim")
    )
    theirs = writer.add_connection(
        "/clock", "rosgraph_msgs/msg/Clock", typestore=store, channel_metadata=sender_metadata(STRANGER, "/x (p)")
    )
    for k in range(3):
        writer.write(ours, k, store.serialize_cdr(Clock(clock=Time(sec=k, nanosec=0)), "rosgraph_msgs/msg/Clock"))
        writer.write(theirs, k, store.serialize_cdr(Clock(clock=Time(sec=99, nanosec=0)), "rosgraph_msgs/msg/Clock"))
    writer.close()
    sourced = list(read_sourced_messages(tmp_path / "bag"))
    assert [(m.clock.sec, who) for _, _, m, who in sourced] == [(0, None), (99, "/x (p)")] * 1 + [
        (1, None),
        (99, "/x (p)"),
        (2, None),
        (99, "/x (p)"),
    ]
    assert len(list(read_messages(tmp_path / "bag"))) == 6  # rosbags (and ros2 bag) still read the topic whole


def test_a_lockstep_trajectory_never_drops_a_sample_silently():
    from pen_common.core.params import load_config
    from pen_common.ros.sync import StampSync
    from pen_hand.ros.bag import SampleLoss, _check_lockstep_complete, _samples_named

    cfg = load_config()
    assert _samples_named([4_340_000_000, 4_350_000_000, 7_000_000_000], 10_000_000) == (
        "3 sample(s): 434-435 (t = 4.340-4.350 s), 700 (t = 7.000 s)"
    )
    sync = StampSync(2, keep=2**62, remember=2**62)
    sync.add(0, 0, "a")
    sync.add(1, 0, "b")
    sync.add(0, 10_000_000, "a")  # sample 1 lacks its second message ...
    sync.add(0, 20_000_000, "a")
    sync.add(1, 20_000_000, "b")  # ... and sample 2 completes: sample 1 is dropped
    sync.add(0, 7, "a")  # a stray stamp off the grid of periods: no sample
    sync.add(0, 30_000_000, "a")
    sync.add(1, 30_000_000, "b")
    with pytest.raises(SampleLoss, match=r"1 sample\(s\): 1 \(t = 0.010 s\)"):
        _check_lockstep_complete([sync, StampSync(1), StampSync(1)], [], [], [], cfg)
    clean = StampSync(2, keep=2**62, remember=2**62)
    truths = [type("T", (), {"t_ns": k * 10_000_000})() for k in range(5)]
    syncs = [clean, StampSync(1), StampSync(1)]
    _check_lockstep_complete(syncs, truths, truths[:4], truths[:4], cfg)  # one sample in flight: a cut run
    with pytest.raises(SampleLoss, match="no perception or estimate"):
        _check_lockstep_complete(syncs, truths, truths[:2], truths[:2], cfg)


def test_a_lost_second_delivery_of_a_re_delivered_stamp_is_a_loss_not_a_cut_run():
    """A delayed channel re-delivers stamp S as the next sample: S completed once does not excuse a second S
    sample that lost a message (it would pass as a cut run's last sample and shift every later pair)."""
    from pen_common.core.params import load_config
    from pen_common.ros.sync import StampSync
    from pen_hand.ros.bag import SampleLoss, _check_lockstep_complete

    S, T, U = 10_000_000, 20_000_000, 30_000_000
    # the perceptions of samples 0-3 stand for 0, S, S (re-delivered), T; sample 2's second message is lost
    sensed = StampSync(2, keep=2**62, remember=2**62, repeats=True)
    stream = [(0, 0, "a0"), (1, 0, "b0"), (0, S, "a1"), (1, S, "b1"), (0, S, "a2"), (0, T, "a3"), (1, T, "b3")]
    rows = [r for r in (sensed.add(*m) for m in stream) if r]
    assert rows == [["a0", "b0"], ["a1", "b1"], ["a3", "b3"]]  # the second S sample never completed

    def stamped(*stamps):
        return [type("M", (), {"t_ns": t})() for t in stamps]

    truths, estimated = stamped(0, S, T, U), stamped(0, S, T, U)
    with pytest.raises(SampleLoss, match=r"1 sample\(s\): 1 \(t = 0.010 s\)"):
        _check_lockstep_complete(
            [StampSync(1), sensed, StampSync(1)], truths, stamped(0, S, T), estimated, load_config()
        )


def test_senders_are_told_apart_up_to_the_limit_then_counted_together():
    known: dict[str, int] = {}
    for i in range(MAX_SENDERS + 3):
        known[sender_slot(f"p{i}", known)] = 1
    assert len(known) == MAX_SENDERS + 1 and OTHER_SENDERS in known
    assert sender_slot("p0", known) == "p0"  # one told apart stays so
    assert sender_slot("new", known) == OTHER_SENDERS
