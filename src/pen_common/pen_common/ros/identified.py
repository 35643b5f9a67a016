"""A subscription that tells who sent each message: the publisher GID of every sample (issue 11).

Why this file is over 300 lines: the ctypes mirror of rcl's structs, the taking thread and the subscription are one workaround, of no use apart; a tenth of it is this docstring.

rclpy 7.1.6 hands a callback the message and, with a second argument, a MessageInfo ``dict`` of
``source_timestamp``, ``received_timestamp`` and the two sequence numbers only: the publisher's
GID that rmw puts in every ``rmw_message_info_t`` is dropped by its binding (and rclpy's
EventsExecutor fails on a two-argument callback: ``SystemError: null argument to internal
routine``).  So this module takes the samples itself, with rcl's own C call
``rcl_take_serialized_message`` (through :mod:`ctypes`, on the ``rcl_subscription_t`` rclpy
created), which fills the whole ``rmw_message_info_t``; the bytes are deserialised by
:mod:`pen_common.ros.cdr_decode` (the message :func:`rclpy.serialization.deserialize_message` gives).

The subscription is created with rclpy's binding but is not one of the node's, so no executor
takes from it: a thread waits on it (an rcl wait set, the GIL released) and takes every sample
with its GID.  Where ``callback(msg, gid)`` then runs, in arrival order (:func:`delivery_lock`):

* a node with a ``callback_lock`` (every :class:`~pen_common.ros.node_shell.ShellNode`): on the taking
  thread itself, holding that lock, which the node's executor callbacks (timers, parameter changes,
  plain subscriptions) hold too, so no two callbacks of the node ever overlap.  A sample then wakes
  one thread of the process, not two: handing it to the executor's thread cost a second wake-up per
  message and hop, about a quarter of the lockstep graph's CPU (``benchmarks/graph_speed.py
  --delivery``);
* else (a plain rclpy node; ``$PEN_HAND_DELIVERY=executor``): the thread queues the samples and hands
  the node's executor a task (``create_task``: thread-safe in both of rclpy's executors, though the
  EventsExecutor supports no guard condition of the node's), which calls them on the executor's thread.

Either way a callback's exception is kept and raised by the node's spin loop (:func:`raise_failure`), not
let out of an executor task: in rclpy 7.1.6 one that leaves an EventsExecutor task kills the process with
SIGSEGV and no traceback (ros2/rclpy#1641, fixed upstream after 7.1.6).
:class:`IdentifiedTaker` takes from any number of such subscriptions with one thread and one wait
set (a node's inputs, the recorder's every topic), in the order received across them
(``received_timestamp``), raw or decoded; :class:`IdentifiedSubscription` is one of them alone.
The GID is the 16 bytes of ``rmw_gid_t.data`` as hex, the same as ``endpoint_gid`` of
``Node.get_publishers_info_by_topic`` (the publisher a DDS graph query names).  The publishers' sequence
numbers (``publication_sequence_number``, per writer, from 1) are followed per subscription
(:attr:`_Entry.sequence`, :func:`sequence_gaps`): what they skip was published and never taken (lost in
transport, or pushed out of a history before it was read).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import math
import os
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile
from rclpy.type_support import check_for_type_support

from pen_common.ros import cdr_decode

__all__ = [
    "DELIVERY_ENV",
    "IdentifiedSubscription",
    "IdentifiedTaker",
    "Skipped",
    "RawSample",
    "delivering_threads",
    "delivery_lock",
    "gid_hex",
    "take_failure",
    "hold_delivery",
    "raise_failure",
    "sequence_gaps",
    "PARTICIPANT_HEX",
]

#: RMW_GID_STORAGE_SIZE of ROS 2 Jazzy's rmw (24 before Iron)
GID_BYTES = 16
#: rcl_ret_t of a take that found nothing
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
#: the waiting thread wakes at least this often to see whether it must stop [s]: a fallback, since
#: ``destroy()`` wakes it at once with the taker's guard condition
WAIT_SLICE_S = 0.1
#: at most this many samples wait to be called back (the topics' depth); beyond, they wait in DDS
QUEUE_MAX = 1000
#: a taking thread waiting for its node's callback lock looks this often whether it must stop [s]
LOCK_SLICE_S = 0.005
#: how long the thread pauses when the queue is full [s]
QUEUE_FULL_PAUSE_S = 0.002
#: a sample larger than this is dropped, not decoded (a command is ~100 bytes)
MAX_SAMPLE_BYTES = 1 << 20
#: the participant's part of a GID (the GUID prefix, 12 bytes) in hex digits
PARTICIPANT_HEX = 24
#: RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED (UINT64_MAX): an rmw that does not number its samples
UNSUPPORTED_SEQUENCE = (1 << 64) - 1
#: publishers per subscription whose sequence numbers are followed (:attr:`_Entry.sequence`); more are not
SEQUENCE_SENDERS = 64
#: a known stranger's samples are counted by the taking thread and told to the node at most this often [s]
SKIPPED_TELL_EVERY_S = 0.05


#: ``executor`` hands every sample to the node's executor thread instead of calling back on the taking thread
DELIVERY_ENV = "PEN_HAND_DELIVERY"

#: every taker of this process (:func:`hold_delivery`, :func:`raise_failure`, :func:`delivering_threads`)
_TAKERS: weakref.WeakSet = weakref.WeakSet()


def delivery_lock(node):
    """The lock a taker of ``node`` holds while it calls back on its own thread; None: call back on the
    node's executor instead (a node without ``callback_lock``, or ``$PEN_HAND_DELIVERY=executor``)."""
    if os.environ.get(DELIVERY_ENV, "thread") == "executor":
        return None
    return getattr(node, "callback_lock", None)


def _takers_of(node) -> list[IdentifiedTaker]:
    """The takers of ``node`` alive in this process."""
    return [taker for taker in list(_TAKERS) if taker._node is node]


def hold_delivery(node) -> None:
    """From now on no taker of ``node`` calls back (they still take and count): the node is stopping, and
    what it writes at its end (its report, its timing log) must see no callback run meanwhile.  Returns
    once a callback under way has finished (it holds the node's lock)."""
    for taker in _takers_of(node):
        if taker._callback_lock is not None:
            with taker._callback_lock:
                taker._held = True


def delivering_threads(node) -> list[tuple[int, Any, Callable[[], int], str]]:
    """The taking threads of ``node`` that call back on their own: (thread id, the code of the frame their
    callbacks are called from, a count of the callbacks begun, their name), for
    :meth:`pen_common.ros.stall_probe.StallProbe.watch`: only time inside a callback counts as busy, not the
    thread's wait, its takes or its wait for the node's lock."""
    out = []
    for taker in _takers_of(node):
        thread = taker._thread
        if taker._callback_lock is not None and thread is not None and thread.ident is not None:
            out.append((thread.ident, IdentifiedTaker._deliver.__code__, taker.callbacks, thread.name))
    return out


def _nudge(executor) -> None:
    """Make the spin loop's ``spin_once`` return now: a task that does nothing (``wake`` is not enough: the
    EventsExecutor's only refreshes its entities, and ``spin_once`` returns after a callback)."""
    with contextlib.suppress(Exception):  # the executor is shutting down
        executor.create_task(_nothing)


def _nothing() -> None:
    pass


def take_failure(node) -> BaseException | None:
    """The exception a callback of ``node``'s takers raised and nobody has raised yet (None: none), taken."""
    for taker in _takers_of(node):
        if taker.failure is not None:
            failure, taker.failure = taker.failure, None
            return failure
    return None


def raise_failure(node) -> None:
    """Raise the exception a callback of ``node``'s takers raised, if one did (the spin loop calls this
    after each ``spin_once``: a callback's crash ends the node with its traceback)."""
    failure = take_failure(node)
    if failure is not None:
        raise failure


class Skipped(int):
    """What the callback gets instead of a message for a known stranger's samples (:attr:`_Entry.skip`): how
    many were taken and dropped undecoded since the last time it was told (an ``int``)."""


class RawSample(bytes):
    """What a ``raw`` subscription's callback gets: the sample's CDR bytes, and ``received_ns``, the time the
    rmw received it (``received_timestamp``: wall clock [ns]; 0 where the rmw gives none).  A consumer that
    takes in batches (the recorder) logs this, not the time its callback ran."""

    received_ns: int = 0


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


class _Entry:
    """One subscription of an :class:`IdentifiedTaker`."""

    __slots__ = (
        "handle",
        "msg_type",
        "decode",
        "topic",
        "callback",
        "on_error",
        "raw",
        "skip",
        "sequence",
        "skipped",
        "skipped_gid",
        "first",
    )

    def __init__(self, handle, msg_type, topic, callback, on_error, raw, first=False):
        self.handle = handle
        #: its samples are delivered before every sample still queued (a clock: the time now)
        self.first = first
        self.msg_type = msg_type
        #: CDR bytes -> message (:mod:`pen_common.ros.cdr_decode`: the message deserialize_message gives, faster)
        self.decode = cdr_decode.decoder(msg_type)
        self.topic = topic
        self.callback = callback
        self.on_error = on_error
        self.raw = raw
        #: participants (GUID prefix, hex) whose samples are counted but never decoded (strangers)
        self.skip: set[str] = set()
        #: per skipped participant: its samples taken and not yet told, and one of its GIDs (written by the thread)
        self.skipped: dict[str, int] = {}
        self.skipped_gid: dict[str, str] = {}
        #: per publisher GID (hex): [first, highest] publication sequence number taken and the samples taken
        #: (written by the taking thread only; :func:`sequence_gaps` reads it)
        self.sequence: dict[str, list[int]] = {}

    def get_publisher_count(self) -> int:
        with self.handle:
            return self.handle.get_publisher_count()


class IdentifiedTaker:
    """Subscriptions whose every sample comes with its publisher's GID, taken by one thread.

    :meth:`subscribe` adds one (``callback(msg, gid)``, in the order the samples were received across
    every subscription of the taker: rmw's ``received_timestamp``);
    ``raw=True`` hands over the CDR bytes undecoded (the recorder).  A sample from a participant in
    the subscription's ``skip`` set (a stranger already known) is not decoded nor queued: the thread
    counts it, and every :data:`SKIPPED_TELL_EVERY_S` the callback gets a :class:`Skipped` count and
    the GID, so a flood costs a take and a count, not a deserialisation and a callback.  The callbacks
    run on this thread under the node's lock, or on its executor (module docstring, :func:`delivery_lock`).
    """

    def __init__(self, node, pause_after_take_s: float = 0.0) -> None:
        _libs()  # here, not in the thread: a missing rcl is an error of the node's start-up
        if not (math.isfinite(pause_after_take_s) and 0.0 <= pause_after_take_s <= WAIT_SLICE_S):
            raise ValueError(f"pause_after_take_s = {pause_after_take_s!r}: allowed: 0 to {WAIT_SLICE_S} s")
        self._node = node
        #: after a wake-up that took samples the thread waits this long before it waits on DDS again [s]: a
        #: consumer that need not answer at once (the recorder) then takes a batch per wake-up, not one
        #: sample; 0 (the nodes): every sample is taken as it arrives
        self.pause_after_take_s = float(pause_after_take_s)
        self._context = node.context
        self._entries: list[_Entry] = []
        self._queue: collections.deque = collections.deque()
        self._errors: collections.deque = collections.deque()
        self._stop = threading.Event()
        # wakes the thread's wait at once when it must stop (else it would see the stop only at the end of
        # its WAIT_SLICE_S wait: up to 0.1 s per taker of every node at every run's end)
        with self._context.handle:
            self._wake = _rclpy.GuardCondition(self._context.handle)
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        #: held while this thread calls back (the node's ``callback_lock``); None: the executor calls back
        self._callback_lock = delivery_lock(node)
        #: the exception a callback raised on this thread (:func:`raise_failure` raises it in the spin loop)
        self.failure: BaseException | None = None
        #: set by :func:`hold_delivery`: the node is stopping, no callback runs any more
        self._held = False
        self._destroyed = False
        self._nudged = False
        #: callbacks begun so far (one episode each, for the stall probe)
        self._callbacks = 0
        _TAKERS.add(self)

    def subscribe(
        self,
        msg_type,
        topic: str,
        qos: QoSProfile,
        callback: Callable[[Any, str], None],
        on_error: Callable[[str], None] | None = None,
        raw: bool = False,
        first: bool = False,
    ) -> _Entry:
        """``first``: its samples go before every sample still queued, of any subscription (a node's
        ``/clock``: after a stall, the backlog is then judged and answered at the time now, not at the
        clock of before the stall)."""
        check_for_type_support(msg_type)
        with self._node.handle:
            handle = _rclpy.Subscription(self._node.handle, msg_type, topic, qos.get_c_qos_profile())
        entry = _Entry(handle, msg_type, topic, callback, on_error, raw, first)
        with self._lock:
            self._entries = [*self._entries, entry]
        if self._thread is None:
            self._thread = threading.Thread(target=self._wait_and_take, name=f"take {topic} ...", daemon=True)
            self._thread.start()
        return entry

    # ------------------------------------------------------------ the thread
    def _wait_and_take(self) -> None:
        rcl, rcutils = _libs()
        allocator = rcutils.rcutils_get_default_allocator()
        buf = _Uint8Array()
        if rcutils.rcutils_uint8_array_init(ctypes.byref(buf), 512, ctypes.byref(allocator)) != 0:
            self._errors.append((None, "could not allocate the take buffer"))
            return
        info = _MessageInfo()
        refs = (ctypes.byref(buf), ctypes.byref(info))  # made once: the take is per sample
        wait_set = None
        size = 0
        by_pointer: dict[int, _Entry] = {}
        handles: list = []
        # every subscription of the wait set is held in use ("with handle") for as long as the wait set
        # lives, not entered and left per wake-up and per take: a destroy meanwhile is deferred until the
        # thread lets go, as it was per call
        in_use = contextlib.ExitStack()
        told = time.monotonic()
        turn = 0  # which ready subscription is taken from first
        try:
            while not self._stop.is_set():
                entries = self._entries
                if len(entries) != size:  # a subscription was added: a wait set of the new size
                    if wait_set is not None:
                        wait_set.destroy_when_not_in_use()
                    in_use.close()
                    in_use = contextlib.ExitStack()
                    size = len(entries)
                    wait_set = _rclpy.WaitSet(size, 1, 0, 0, 0, 0, self._context.handle)
                    in_use.enter_context(self._wake)
                    by_pointer = {}
                    for e in entries:
                        in_use.enter_context(e.handle)
                        by_pointer[e.handle.pointer] = e
                    handles = [e.handle for e in entries]
                assert wait_set is not None
                wait_set.clear_entities()
                for handle in handles:
                    wait_set.add_subscription(handle)
                wait_set.add_guard_condition(self._wake)
                try:
                    wait_set.wait(int(WAIT_SLICE_S * 1e9))
                except Exception:  # the context is shutting down
                    break
                batch: list = []
                # only the subscriptions the wait found ready (rcl nulls the others): the recorder waits on
                # some 30 topics and wakes for each sample, and a take on every one of them per wake-up
                # was most of its CPU (a sample arriving meanwhile on another one wakes the next wait at once)
                found = wait_set.get_ready_entities("subscription")
                if len(found) > 1:
                    # another one first at each wake-up: the first is taken up to the queue's room, so a
                    # flooded one always first kept the others' samples in DDS while a slow consumer left
                    # little room (the recorder's /sim topics waited seconds behind a /clock flood)
                    turn += 1
                    k = turn % len(found)
                    found = [*found[k:], *found[:k]]
                backlog = False  # a take stopped by its bound: more samples wait in DDS
                for pointer in found:
                    ready = by_pointer.get(pointer)
                    if ready is not None:
                        backlog |= self._take_all(rcl, ready, buf, info, refs, batch)
                if batch:
                    batch.sort(key=lambda item: item[0])  # in the order received, across the topics
                    self._queue.extend(item[1:] for item in batch if not item[1].first)
                    for item in reversed([item for item in batch if item[1].first]):
                        self._queue.appendleft(item[1:])  # ahead of the queue (deque: safe with a consumer)
                now = time.monotonic()
                if now - told >= SKIPPED_TELL_EVERY_S:
                    told = now
                    self._tell_skipped(entries)
                if batch or self._errors or self._queue:  # (a queue left: taken before the node was spun)
                    executor = self._node.executor
                    if executor is None:
                        pass  # not spun yet: the samples wait in the queue
                    elif self._callback_lock is not None:
                        if not self._deliver_here(executor):
                            break
                    else:
                        try:
                            executor.create_task(self._deliver_on_executor)
                        except Exception:  # the executor is shutting down
                            break
                if batch and self.pause_after_take_s and not backlog:
                    # no pause while a backlog waits: a consumer that fell behind catches up at full speed
                    self._stop.wait(self.pause_after_take_s)  # destroy() sets it: no later stop
                if len(self._queue) >= QUEUE_MAX:
                    # the executor is behind (a flood): leave the rest to DDS's own history (keep_last)
                    self._stop.wait(QUEUE_FULL_PAUSE_S)
        finally:
            in_use.close()
            rcutils.rcutils_uint8_array_fini(ctypes.byref(buf))
            if wait_set is not None:
                wait_set.destroy_when_not_in_use()

    def _take_all(self, rcl, e: _Entry, buf, info, refs: tuple, batch: list) -> bool:
        """Take every sample waiting on ``e`` (at most up to a full queue, and :data:`QUEUE_MAX` takes) into
        ``batch``; True when a bound stopped it (more samples may wait).

        ``e.handle`` is in use (the thread holds it while ``e`` is in its wait set); ``refs``:
        ``byref(buf), byref(info)``.  The bound on takes hands what was taken over and lets the other
        subscriptions be taken from while a stranger floods this one faster than it is emptied."""
        take = rcl.rcl_take_serialized_message
        pointer = e.handle.pointer
        buf_ref, info_ref = refs
        for _ in range(QUEUE_MAX):
            if self._stop.is_set():
                return False
            if len(self._queue) + len(batch) >= QUEUE_MAX:
                return True
            ret = take(pointer, buf_ref, info_ref, None)
            if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                return False
            if ret != 0:
                self._errors.append((e, f"rcl_take_serialized_message returned {ret}"))
                self._stop.wait(WAIT_SLICE_S)  # never a busy loop on a failing take
                return False
            gid = bytes(info.publisher_gid.data).hex()
            _note_sequence(e.sequence, gid, int(info.publication_sequence_number))
            if buf.buffer_length > MAX_SAMPLE_BYTES:
                self._errors.append((e, f"a sample of {buf.buffer_length} bytes (more than {MAX_SAMPLE_BYTES})"))
                continue
            part = gid[:PARTICIPANT_HEX]
            if part in e.skip:
                # counted here, told in bulk (_tell_skipped): a flood neither fills the queue nor costs the
                # node's thread a callback per sample, so the taking outruns the flooders; per participant (as
                # they are counted and reported), so a stranger's thousand writers are one item, not a thousand
                e.skipped[part] = e.skipped.get(part, 0) + 1
                e.skipped_gid.setdefault(part, gid)
                continue
            data = ctypes.string_at(buf.buffer, buf.buffer_length)
            if e.raw:
                sample = RawSample(data)
                sample.received_ns = int(info.received_timestamp)
                batch.append((info.received_timestamp, e, sample, gid))
                continue
            try:
                msg = e.decode(data)
            except Exception as exc:  # not a valid sample of the type: refused, never a crash
                self._errors.append((e, f"undecodable sample from publisher {gid}: {exc}"))
                continue
            batch.append((info.received_timestamp, e, msg, gid))
        return True  # QUEUE_MAX takes

    def _tell_skipped(self, entries) -> None:
        """Queue the known strangers' counts taken since the last call (one :class:`Skipped` per participant)."""
        for e in entries:
            if e.skipped:
                counts, gids, e.skipped, e.skipped_gid = e.skipped, e.skipped_gid, {}, {}
                self._queue.extend((e, Skipped(n), gids[part]) for part, n in counts.items())

    def callbacks(self) -> int:
        """The callbacks this taker has begun so far."""
        return self._callbacks

    def _deliver_on_executor(self) -> None:
        """The executor's task: call back; a callback's exception is kept for the spin loop (module docstring)."""
        if self.failure is not None:
            return  # the spin loop is about to end the node with it
        try:
            self._deliver()
        except BaseException as exc:
            self.failure = exc
            self._stop.set()  # the taking ends, as on the taking thread's own failure
            with contextlib.suppress(Exception), self._wake:
                self._wake.trigger_guard_condition()

    def _deliver_here(self, executor) -> bool:
        """Call back on this thread, holding the node's lock; False once a callback has raised (this thread
        then only stops: the spin loop, woken, raises the exception)."""
        lock = self._callback_lock
        # in slices, not one blocking acquire: a callback of the executor's thread that destroys this taker
        # (``destroy`` joins this thread) holds the lock meanwhile
        while not lock.acquire(timeout=LOCK_SLICE_S):
            if self._stop.is_set():
                return False
        try:
            if self._held or self._stop.is_set():
                self._queue.clear()
                self._errors.clear()
                return not self._stop.is_set()
            self._deliver()
        except BaseException as exc:  # SystemExit too: the spin loop ends the node with it
            self.failure = exc
            _nudge(executor)
            return False
        finally:
            lock.release()
        if getattr(self._node, "exit_code", None) is not None and not self._nudged:
            self._nudged = True
            _nudge(executor)  # a callback decided the node's end: the spin loop sees it now, not a slice later
        return True

    # ----------------------------------------------------- the callbacks (this thread or the executor's)
    def _deliver(self) -> None:
        while self._errors:
            e, reason = self._errors.popleft()
            if e is not None and e.on_error is not None:
                self._callbacks += 1
                e.on_error(reason)
        while self._queue:
            e, msg, gid = self._queue.popleft()
            self._callbacks += 1
            e.callback(msg, gid)

    def destroy(self) -> None:
        """Stop the thread and destroy the subscriptions (idempotent)."""
        if self._destroyed:
            return
        self._destroyed = True
        self._stop.set()
        try:
            with self._wake:
                self._wake.trigger_guard_condition()
        except Exception:  # the context already shut down: the wait ends by itself
            pass
        if self._thread is not None and self._thread is not threading.current_thread():  # (a callback of its own)
            self._thread.join(timeout=2 * WAIT_SLICE_S + 1.0)
        for e in self._entries:
            e.handle.destroy_when_not_in_use()
        self._wake.destroy_when_not_in_use()


def _note_sequence(sequence: dict[str, list[int]], gid: str, number: int) -> None:
    """Note one sample of publisher ``gid`` with its publication sequence number (rmw's, per writer, from 1)."""
    seen = sequence.get(gid)
    if seen is None:
        if len(sequence) < SEQUENCE_SENDERS and 0 < number < UNSUPPORTED_SEQUENCE:
            sequence[gid] = [number, number, 1]
        return
    if number < seen[0]:
        seen[0] = number
    if number > seen[1]:
        seen[1] = number
    seen[2] += 1


def sequence_gaps(sequence: dict[str, list[int]], gids=None) -> int:
    """Samples that the publishers' sequence numbers say were published between the first and the last one
    taken and never taken: lost in transport, pushed out of the reader's history or of a writer's before it
    was read (``gids``: only those publishers; None: every one followed)."""
    total = 0
    for gid, (first, last, taken) in list(sequence.items()):
        if gids is None or gid in gids:
            total += max(0, last - first + 1 - taken)
    return total


class IdentifiedSubscription:
    """Subscribe to ``topic`` and call ``callback(msg, gid)`` for each sample (on the taking thread or the
    node's executor, :func:`delivery_lock`):
    an :class:`IdentifiedTaker` of one subscription.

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
        self.topic = topic
        self._taker = IdentifiedTaker(node)
        self._entry = self._taker.subscribe(msg_type, topic, qos, callback, on_error)

    def get_publisher_count(self) -> int:
        return self._entry.get_publisher_count()

    def destroy(self) -> None:
        """Stop the thread and destroy the subscription (idempotent)."""
        self._taker.destroy()
