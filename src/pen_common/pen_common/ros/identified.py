"""A subscription that tells who sent each message: the publisher GID of every sample (issue 11).

rclpy 7.1.6 hands a callback the message and, with a second argument, a MessageInfo ``dict`` of
``source_timestamp``, ``received_timestamp`` and the two sequence numbers only: the publisher's
GID that rmw puts in every ``rmw_message_info_t`` is dropped by its binding (and rclpy's
EventsExecutor fails on a two-argument callback: ``SystemError: null argument to internal
routine``).  So this module takes the samples itself, with rcl's own C call
``rcl_take_serialized_message`` (through :mod:`ctypes`, on the ``rcl_subscription_t`` rclpy
created), which fills the whole ``rmw_message_info_t``; the bytes are deserialised with
:func:`rclpy.serialization.deserialize_message`.

The subscription is created with rclpy's binding but is not one of the node's, so no executor
takes from it: a thread waits on it (an rcl wait set, the GIL released), takes every sample
with its GID, queues them and hands the node's executor a task (``create_task``: thread-safe in
both of rclpy's executors; the EventsExecutor supports no guard condition); the executor then
calls ``callback(msg, gid)`` in arrival order, on its own thread, as it would a subscription's.
The GID is the 16 bytes of ``rmw_gid_t.data`` as hex, the same as ``endpoint_gid`` of
``Node.get_publishers_info_by_topic`` (the publisher a DDS graph query names).
"""

from __future__ import annotations

import collections
import ctypes
import threading
from collections.abc import Callable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.type_support import check_for_type_support

__all__ = ["IdentifiedSubscription", "gid_hex"]

#: RMW_GID_STORAGE_SIZE of ROS 2 Jazzy's rmw (24 before Iron)
GID_BYTES = 16
#: rcl_ret_t of a take that found nothing
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
#: the waiting thread wakes at least this often to see whether it must stop [s]
WAIT_SLICE_S = 0.1
#: at most this many samples wait for the executor (the topics' depth); beyond, they wait in DDS
QUEUE_MAX = 1000
#: how long the thread pauses when the queue is full [s]
QUEUE_FULL_PAUSE_S = 0.002
#: a sample larger than this is dropped, not decoded (a command is ~100 bytes)
MAX_SAMPLE_BYTES = 1 << 20


def gid_hex(gid) -> str:
    """A GID (bytes or a list of ints, as rclpy's ``endpoint_gid``) as lowercase hex."""
    return bytes(list(gid)[:GID_BYTES]).hex()


class _Allocator(ctypes.Structure):
    _fields_ = [
        ("allocate", ctypes.c_void_p),
        ("deallocate", ctypes.c_void_p),
        ("reallocate", ctypes.c_void_p),
        ("zero_allocate", ctypes.c_void_p),
        ("state", ctypes.c_void_p),
    ]


class _Uint8Array(ctypes.Structure):  # rcutils_uint8_array_t = rmw_serialized_message_t
    _fields_ = [
        ("buffer", ctypes.POINTER(ctypes.c_uint8)),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    ]


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_BYTES)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", _Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


_LIBS: dict[str, Any] = {}


def _libs():
    """librcl and librcutils, the copies rclpy has already loaded (dlopen finds them by name)."""
    if not _LIBS:
        rcl = ctypes.CDLL("librcl.so")
        rcutils = ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_Uint8Array),
            ctypes.c_size_t,
            ctypes.POINTER(_Allocator),
        ]
        rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
        rcl.rcl_take_serialized_message.argtypes = [
            ctypes.c_void_p,
            ctypes.POINTER(_Uint8Array),
            ctypes.POINTER(_MessageInfo),
            ctypes.c_void_p,
        ]
        _LIBS.update(rcl=rcl, rcutils=rcutils)
    return _LIBS["rcl"], _LIBS["rcutils"]


class IdentifiedSubscription:
    """Subscribe to ``topic`` and call ``callback(msg, gid)`` on the node's executor for each sample.

    ``on_error(reason)`` (optional) hears of a sample that could not be read (it is dropped: never a
    crash). :meth:`get_publisher_count` is that of a subscription; :meth:`destroy` ends the thread.
    """

    def __init__(
        self,
        node,
        msg_type,
        topic: str,
        qos: QoSProfile,
        callback: Callable[[Any, str], None],
        on_error: Callable[[str], None] | None = None,
    ) -> None:
        check_for_type_support(msg_type)
        _libs()  # here, not in the thread: a missing rcl is an error of the node's start-up
        self.msg_type = msg_type
        self.topic = topic
        self.callback = callback
        self.on_error = on_error
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self._context = node.context
        self._queue: collections.deque = collections.deque()
        self._errors: collections.deque = collections.deque()
        self._stop = threading.Event()
        self._node = node
        self._thread = threading.Thread(target=self._wait_and_take, name=f"take {topic}", daemon=True)
        self._thread.start()

    def get_publisher_count(self) -> int:
        with self.handle:
            return self.handle.get_publisher_count()

    # ------------------------------------------------------------ the thread
    def _wait_and_take(self) -> None:
        rcl, rcutils = _libs()
        allocator = rcutils.rcutils_get_default_allocator()
        buf = _Uint8Array()
        if rcutils.rcutils_uint8_array_init(ctypes.byref(buf), 512, ctypes.byref(allocator)) != 0:
            self._errors.append("could not allocate the take buffer")
            return
        wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self._context.handle)
        info = _MessageInfo()
        try:
            while not self._stop.is_set():
                wait_set.clear_entities()
                with self.handle:
                    wait_set.add_subscription(self.handle)
                try:
                    wait_set.wait(int(WAIT_SLICE_S * 1e9))
                except Exception:  # the context is shutting down
                    break
                took = False
                while not self._stop.is_set():
                    if len(self._queue) >= QUEUE_MAX:
                        # the executor is behind (a flood): leave the rest to DDS's own history (keep_last)
                        self._stop.wait(QUEUE_FULL_PAUSE_S)
                        break
                    with self.handle:
                        ret = rcl.rcl_take_serialized_message(
                            self.handle.pointer, ctypes.byref(buf), ctypes.byref(info), None
                        )
                    if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                        break
                    if ret != 0:
                        self._errors.append(f"rcl_take_serialized_message returned {ret}")
                        self._stop.wait(WAIT_SLICE_S)  # never a busy loop on a failing take
                        break
                    took = True
                    gid = bytes(info.publisher_gid.data).hex()
                    if buf.buffer_length > MAX_SAMPLE_BYTES:
                        self._errors.append(f"a sample of {buf.buffer_length} bytes (more than {MAX_SAMPLE_BYTES})")
                        continue
                    data = ctypes.string_at(buf.buffer, buf.buffer_length)
                    try:
                        msg = deserialize_message(data, self.msg_type)
                    except Exception as exc:  # not a valid sample of the type: refused, never a crash
                        self._errors.append(f"undecodable sample from publisher {gid}: {exc}")
                        continue
                    self._queue.append((msg, gid))
                if took or self._errors or self._queue:  # (a queue left: taken before the node was spun)
                    executor = self._node.executor
                    if executor is None:  # not spun yet: the samples wait in the queue
                        continue
                    try:
                        executor.create_task(self._deliver)
                    except Exception:  # the executor is shutting down
                        break
        finally:
            rcutils.rcutils_uint8_array_fini(ctypes.byref(buf))
            wait_set.destroy_when_not_in_use()

    # ----------------------------------------------------- the node's thread
    def _deliver(self) -> None:
        while self._errors:
            reason = self._errors.popleft()
            if self.on_error is not None:
                self.on_error(reason)
        while self._queue:
            msg, gid = self._queue.popleft()
            self.callback(msg, gid)

    def destroy(self) -> None:
        """Stop the thread and destroy the subscription (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=2 * WAIT_SLICE_S + 1.0)
        self.handle.destroy_when_not_in_use()
