"""A node's subscriptions that accept each topic's messages from its expected publisher only.

Every message arrives with its publisher's GID (:class:`pen_common.ros.identified.IdentifiedTaker`);
:class:`pen_common.core.sources.Senders` says whether it is the expected node's (the topic
table's publisher, pinned by name from the DDS graph) or a stranger's.  A stranger's message,
valid or not and at any rate, is counted per topic and sender, reported (``<node>: refused`` on
``/diagnostics``, once a second per topic) and dropped before it is decoded again; it never
reaches the node's callback.  A message whose sender is not known yet (the graph has not told a
name: a start-up race) is held, at most :data:`HOLD_PER_SENDER` per sender and
:data:`~pen_common.core.sources.MAX_SENDERS` senders, and delivered or dropped in order once the
sender is known.  :meth:`SenderGate.waiting` is what a node's readiness waits for: every expected
publisher of its inputs identified, so that in a run the graph starts only once every consumer
knows whom to accept.
"""

from __future__ import annotations

import collections
import math
import time
from collections.abc import Callable
from typing import Any

from pen_common.core.sources import MAX_SENDERS, Publisher, Senders, participant_of
from pen_common.ros import graph
from pen_common.ros.identified import IdentifiedTaker, Skipped, gid_hex, sequence_gaps

__all__ = ["SenderGate", "publishers_on", "HOLD_PER_SENDER", "UNKNOWN"]

#: the name rclpy gives an endpoint's node until DDS has told it
UNKNOWN = "_NODE_NAME_UNKNOWN_"
#: at most this many messages of a sender not yet known are held (a topic's QoS depth)
HOLD_PER_SENDER = 1000
#: while a sender is unknown, the DDS graph is asked again at most this often [s]
ASK_EVERY_S = 0.1


def _full_name(info) -> str:
    """``/ns/name`` of an endpoint's node ("" while DDS has not told it)."""
    if info.node_name.startswith(UNKNOWN):
        return ""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


def publishers_on(node, topic: str) -> list[Publisher]:
    """The publishers of ``topic`` as ``node``'s DDS graph names them now (none if the query fails)."""
    try:
        infos = node.get_publishers_info_by_topic(topic)
    except Exception:
        return []
    return [Publisher(_full_name(i), gid_hex(i.endpoint_gid)) for i in infos]


class SenderGate:
    """The identified subscriptions of one node (see the module docstring).

    Parameters
    ----------
    node : rclpy Node
        The node (its executor delivers the messages, its graph names the senders).
    refuse : callable
        ``refuse(topic, reason, sender, n)``: report ``n`` refused messages (the node's rate-limited warning).
    pause_after_take_s : float
        The taking thread's pause after a wake-up that took samples [s]
        (:class:`pen_common.ros.identified.IdentifiedTaker`); 0: none.
    """

    def __init__(self, node, refuse: Callable[..., None], pause_after_take_s: float = 0.0) -> None:
        self.node = node
        self.refuse = refuse
        self.senders = Senders({"/" + n for n in (*graph.NODES, graph.RECORDER)})
        self.taker = IdentifiedTaker(node, pause_after_take_s)
        self.expected: dict[str, frozenset[str]] = {}  # topic -> the nodes accepted on it
        self.held: dict[str, collections.deque] = {}  # gid -> messages waiting for the sender to be known
        self.held_dropped = 0
        self.entries: dict[str, Any] = {}  # topic -> its subscription of the taker
        #: whether :meth:`waiting` waits on a name two participants host (see there)
        self.wait_on_ambiguous = True
        self._asked = -math.inf

    def subscribe(
        self,
        msg_type,
        topic: str,
        qos,
        callback: Callable[[Any, str], None],
        raw: bool = False,
        foreign: Callable[[Any, str], None] | None = None,
        first: bool = False,
    ):
        """Subscribe; ``callback(msg, gid)`` gets the expected publishers' messages only.

        ``foreign(msg, gid)``: also hear the strangers' messages, every one (the recorder records
        them apart); without it they are counted, reported and never decoded again.  ``first``: delivered
        ahead of the samples still queued (:meth:`pen_common.ros.identified.IdentifiedTaker.subscribe`)."""
        expected = graph.expected_publishers(topic)
        self.expected[topic] = expected
        holder: list = []

        def on_message(msg, gid: str) -> None:
            self._on(topic, holder[0], msg, gid, callback, foreign)

        entry = self.taker.subscribe(
            msg_type,
            topic,
            qos,
            on_message,
            on_error=lambda reason: self.refuse(topic, reason, ""),
            raw=raw,
            first=first,
        )
        holder.append(entry)
        self.entries[topic] = entry
        return entry

    def sequence_gaps(self, topic: str) -> int:
        """Samples of ``topic``'s expected publishers that were published and never taken, by their sequence
        numbers (:func:`pen_common.ros.identified.sequence_gaps`)."""
        entry = self.entries.get(topic)
        if entry is None:
            return 0
        node_at, expected = self.senders.node_at, self.expected[topic]
        gids = {g for g in list(entry.sequence) if node_at.get(participant_of(g)) in expected}
        return sequence_gaps(entry.sequence, gids)

    # ------------------------------------------------------------ messages
    def _on(self, topic: str, entry, msg, gid: str, callback, foreign) -> None:
        if isinstance(msg, Skipped):  # counts of a stranger already judged: never held, never delivered
            self._foreign(topic, entry, gid, msg, foreign)
            return
        expected = self.expected[topic]
        ok = self.senders.accepts(gid, expected)
        if ok is None:
            self.ask()
            ok = self.senders.accepts(gid, expected)
        if ok is None:
            self._hold(gid, (topic, entry, msg, callback, foreign))
        elif ok:
            if gid in self.held:  # what came earlier from this sender goes first
                self._release()
            callback(msg, gid)
        else:
            self._foreign(topic, entry, gid, msg, foreign)

    def _foreign(self, topic: str, entry, gid: str, msg, hear) -> None:
        # a Skipped: that many samples of a stranger already known, counted by the taking thread
        n = int(msg) if isinstance(msg, Skipped) else 1
        who = self.senders.count_foreign(topic, gid, n)
        if hear is not None:
            hear(msg, gid)
            return
        entry.skip.add(participant_of(gid))  # never decoded again
        expected = ", ".join(sorted(self.expected[topic]))
        self.refuse(topic, f"not from the run's {expected}: ignored", who, n)

    def _hold(self, gid: str, item: tuple) -> None:
        queue = self.held.get(gid)
        if queue is None:
            if len(self.held) >= MAX_SENDERS:
                self.held_dropped += 1
                self.refuse(item[0], "from a sender not yet identified, beyond the senders held: dropped", gid)
                return
            queue = self.held[gid] = collections.deque()
        if len(queue) >= HOLD_PER_SENDER:
            self.held_dropped += 1
            self.refuse(item[0], f"from a sender not yet identified, beyond {HOLD_PER_SENDER} held: dropped", gid)
            return
        queue.append(item)

    def _release(self) -> None:
        """Deliver (or drop as a stranger's) the held messages of every sender now known, in order."""
        for gid in list(self.held):
            queue = self.held[gid]
            while queue:
                topic, entry, msg, callback, foreign = queue[0]
                ok = self.senders.accepts(gid, self.expected[topic])
                if ok is None:
                    break
                queue.popleft()
                if ok:
                    callback(msg, gid)
                else:
                    self._foreign(topic, entry, gid, msg, foreign)
            if not queue:
                del self.held[gid]

    # ------------------------------------------------------------ the graph
    def ask(self, force: bool = False) -> None:
        """Ask the DDS graph who publishes this node's inputs (at most every :data:`ASK_EVERY_S`)."""
        now = time.monotonic()
        if not force and now - self._asked < ASK_EVERY_S:
            return
        self._asked = now
        publishers = [p for topic in self.expected for p in publishers_on(self.node, topic)]
        self.senders.update(publishers)
        if self.held:
            self._release()

    def waiting(self) -> list[str]:
        """The inputs whose expected publisher is not identified yet, with why (empty: all are).

        With :attr:`wait_on_ambiguous` false (the recorder), a name two participants host is not waited
        for: waiting cannot resolve it, and the recorder must let the run start so that ``pen_sim``
        refuses to step with the fault naming them (its own rule for two ``/pen_controller``)."""
        out = []
        for topic, expected in self.expected.items():
            if not self.senders.identified(expected):
                self.ask()
                wanted = [n for n in expected if self.wait_on_ambiguous or n not in self.senders.ambiguous]
                out += [f"{topic} ({why})" for why in self.senders.not_identified(wanted)]
        return out

    def foreign_counts(self) -> dict[str, dict[str, int]]:
        """``{topic: {sender: messages ignored}}``."""
        return self.senders.foreign_counts()

    def destroy(self) -> None:
        self.taker.destroy()
