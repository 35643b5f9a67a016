"""Matching one sample's messages across topics by stamp (:class:`pen_common.ros.sync.StampSync`).

A delayed channel re-delivers its newest sample when nothing newer has come, so two samples in a
row may stand for one stamp.  A node sees each sample's messages before the next sample exists
(lockstep); a bag's log order may not: a busy recorder logged a topic's re-delivery before another
topic's first delivery, and the rebuild made one sample of two (99 samples of 100, make test's
parallel phase, the jittered graph test).  ``repeats`` fills a stamp's rows in order.
"""

from __future__ import annotations

import pytest

from pen_common.ros.sync import KEEP_PENDING, StampSync

S, T = 10_000_000, 20_000_000  # two stamps [ns], one sensor period apart


def test_a_re_delivery_logged_before_another_topic_s_first_is_a_row_of_its_own():
    sync = StampSync(2, repeats=True)
    rows = [sync.add(slot, t, msg) for slot, t, msg in [(0, S, "a1"), (0, S, "a2"), (1, S, "b1"), (1, S, "b2")]]
    assert rows == [None, None, ["a1", "b1"], ["a2", "b2"]]
    assert sync.dropped == 0 and not sync.pending and not sync.later


def test_without_repeats_the_second_message_replaces_the_first_as_a_node_s_sync_does():
    sync = StampSync(2)
    rows = [sync.add(slot, t, msg) for slot, t, msg in [(0, S, "a1"), (0, S, "a2"), (1, S, "b1"), (1, S, "b2")]]
    assert rows == [None, None, ["a2", "b1"], None]  # the control: one row where the bag holds two samples


def test_in_order_messages_give_the_same_rows_with_or_without_repeats():
    stream = [(0, S, "a1"), (1, S, "b1"), (0, S, "a2"), (1, S, "b2"), (0, T, "a3"), (1, T, "b3")]
    for repeats in (False, True):
        sync = StampSync(2, repeats=repeats)
        assert [r for r in (sync.add(*m) for m in stream) if r] == [["a1", "b1"], ["a2", "b2"], ["a3", "b3"]]


def test_a_later_stamp_s_row_drops_every_pending_row_of_an_older_stamp_counted():
    sync = StampSync(2, repeats=True)
    for slot, t, msg in [(0, S, "a1"), (0, S, "a2"), (0, T, "a3")]:
        assert sync.add(slot, t, msg) is None
    assert sync.add(1, T, "b3") == ["a3", "b3"]
    # the two partial rows of stamp S are dropped, each counted and named
    assert sync.dropped == 2 and list(sync.dropped_stamps) == [S, S]
    assert not sync.pending and not sync.later
    assert sync.add(1, S, "late") is None and sync.dropped == 3  # older than a completed stamp


def test_drained_names_each_superseded_stamp_once_as_a_node_notes_it():
    """A stage behind (real time, after a stall) completes a newer sample first, or holds more partial ones
    than it keeps: the older partial one is dropped, and ``drained`` hands its stamp to the node's timing log
    (``node_shell.subscribe_synced``), once per message or row dropped."""
    sync = StampSync(2)
    assert [sync.add(*m) for m in [(0, S, "a1"), (0, T, "a2"), (1, T, "b2")]] == [None, None, ["a2", "b2"]]
    assert sync.drained() == [S] and sync.drained() == []
    assert sync.add(1, S, "b1") is None  # the superseded stamp's late half: dropped, named again
    assert sync.drained() == [S] and sync.dropped == 2
    keep = StampSync(2, keep=2)  # more partial stamps pending than kept: the oldest goes
    for t in (S, T, 3 * S):
        keep.add(0, t, "a")
    assert keep.drained() == [S] and sorted(keep.pending) == [T, 3 * S]


@pytest.mark.parametrize("lag", [1, 8, 12, KEEP_PENDING - 1])
def test_an_input_that_lags_the_others_still_completes_every_row(lag):
    # real time: the perception of each sample (two topics, slots 0 and 1) arrives at once, its estimate
    # (slot 2) ``lag`` samples later; every row completes, in order (with 8 kept, none did from a lag of 8)
    sync = StampSync(3)
    done = []
    n = 3 * KEEP_PENDING
    for k in range(n + lag):
        if k < n:
            for slot in (0, 1):
                assert sync.add(slot, k * S, k) is None
        if k >= lag:
            row = sync.add(2, (k - lag) * S, k - lag)
            assert row is not None, (k, lag)
            done.append(row[2])
    assert done == list(range(n)) and sync.dropped == 0


def test_an_input_that_lags_by_more_than_it_keeps_completes_no_row():
    # the limit: the oldest pending stamp, the next to complete, is pushed out by each new one
    keep, lag = 4, 5
    sync = StampSync(2, keep=keep)
    rows = []
    for k in range(40):
        rows.append(sync.add(0, k * S, k))
        if k >= lag:
            rows.append(sync.add(1, (k - lag) * S, k - lag))
    assert all(r is None for r in rows) and sync.dropped > 0
