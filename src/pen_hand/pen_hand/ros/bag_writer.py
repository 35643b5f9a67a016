"""The recorder's bag writer: rosbags' rosbag2 MCAP writer with a bounded loss window (issue 11).

rosbags (0.11) buffers a 1 MiB chunk in memory and writes the index, the
footer and ``metadata.yaml`` only at :meth:`close`: a writer killed before
that (SIGKILL, OOM, power) leaves a file that holds at most the chunks it
had filled, often nothing (about 7 s of a run fit one chunk).

:class:`BagWriter` is that writer (same file layout: ``ros2 bag`` and
``rosbags`` read its bags) whose storage closes the pending chunk and hands
it to the kernel at least every :data:`FLUSH_PERIOD_S` (the recorder calls
:meth:`BagWriter.flush` when a message arrives that much after the last flush,
and from a timer when none does).  So a crash of the writer's process loses
at most the messages of the last :data:`LOSS_WINDOW_S`: the file then has
no index, footer or ``metadata.yaml``, and ``pen-hand bag repair``
(:mod:`pen_hand.ros.bag_repair`) rebuilds them from the complete chunks.
The data are not ``fsync``-ed: a crash of the process is covered (the page
cache survives it), a crash of the machine is not.

A write that fails (``ENOSPC`` on a full disk, ``EFBIG`` past a file-size
limit) leaves no half-written record behind: the file is cut back to the end
of the last complete chunk (which also frees that space), the unfinished
chunk is dropped, and :meth:`BagWriter.close_after_failure` then tries to
write the index, footer and ``metadata.yaml`` of what is on file (a few
KiB); when even that does not fit, the file is cut back again and is left
for ``pen-hand bag repair``.
"""

from __future__ import annotations

import os
import struct
from collections import defaultdict
from io import BytesIO
from pathlib import Path
from typing import Final

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    PendingChunk,
    write_channel,
    write_string,
)

__all__ = ["BAG_VERSION", "FLUSH_PERIOD_S", "LOSS_WINDOW_S", "BagWriter"]

BAG_VERSION: Final = 9  # rosbag2 metadata version of ROS 2 Jazzy

#: the pending chunk is closed and written at least this often while messages come [s]
FLUSH_PERIOD_S: Final = 0.5
#: an MCAP message record's head: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEAD: Final = struct.Struct("<BQHIQQ")
#: the record's fields before the data (channel id, sequence, log time, publish time) [bytes]
_MESSAGE_FIELDS_BYTES: Final = 2 + 4 + 8 + 8
#: what a crash of the writer's process may lose: the messages received in this last span [s]
#: (the flush period, plus as long again for a recorder that is late to run on a busy machine)
LOSS_WINDOW_S: Final = 1.0


class _ChunkFile:
    """The MCAP file as the storage writes it: bytes gather in memory and go to the
    file only on :meth:`flush` (called at chunk boundaries), each flush complete or
    cut back (:meth:`cut_back`), so the file always ends at a record boundary."""

    def __init__(self, fd: int, position: int):
        self.fd = fd
        self.committed = position  # the file's length: everything before it is complete
        self.pending = bytearray()
        #: free bytes on the file system when a flush failed (before the cut back freed some)
        self.free_at_failure: int | None = None

    def write(self, data) -> int:
        self.pending += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self.pending)

    def flush(self) -> None:
        """Write the pending bytes (all of them, or raise OSError and leave the file as it was)."""
        view = memoryview(self.pending)
        done = 0
        try:
            while done < len(view):
                done += os.write(self.fd, view[done:])
        except OSError:
            view.release()
            try:
                st = os.fstatvfs(self.fd)
                self.free_at_failure = st.f_bavail * st.f_frsize
            except OSError:
                pass
            self.cut_back()
            raise
        view.release()
        self.committed += done
        self.pending.clear()

    def cut_back(self) -> None:
        """Drop the pending bytes and cut the file back to its last complete record."""
        self.pending.clear()
        if self.fd < 0:
            return
        try:
            os.ftruncate(self.fd, self.committed)
            os.lseek(self.fd, self.committed, os.SEEK_SET)
        except OSError:
            pass

    def close(self) -> None:
        """Flush, then close (a failed flush raises and leaves the file open, cut back)."""
        self.flush()
        fd, self.fd = self.fd, -1
        if fd >= 0:
            os.close(fd)


class FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage writer whose pending chunk can be flushed at any time."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)  # creates the file, the header is in its buffer
        buffered = self.bio
        buffered.flush()
        position = buffered.tell()
        fd = os.dup(buffered.fileno())
        buffered.close()
        self.bio = _ChunkFile(fd, position)  # type: ignore[assignment]
        #: extra MCAP channel metadata of the next channel added (BagWriter.add_connection)
        self.extra_metadata: dict[str, str] = {}

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        """rosbags' channel record, with :attr:`extra_metadata` beside ``offered_qos_profiles``."""
        metadata = BytesIO()
        write_string(metadata, "offered_qos_profiles")
        write_string(metadata, offered_qos_profiles)
        for key, value in self.extra_metadata.items():
            write_string(metadata, key)
            write_string(metadata, value)
        self.channels.append(
            Channel(
                connection.id,
                connection.msgtype,
                connection.topic,
                connection.ext.serialization_format,
                metadata.getvalue(),
            )
        )
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection, timestamp: int, data, publish_time: int | None = None) -> None:
        """rosbags' message record, with the MCAP ``publish_time`` given apart from the log time (rosbags
        writes the log time into both): the recorder puts its wall-clock receive time there."""
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        self.chunk.message_start_time = min(timestamp, self.chunk.message_start_time)
        self.chunk.message_end_time = max(timestamp, self.chunk.message_end_time)
        bio = self.chunk.bio
        self.chunk.msgs[connection.id].append((timestamp, bio.tell()))
        # the bytes of rosbags' write_record(0x05, channel id, sequence 0, log time, publish time, data),
        # packed at once: its field-by-field writes through a BytesIO per message were a fifth of the
        # recorder's CPU (some 20 messages per sample)
        publish = timestamp if publish_time is None else publish_time
        bio.write(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIELDS_BYTES + len(data), connection.id, 0, timestamp, publish))
        bio.write(data)
        if bio.tell() > 2**20:
            self.close_chunk()

    @property
    def _file(self) -> _ChunkFile:
        return self.bio  # type: ignore[return-value]

    def flush(self) -> None:
        """Close the pending chunk (if it holds a message) and write it to the file."""
        if self.chunk.msgs:
            self.close_chunk()
        self._file.flush()

    def drop_pending(self) -> None:
        """Forget the unfinished chunk and whatever is not on file (after a failed write)."""
        self._file.cut_back()
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))

    def on_file_only(self, chunks_on_file: int) -> None:
        """Keep the index of the chunks that reached the file only."""
        del self.chunks[chunks_on_file:]

    def close_fd(self) -> None:
        """Close the file as it is (no index, no footer)."""
        fd, self._file.fd = self._file.fd, -1
        if fd >= 0:
            os.close(fd)


class BagWriter(Writer):
    """:class:`rosbags.rosbag2.Writer` (MCAP) with :meth:`flush` and a clean end after a failed write."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: FlushingMcapWriter}

    def __init__(self, path: str | Path, *, version: int = BAG_VERSION):
        super().__init__(path, version=version, storage_plugin=StoragePlugin.MCAP)  # type: ignore[arg-type]
        self._chunks_on_file = 0
        self._counts_on_file: dict[int, int] = {}
        self._span_on_file = (2**63 - 1, 0)
        self._free_at_failure: int | None = None

    def add_connection(self, topic: str, msgtype: str, *, channel_metadata: dict[str, str] | None = None, **kwargs):
        """rosbags' ``add_connection``, with ``channel_metadata`` written into the MCAP channel record
        (:data:`pen_hand.ros.bag.SENDER_KEY`: who published the channel's messages).  With it a topic may
        have several channels of one type and QoS, one per sender: rosbags refuses a second such
        connection, so the first ones are hidden from its check while the new one is added."""
        storage = self.storage
        if not channel_metadata or not isinstance(storage, FlushingMcapWriter):
            return super().add_connection(topic, msgtype, **kwargs)
        saved = self.connections
        self.connections = [c._replace(topic=c.topic + "\0") if c.topic == topic else c for c in saved]
        storage.extra_metadata = dict(channel_metadata)
        try:
            connection = super().add_connection(topic, msgtype, **kwargs)
        finally:
            storage.extra_metadata = {}
            self.connections = saved
        self.connections.append(connection)
        return connection

    def write_received(self, connection, log_ns: int, receive_ns: int, data: bytes) -> None:
        """:meth:`write` with the wall-clock receive time [ns] as the message's MCAP ``publish_time``
        (the log time is sim time): the summary's receive-time figures read it back from the bag."""
        storage = self._storage
        storage.write(connection, log_ns, data, publish_time=receive_ns)
        self.counts[connection.id] += 1
        self.min_timestamp = min(log_ns, self.min_timestamp)
        self.max_timestamp = max(log_ns, self.max_timestamp)

    @property
    def mcap_path(self) -> Path:
        """The ``.mcap`` file (``<bag>/<bag name>.mcap``)."""
        return self.path / f"{self.path.name}.mcap"

    @property
    def free_at_failure(self) -> int | None:
        """Free bytes on the bag's file system when its last write failed (None: none failed)."""
        storage = self.storage
        return storage._file.free_at_failure if isinstance(storage, FlushingMcapWriter) else self._free_at_failure

    @property
    def _storage(self) -> FlushingMcapWriter:
        return self.storage  # type: ignore[return-value]

    def flush(self) -> None:
        """Write the pending chunk to the file (raises OSError: then call :meth:`close_after_failure`)."""
        storage = self._storage
        storage.flush()
        # what is on file now: metadata.yaml of a bag closed after a failure counts only that
        self._chunks_on_file = len(storage.chunks)
        self._counts_on_file = dict(self.counts)
        self._span_on_file = (self.min_timestamp, self.max_timestamp)

    def close_after_failure(self) -> bool:
        """After a failed write: drop what did not reach the file, then try to write the
        index, footer and ``metadata.yaml`` of what did.  True when the bag is closed
        and readable, False when it is left for ``pen-hand bag repair``."""
        storage = self._storage
        if storage is None:
            return False
        self._free_at_failure = storage._file.free_at_failure
        storage.drop_pending()
        storage.on_file_only(self._chunks_on_file)
        self.counts = {cid: self._counts_on_file.get(cid, 0) for cid in self.counts}
        self.min_timestamp, self.max_timestamp = self._span_on_file
        storage.channel_stats = dict(self.counts)
        storage.message_start_time, storage.message_end_time = self._span_on_file
        try:
            self.close()
            return True
        except OSError:
            storage.drop_pending()
            storage.close_fd()
            for leftover in (self.metapath, self.metapath.with_suffix(".yaml.tmp")):
                try:
                    leftover.unlink()
                except OSError:
                    pass
            self.storage = None
            return False
