"""The bag writer's message records are byte for byte the ones rosbags' field-by-field writer makes."""

from __future__ import annotations

from io import BytesIO

import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2.storage_mcap import write_record, write_uint16, write_uint32, write_uint64  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from pen_hand.ros import bag_writer  # noqa: E402
from pen_hand.ros.bag_writer import BagWriter  # noqa: E402


def _rosbags_write(self, connection, timestamp: int, data, publish_time: int | None = None) -> None:
    """The message record as rosbags writes it (the code the packed record replaced), the chunk's books alike."""
    self.message_start_time = min(timestamp, self.message_start_time)
    self.message_end_time = max(timestamp, self.message_end_time)
    self.channel_stats[connection.id] += 1
    self.chunk.message_start_time = min(timestamp, self.chunk.message_start_time)
    self.chunk.message_end_time = max(timestamp, self.chunk.message_end_time)
    self.chunk.msgs[connection.id].append((timestamp, self.chunk.bio.tell()))
    rec = BytesIO()
    write_uint16(rec, connection.id)
    write_uint32(rec, 0)
    write_uint64(rec, timestamp)
    write_uint64(rec, timestamp if publish_time is None else publish_time)
    rec.write(data)
    write_record(self.chunk.bio, 0x05, rec)
    if self.chunk.bio.tell() > 2**20:
        self.close_chunk()


def _bag(folder, n: int) -> bytes:
    ts = get_typestore(Stores.ROS2_JAZZY)
    folder.parent.mkdir()
    writer = BagWriter(folder, version=9)
    writer.open()
    clock = writer.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=ts)
    joints = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
    for i in range(n):  # enough to fill more than one 1 MiB chunk
        writer.write_received(clock, i * 10**7, 1_700_000_000_000_000_000 + 3 * i, bytes(12 + i % 5))
        writer.write_received(joints, i * 10**7, 1_700_000_000_000_000_001 + 3 * i, bytes(range(200 + i % 50)))
        if i % 700 == 0:
            writer.flush()
    writer.close()
    return next(folder.glob("*.mcap")).read_bytes()


def test_packed_records_write_the_bag_rosbags_writes(tmp_path, monkeypatch):
    ours = _bag(tmp_path / "ours" / "bag", 6000)
    monkeypatch.setattr(bag_writer.FlushingMcapWriter, "write", _rosbags_write)
    theirs = _bag(tmp_path / "theirs" / "bag", 6000)
    assert len(ours) > 2**20 and ours == theirs
