"""A bag's messages are read in mcap's own log-time order (pen_hand.ros.bag._in_log_time_order): by log
time, ties by chunk and place, across chunks whose times overlap, as ``iter_messages(log_time_order=True)``
reads them; a file without a chunk index as mcap reads it."""

from __future__ import annotations

import random

import pytest
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from pen_hand.ros.bag import _in_log_time_order


def _write(path, n: int, seed: int, index: IndexType = IndexType.ALL) -> None:
    """``n`` messages on three channels, log times shuffled within a window wider than a chunk and with
    many ties, in chunks of a few messages (so chunk time ranges overlap)."""
    rng = random.Random(seed)
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=256, index_types=index)
        w.start()
        schema = w.register_schema("s", "raw", b"")
        channels = [w.register_channel(f"/t{i}", "raw", schema) for i in range(3)]
        for k in range(n):
            t = max(0, k // 2 + rng.randint(-20, 20))  # ties: two per instant, and neighbours' shuffled
            w.add_message(rng.choice(channels), log_time=t, data=k.to_bytes(4, "little"), publish_time=k)
        w.finish()


@pytest.mark.parametrize("index", [IndexType.ALL, IndexType.NONE], ids=["indexed", "no chunk index"])
def test_the_order_is_mcap_s_log_time_order(tmp_path, index):
    path = tmp_path / "b.mcap"
    _write(path, 600, seed=3, index=index)
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
        chunks = 0 if summary is None else len(summary.chunk_indexes)
        # many chunks, overlapping in time; without their index the file is left to mcap's own reading
        assert chunks > 10 if index == IndexType.ALL else chunks == 0
        expected = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fh).iter_messages(log_time_order=True)]
    got = [(c.topic, m.log_time, m.data) for _, c, m in _in_log_time_order(path)]
    assert got == expected
    times = [t for _, t, _ in got]
    file_order = [int.from_bytes(d, "little") for _, _, d in got]
    if index == IndexType.ALL:
        assert times == sorted(times) and len(set(times)) < len(times)  # sorted, ties present
        assert file_order != sorted(file_order)  # the file's order was not the log-time order
