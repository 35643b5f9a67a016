"""The documented topic table is the graph's table, and the graph that runs is the table.

The table is written from ``pen_common.ros.graph.TOPICS`` (:func:`markdown_table`);
docs/reference/topics.md must hold exactly it.  And the session's real lockstep run
(``conftest.lockstep``) must show every row: the named publisher publishes
the topic in the live graph, every named subscriber node subscribes to it,
and the bag holds it with the declared message type.
"""

from pathlib import Path

import pytest

from pen_common.ros import graph

pytestmark = pytest.mark.integration

TOPICS_DOC = Path(__file__).resolve().parents[2] / "docs" / "reference" / "topics.md"


def documented_topic_table() -> str:
    """The table of docs/reference/topics.md whose header is the topic table's."""
    header = graph.markdown_table().splitlines()[0]
    lines = TOPICS_DOC.read_text().splitlines()
    assert lines.count(header) == 1, "docs/reference/topics.md must hold one topic table"
    start = lines.index(header)
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    return "\n".join(lines[start:end])


def test_documented_topic_table_is_the_graphs_table():
    assert documented_topic_table() == graph.markdown_table(), (
        "paste pen_common.ros.graph.markdown_table() into docs/reference/topics.md"
    )


def test_estimator_and_controller_are_declared_without_ground_truth():
    for node in (graph.ESTIMATOR, graph.CONTROLLER):
        subs = [t.name for t in graph.subscribed_by(node)]
        assert subs and not [t for t in subs if t.startswith("/sim")], (node, subs)


@pytest.mark.slow
def test_every_topic_of_the_table_is_published_by_its_named_publisher_with_its_type(lockstep):
    from rosbags.rosbag2 import Reader

    s = lockstep["summary"]
    assert lockstep["code"] == 0, lockstep["run"].output
    live = s["graph"]  # endpoints per node as the recorder saw them once the graph was connected
    with Reader(lockstep["out"] / "bag") as reader:
        bag_types = {c.topic: c.msgtype for c in reader.connections}
    for t in graph.TOPICS:
        assert t.name in live[t.publisher]["publications"], (t.name, t.publisher, live[t.publisher])
        for node in t.subscribers:
            if node in graph.NODES:  # the recorder (pen_hand) is checked by the bag below
                assert t.name in live[node]["subscriptions"], (t.name, node, live[node])
        assert bag_types.get(t.name) == t.type, (t.name, bag_types.get(t.name), t.type)
        expected = s["samples"] if t.per_sample else 1
        assert s["message_counts"][t.name] >= expected, (t.name, s["message_counts"][t.name])
    # and nothing besides the table (and ROS's own topics) is on the graph
    extra = set(bag_types) - {t.name for t in graph.TOPICS} - {n for n, _ in graph.INFRASTRUCTURE_TOPICS}
    assert not extra, extra
