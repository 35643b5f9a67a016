"""`pen-hand sweep --graph`: a sweep point through the real ROS 2 node graph (no mocks),
set beside the same point in-process."""

import pytest

from pen_common.core.params import load_config
from pen_hand.core.experiments.sweep import SweepSpec, run_sweep
from pen_hand.ros.graph_point import graph_point


@pytest.mark.integration
@pytest.mark.slow
def test_graph_point_matches_the_in_process_point(tmp_path):
    cfg = load_config()
    spec = dict(omegas=(19.0,), duration=0.5)
    graph = run_sweep(
        SweepSpec(runner="graph", **spec), cfg, tmp_path / "graph", jobs=2, plot=False, point_fn=graph_point
    )
    local = run_sweep(SweepSpec(**spec), cfg, tmp_path / "local", jobs=1, plot=False)
    g, loc = graph.rows[0], local.rows[0]
    assert g["runner"] == "graph" and loc["runner"] == "inprocess"
    assert g["pen_lost"] == loc["pen_lost"]
    # the graph's figures come from the 100 Hz truth topics, the in-process ones from the
    # 1 kHz record: the same run, sampled more coarsely (max over fewer samples <= max)
    assert g["q_max"] == pytest.approx(loc["q_max"], rel=0.02)
    assert g["theta_max"] == pytest.approx(loc["theta_max"], rel=0.02)
    # a graph folder is another experiment than an in-process one
    from pen_hand.core.experiments.sweep import SweepError

    with pytest.raises(SweepError, match="runner"):
        run_sweep(SweepSpec(**spec), cfg, tmp_path / "graph", jobs=1, plot=False)
