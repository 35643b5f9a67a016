"""The README's topic table is the graph's table (pen_common.ros.graph.TOPICS)."""
from pathlib import Path

from pen_common.ros import graph


def test_readme_topic_table_matches_the_graph():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert graph.markdown_table() in readme


def test_every_node_subscribes_only_to_published_topics():
    published = {t.name for t in graph.TOPICS}
    for node in graph.NODES + (graph.RECORDER,):
        for t in graph.subscribed_by(node):
            assert t.name in published and t.publisher != node
    for node in (graph.ESTIMATOR, graph.CONTROLLER):
        assert not [t.name for t in graph.subscribed_by(node) if t.name.startswith("/sim")]
