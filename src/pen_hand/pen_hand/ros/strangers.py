"""Who is on the run's domain that is not of the run (issue 11): the ``foreign_nodes`` of ``summary.json``.

The domain is reserved for the run (:mod:`pen_hand.ros.domain`), so any other node on it is a
stranger (or the ros2 CLI). DDS tells a node's *name* late: the name travels on the ROS
discovery topic, while the endpoints travel on DDS's own discovery, and on a busy machine the
name can lag the endpoints by seconds (rclpy then names the endpoint's node
``_NODE_NAME_UNKNOWN_``). So strangers are found two ways:

* by name: every node the graph lists that is not one of :data:`graph.NODES` or the recorder;
* by participant: endpoints on the run's topics grouped by their DDS participant (the first 12
  bytes of the endpoint GID, the GUID prefix). Each of the run's processes is one participant
  (one rclpy context each), so once every node of the run has been seen named on its
  participant, any other participant whose endpoints are all still unnamed is not the run's:
  it is listed as ``[unnamed participant <prefix>]`` until its name arrives, and by its name after.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from pen_common.core.sources import UNNAMED
from pen_common.ros import graph

UNKNOWN = "_NODE_NAME_UNKNOWN_"
#: a DDS GUID prefix: the participant's part of an endpoint GID
PREFIX_BYTES = 12


def participant_of(gid: Iterable[int]) -> str:
    """The participant an endpoint belongs to, as hex (the GUID prefix of its GID)."""
    return "".join(f"{b:02x}" for b in list(gid)[:PREFIX_BYTES])


class StrangerWatch:
    """Collects the nodes and participants on the domain that are not the run's.

    Parameters
    ----------
    node
        The recorder (any rclpy node on the run's domain): its graph queries are used.
    say
        Where a warning goes, once per stranger.
    """

    def __init__(self, node, say: Callable[[str], None]) -> None:
        self.node = node
        self.say = say
        self.ours = {*graph.NODES, graph.RECORDER}
        self.named: set[str] = set()  # strangers by full name, "/ns/name"
        self.participant_names: dict[str, set[str]] = {}  # participant -> node names seen on it
        self._warned: set[str] = set()

    def check(self) -> None:
        """Query the graph once; never raises (a failed query reports nothing this time)."""
        try:
            names = self.node.get_node_names_and_namespaces()
        except Exception:
            names = []
        for name, ns in names:
            if name.startswith(UNKNOWN):
                continue
            if name not in self.ours or ns != "/":
                self.named.add(f"{ns.rstrip('/')}/{name}")
        for topic in graph.TOPIC:
            for query in (self.node.get_publishers_info_by_topic, self.node.get_subscriptions_info_by_topic):
                try:
                    infos = query(topic)
                except Exception:
                    continue
                for info in infos:
                    seen = self.participant_names.setdefault(participant_of(info.endpoint_gid), set())
                    if not info.node_name.startswith(UNKNOWN):
                        seen.add(
                            info.node_name if info.node_namespace == "/" else f"{info.node_namespace}/{info.node_name}"
                        )
        for who in self.strangers():
            if who not in self._warned:
                self._warned.add(who)
                self.say(
                    f"pen-hand: WARNING: node {who} is not of this run but on its ROS_DOMAIN_ID "
                    f"(foreign_nodes in summary.json)"
                )

    def unnamed(self) -> list[str]:
        """Participants with endpoints on the run's topics but no name yet, once the run's own are all named."""
        named_ours = {n for names in self.participant_names.values() for n in names if n in self.ours}
        if not set(graph.NODES) <= named_ours | {graph.RECORDER}:
            return []  # one of the run's own may be the unnamed one: say nothing
        return [UNNAMED.format(p) for p, names in self.participant_names.items() if not names]

    def seconds(self) -> list[str]:
        """A second node of one of the run's names on another participant (``[second ...]``): the
        participant first seen with the name is taken as the run's (the simulator obeys only the one
        it pinned at start-up, and reports the others itself: ``second_controllers``)."""
        first: dict[str, str] = {}
        out = []
        for participant, names in self.participant_names.items():
            for n in sorted(names & self.ours):
                if first.setdefault(n, participant) != participant:
                    out.append(f"/{n} [second node of this name, participant {participant}]")
        return sorted(out)

    def strangers(self) -> list[str]:
        """Every stranger so far: by name, the second nodes of a run's name, and the still-unnamed participants."""
        by_name = set(self.named)
        for names in self.participant_names.values():
            by_name |= {("/" + n if not n.startswith("/") else n) for n in names if n not in self.ours}
        return sorted(by_name) + self.seconds() + sorted(self.unnamed())
