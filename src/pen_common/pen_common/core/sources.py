"""Whose commands the simulator obeys: the publisher it expects, by its DDS GID (issue 11, item 2).

Plain data in, decisions out (no rclpy): the simulator's node feeds it the publishers the DDS
graph names on the stamped command topic (``Node.get_publishers_info_by_topic``) and the GID
of every command it receives (:mod:`pen_common.ros.identified`).

A DDS endpoint GID is the participant's GUID prefix (12 bytes) and the endpoint's entity id
(4 bytes).  Each of the run's processes is one participant.  At start-up the simulator *pins*
the one participant that hosts a node named ``/pen_controller`` publishing the commands; from
then on only that participant's publishers named ``/pen_controller`` are obeyed.  Anything
else (a stranger's valid command stamped for the current sample included) is counted by
publisher and ignored.  A node named ``/pen_controller`` on another participant is a second
one: reported, never obeyed; two of them at start-up leave nothing to pin (refused).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection, Iterable
from dataclasses import dataclass

__all__ = [
    "Publisher",
    "CommandSources",
    "Senders",
    "participant_of",
    "PREFIX_HEX",
    "MAX_SENDERS",
    "sender_slot",
    "UNNAMED",
    "UNNAMED_PREFIX",
    "merge_strangers",
]

#: the participant's part of an endpoint GID (the GUID prefix: 12 bytes), in hex digits
PREFIX_HEX = 24


def participant_of(gid: str) -> str:
    """The participant (GUID prefix, hex) of an endpoint GID given as hex."""
    return gid[:PREFIX_HEX]


@dataclass(frozen=True)
class Publisher:
    """One publisher the graph names: its node's full name (``/ns/name``) and its GID (hex)."""

    node: str
    gid: str

    @property
    def participant(self) -> str:
        return participant_of(self.gid)


class CommandSources:
    """The expected publisher of the commands, and the count of everyone else's.

    Parameters
    ----------
    expected : str
        Full name of the node whose commands are obeyed (``/pen_controller``).
    """

    def __init__(self, expected: str) -> None:
        self.expected = expected
        self.pinned: str | None = None  # the participant of the expected node, once pinned
        self.accepted: set[str] = set()  # its publishers' GIDs
        self.foreign: Counter[str] = Counter()  # ignored commands per publisher ("name (gid)")
        self.names: dict[str, str] = {}  # gid -> node name, as the graph last said
        self.second: set[str] = set()  # other participants hosting a node named `expected`

    # ------------------------------------------------------------ the graph
    def candidates(self, publishers: Iterable[Publisher]) -> list[str]:
        """Participants that host a publisher named :attr:`expected` (sorted)."""
        return sorted({p.participant for p in publishers if p.node == self.expected})

    def pin(self, publishers: Iterable[Publisher]) -> str | None:
        """Pin the expected node's participant; returns why not (None: pinned).

        Not pinned while no publisher is named :attr:`expected` yet (DDS may tell a node's name
        after its endpoints), nor while two participants host one (which is the run's cannot be
        told: the caller refuses to step)."""
        publishers = list(publishers)
        found = self.candidates(publishers)
        if not found:
            return f"no publisher named {self.expected} yet"
        if len(found) > 1:
            self.second = set(found)
            return f"{len(found)} nodes named {self.expected} publish the commands (participants {', '.join(found)})"
        self.pinned = found[0]
        self.update(publishers)
        return None

    def update(self, publishers: Iterable[Publisher]) -> None:
        """Take in what the graph says now: the pinned participant's publishers, and any second node."""
        for p in publishers:
            self.names[p.gid] = p.node
            if p.node != self.expected:
                continue
            if p.participant == self.pinned:
                self.accepted.add(p.gid)
            elif self.pinned is not None:
                self.second.add(p.participant)

    # ------------------------------------------------------------ a command
    def obeys(self, gid: str) -> bool | None:
        """True: the expected publisher's; False: anyone else's; None: ask the graph again first
        (a new publisher of the pinned participant, not yet named)."""
        if gid in self.accepted:
            return True
        if self.pinned is not None and participant_of(gid) == self.pinned and gid not in self.names:
            return None
        return False

    def describe(self, gid: str) -> str:
        """Publisher ``gid`` as reported: the node the graph last named for it, and the GID."""
        return f"{self.names.get(gid) or '[not named by the graph]'} (gid {gid})"

    def count_foreign(self, gid: str) -> str:
        """Count one ignored command of publisher ``gid``; returns the publisher as reported."""
        who = self.describe(gid)
        self.foreign[who] += 1
        return who

    @property
    def commands_foreign(self) -> int:
        return sum(self.foreign.values())

    def second_nodes(self) -> list[str]:
        """The other participants hosting a node named :attr:`expected`, as reported."""
        return [f"{self.expected} [participant {p}]" for p in sorted(self.second - {self.pinned})]


#: how a participant whose node DDS has not named yet is listed (as pen_hand.ros.strangers does)
UNNAMED = "[unnamed participant {}]"
#: what every such label starts with
UNNAMED_PREFIX = UNNAMED.split("{", 1)[0]


def merge_strangers(known: list[str], current: list[str]) -> tuple[list[str], list[str]]:
    """``known`` strangers (everyone listed so far, in order) with the ``current`` list: (all, new ones).

    A stranger stays once listed (it may have left), except an unnamed participant: it is listed by its
    name once DDS has told it, the same stranger, so its unnamed label goes when the current list drops it.
    ``current`` is the recorder's list (:class:`pen_hand.ros.strangers.StrangerWatch`), which is cumulative
    and drops such a label only then (not :func:`strangers`, a snapshot that also drops one that left)."""
    kept = [w for w in known if not w.startswith(UNNAMED_PREFIX) or w in current]
    new = [w for w in current if w not in kept]
    return kept + new, new


def strangers(
    node_names: Iterable[str],
    endpoints: Iterable[Publisher],
    ours: Iterable[str],
    named_first: Iterable[str] | None = None,
) -> list[str]:
    """Who is on the domain that is not the run's: nodes by full name not in ``ours``, and participants
    with endpoints but no named node yet (listed only once every node of ``named_first``, default
    ``ours``, is named: until then an unnamed one may be the run's own).

    ``node_names``: full names (``/ns/name``) the graph lists; names DDS has not told yet are left
    out by the caller. ``endpoints``: endpoints on the run's topics, ``node`` empty while unnamed.
    """
    ours = set(ours)
    first = ours if named_first is None else set(named_first)
    named = set(node_names)
    by_participant: dict[str, set[str]] = {}
    for e in endpoints:
        seen = by_participant.setdefault(e.participant, set())
        if e.node:
            seen.add(e.node)
            named.add(e.node)
    out = sorted(n for n in named if n not in ours)
    if first <= named:
        out += sorted(UNNAMED.format(p) for p, names in by_participant.items() if not names)
    return out


#: at most this many senders are told apart per topic (a stranger may open any number of publishers);
#: the rest are counted together as :data:`OTHER_SENDERS`
MAX_SENDERS = 32
OTHER_SENDERS = "[other senders]"


def sender_slot(who: str, known: Collection[str]) -> str:
    """Where a sender is counted among the ``known`` ones of a topic: ``who`` itself while fewer than
    :data:`MAX_SENDERS` are told apart (or it is one of them), :data:`OTHER_SENDERS` beyond."""
    return who if who in known or len(known) < MAX_SENDERS else OTHER_SENDERS


class Senders:
    """Whose messages a consumer accepts on each topic: the participant of the node the topic table
    names as its publisher, pinned by name from the DDS graph (each of the run's processes is one
    participant); everyone else's are counted per topic and sender and never used.

    Plain data: the node feeds it what the graph names (:meth:`update`) and asks, per message,
    :meth:`accepts` with the GID (hex) the message came with.

    A node name is pinned once exactly one participant hosts it; while two do, neither is
    (:attr:`ambiguous`: which is the run's cannot be told), and a later one is a second node
    (:attr:`second`), never accepted.

    Parameters
    ----------
    ours : iterable of str
        Full names (``/pen_sim``, ...) of the run's nodes.
    """

    def __init__(self, ours: Iterable[str]) -> None:
        self.ours = set(ours)
        self.pinned: dict[str, str] = {}  # node full name -> its participant
        self.node_at: dict[str, str] = {}  # participant -> the run's node pinned to it
        self.names: dict[str, str] = {}  # participant -> the node name the graph last gave it
        self.ambiguous: dict[str, list[str]] = {}  # node name -> the participants hosting it, unpinned
        self.second: set[tuple[str, str]] = set()  # (node name, participant) of a second node of a run's name
        self.foreign: dict[str, Counter[str]] = {}  # topic -> ignored messages per sender

    def update(self, publishers: Iterable[Publisher]) -> bool:
        """Take in what the graph names now; True when a node was pinned by this call."""
        hosts: dict[str, set[str]] = {}
        for p in publishers:
            if p.node:
                self.names[p.participant] = p.node
                if p.node in self.ours:
                    hosts.setdefault(p.node, set()).add(p.participant)
        pinned = False
        for name, parts in hosts.items():
            if name in self.pinned:
                self.second |= {(name, q) for q in parts if q != self.pinned[name]}
            elif len(parts) == 1 and name not in self.ambiguous:
                (part,) = parts
                if part in self.node_at:  # the participant is another of the run's nodes: not this one
                    continue
                self.pinned[name] = part
                self.node_at[part] = name
                pinned = True
            else:
                self.ambiguous[name] = sorted(parts | set(self.ambiguous.get(name, ())))
        return pinned

    def identified(self, expected: Iterable[str]) -> bool:
        """Every node of ``expected`` pinned."""
        return all(n in self.pinned for n in expected)

    def accepts(self, gid: str, expected: Iterable[str]) -> bool | None:
        """True: a message of one of the ``expected`` nodes; False: anyone else's; None: not known
        yet (an expected node is not pinned and the sender's participant is not one of the run's)."""
        part = participant_of(gid)
        node = self.node_at.get(part)
        if node is not None:
            return node in expected
        expected = tuple(expected)
        if self.identified(expected):
            return False  # every expected participant is known: this is not one of them
        name = self.names.get(part)
        if name and name not in self.ours:
            return False  # the graph names it, and not as one of the run's nodes
        return None

    def describe(self, gid: str) -> str:
        """A sender as reported: the node the graph names for its participant, and the participant."""
        part = participant_of(gid)
        return f"{self.names.get(part) or '[not named by the graph]'} (participant {part})"

    def count_foreign(self, topic: str, gid: str, n: int = 1) -> str:
        """Count ``n`` ignored messages of ``topic`` from ``gid``; returns the sender as counted."""
        counts = self.foreign.setdefault(topic, Counter())
        who = sender_slot(self.describe(gid), counts)
        counts[who] += n
        return who

    def foreign_counts(self) -> dict[str, dict[str, int]]:
        """``{topic: {sender: messages ignored}}``."""
        return {t: dict(c) for t, c in self.foreign.items() if c}

    def not_identified(self, expected: Iterable[str]) -> list[str]:
        """Why the ``expected`` nodes are not all pinned yet (empty when they are)."""
        out = []
        for n in expected:
            if n in self.pinned:
                continue
            if n in self.ambiguous:
                out.append(
                    f"{len(self.ambiguous[n])} participants host a node named {n}: which is the run's is unknown"
                )
            else:
                out.append(f"{n} not yet named by the DDS graph")
        return out
