"""A bag's messages are read in mcap's own log-time order (pen_hand.ros.bag._in_log_time_order): by log
time, ties in file order, across chunks whose times overlap, as ``iter_messages(log_time_order=True)``."""

from __future__ import annotations

import random

from mcap.reader import make_reader
from mcap.writer import Writer

from pen_hand.ros.bag import _in_log_time_order


def _write(path, n: int, seed: int) -> None:
    """``n`` messages on three channels, log times shuffled within a window wider than a chunk and with
    many ties, in chunks of a few messages (so chunk time ranges overlap)."""
    rng = random.Random(seed)
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=256)
        w.start()
        schema = w.register_schema("s", "raw", b"")
        channels = [w.register_channel(f"/t{i}", "raw", schema) for i in range(3)]
        for k in range(n):
            t = max(0, k // 2 + rng.randint(-20, 20))  # ties: two per instant, and neighbours' shuffled
            w.add_message(rng.choice(channels), log_time=t, data=k.to_bytes(4, "little"), publish_time=k)
        w.finish()


def test_the_order_is_mcap_s_log_time_order(tmp_path):
    path = tmp_path / "b.mcap"
    _write(path, 600, seed=3)
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
        assert summary is not None and len(summary.chunk_indexes) > 10  # many chunks, overlapping in time
        expected = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fh).iter_messages(log_time_order=True)]
    got = [(c.topic, m.log_time, m.data) for _, c, m in _in_log_time_order(path)]
    assert got == expected
    times = [t for _, t, _ in got]
    assert times == sorted(times) and len(set(times)) < len(times)  # sorted, ties present
    file_order = [int.from_bytes(d, "little") for _, _, d in got]
    assert file_order != sorted(file_order)  # the file's order was not the log-time order
