"""The stranger watch's rules (pen_hand.ros.strangers), on a stand-in for the recorder's graph queries.

The real graph is exercised in tests/integration/test_graph_inputs.py; here the race it can lose
on a busy machine (endpoints discovered, node name not yet) is played out step by step."""

from __future__ import annotations

from types import SimpleNamespace

from pen_common.ros import graph
from pen_hand.ros.strangers import UNKNOWN, StrangerWatch, participant_of


class Graph:
    """What rclpy's graph cache would answer: nodes by name and endpoints with their participant."""

    def __init__(self):
        self.nodes: list[tuple[str, str]] = []
        self.endpoints: list[SimpleNamespace] = []

    def add(self, prefix: int, name: str, *, named: bool = True) -> None:
        gid = [prefix] * 12 + [0, 0, 1, 3]
        if named:
            self.nodes.append((name, "/"))
        self.endpoints.append(
            SimpleNamespace(endpoint_gid=gid, node_name=name if named else UNKNOWN, node_namespace="/")
        )

    def get_node_names_and_namespaces(self):
        return list(self.nodes)

    def get_publishers_info_by_topic(self, topic):
        return list(self.endpoints) if topic == graph.COMMAND_TOPIC else []

    def get_subscriptions_info_by_topic(self, topic):
        return []


def _ours(g: Graph) -> None:
    for i, name in enumerate((*graph.NODES, graph.RECORDER)):
        g.add(i + 1, name)


def test_a_clean_graph_has_no_stranger():
    g, said = Graph(), []
    _ours(g)
    w = StrangerWatch(g, said.append)
    w.check()
    assert w.strangers() == [] and said == []


def test_a_named_stranger_is_named_once():
    g, said = Graph(), []
    _ours(g)
    g.add(99, "stranger")
    w = StrangerWatch(g, said.append)
    w.check()
    w.check()
    assert w.strangers() == ["/stranger"]
    assert len(said) == 1 and "/stranger" in said[0]


def test_an_unnamed_participant_counts_once_the_runs_own_are_named_and_takes_its_name_when_told():
    g, said = Graph(), []
    _ours(g)
    g.add(99, "stranger", named=False)  # endpoints known, name not yet
    w = StrangerWatch(g, said.append)
    w.check()
    assert w.strangers() == [f"[unnamed participant {participant_of([99] * 12)}]"]
    g.endpoints[-1].node_name = "stranger"  # the name arrives
    g.nodes.append(("stranger", "/"))
    w.check()
    assert w.strangers() == ["/stranger"]


def test_an_unnamed_participant_is_not_a_stranger_while_one_of_the_runs_nodes_is_unnamed():
    g = Graph()
    for i, name in enumerate(graph.NODES[:-1]):
        g.add(i + 1, name)
    g.add(50, graph.NODES[-1], named=False)  # could be the run's own controller, not yet named
    w = StrangerWatch(g, lambda _: None)
    w.check()
    assert w.strangers() == []


def test_a_failing_graph_query_reports_nothing_and_does_not_raise():
    class Broken(Graph):
        def get_node_names_and_namespaces(self):
            raise RuntimeError("graph cache gone")

        def get_publishers_info_by_topic(self, topic):
            raise RuntimeError("graph cache gone")

    w = StrangerWatch(Broken(), lambda _: None)
    w.check()
    assert w.strangers() == []


def test_a_second_node_with_one_of_the_run_s_names_is_reported():
    """A second /pen_controller (issue 11, item 2) on another participant: the one seen first is the run's."""
    g, said = Graph(), []
    _ours(g)
    w = StrangerWatch(g, said.append)
    w.check()
    g.add(77, graph.CONTROLLER)
    w.check()
    (second,) = w.strangers()
    assert second == f"/{graph.CONTROLLER} [second node of this name, participant {participant_of([77] * 12)}]"
    assert len(said) == 1 and "not of this run" in said[0]


def test_a_participant_listed_unnamed_then_by_name_is_one_stranger():
    """The summary's foreign_nodes once listed a stranger twice: unnamed while DDS had not told its name
    (seen in a loaded run, 2026-12-24), then by name.  A named stranger that left stays listed."""
    from pen_common.core.sources import UNNAMED, merge_strangers

    unnamed = UNNAMED.format("010f78fdab78a96b00000100")
    known, new = merge_strangers([], ["/ros2cli", unnamed])
    assert known == new == ["/ros2cli", unnamed]
    known, new = merge_strangers(known, ["/stranger"])  # named now; /ros2cli has left
    assert known == ["/ros2cli", "/stranger"] and new == ["/stranger"]
    assert merge_strangers(known, ["/stranger"]) == (known, [])
