"""Whose commands the simulator obeys (issue 11, item 2): pen_common.core.sources, step by step.

The graph side (real processes, a stranger on the run's domain) is
tests/integration/test_graph_strangers.py."""

from __future__ import annotations

from pen_common.core.sources import CommandSources, Publisher, participant_of, strangers

OURS = "010f78fd0001000100000000"  # the run's pen_controller participant (GUID prefix)
THEIRS = "010f78fd0002000200000000"


def gid(prefix: str, entity: str = "00001403") -> str:
    return prefix + entity


def test_the_participant_is_the_guid_prefix():
    assert participant_of(gid(OURS)) == OURS


def test_nothing_is_pinned_until_the_controller_is_named():
    s = CommandSources("/pen_controller")
    assert s.pin([Publisher("", gid(OURS))]) == "no publisher named /pen_controller yet"
    assert s.pinned is None and s.obeys(gid(OURS)) is False


def test_only_the_pinned_controller_is_obeyed_and_everyone_else_is_counted():
    s = CommandSources("/pen_controller")
    assert s.pin([Publisher("/pen_controller", gid(OURS)), Publisher("/stranger", gid(THEIRS))]) is None
    assert s.pinned == OURS
    assert s.obeys(gid(OURS)) is True
    assert s.obeys(gid(THEIRS)) is False
    assert s.count_foreign(gid(THEIRS)) == f"/stranger (gid {gid(THEIRS)})"
    s.count_foreign(gid(THEIRS))
    assert s.obeys("ff" * 16) is False  # a publisher the graph never named
    s.count_foreign("ff" * 16)
    assert s.commands_foreign == 3 and s.foreign[f"[not named by the graph] (gid {'ff' * 16})"] == 1
    assert s.second_nodes() == []


def test_a_new_publisher_of_the_pinned_participant_is_looked_up_first():
    s = CommandSources("/pen_controller")
    s.pin([Publisher("/pen_controller", gid(OURS))])
    new = gid(OURS, "00001503")
    assert s.obeys(new) is None  # ask the graph again
    s.update([Publisher("/pen_controller", gid(OURS)), Publisher("/pen_controller", new)])
    assert s.obeys(new) is True
    other = gid(OURS, "00001603")
    s.update([Publisher("/not_the_controller", other)])
    assert s.obeys(other) is False  # same process, another node's publisher: not the controller's


def test_a_second_pen_controller_is_never_obeyed_and_is_reported():
    s = CommandSources("/pen_controller")
    s.pin([Publisher("/pen_controller", gid(OURS))])
    s.update([Publisher("/pen_controller", gid(OURS)), Publisher("/pen_controller", gid(THEIRS))])
    assert s.obeys(gid(THEIRS)) is False
    assert s.second_nodes() == [f"/pen_controller [participant {THEIRS}]"]


def test_two_pen_controllers_at_start_up_pin_nothing():
    s = CommandSources("/pen_controller")
    why = s.pin([Publisher("/pen_controller", gid(OURS)), Publisher("/pen_controller", gid(THEIRS))])
    assert why is not None and why.startswith("2 nodes named /pen_controller") and OURS in why and THEIRS in why
    assert s.pinned is None and s.obeys(gid(OURS)) is False


def test_strangers_by_name_and_unnamed_participants_once_the_run_is_named():
    ours = {"/pen_sim", "/pen_controller"}
    eps = [Publisher("/pen_sim", gid("aa" * 12)), Publisher("/pen_controller", gid(OURS)), Publisher("", gid(THEIRS))]
    assert strangers(["/pen_sim", "/pen_controller", "/_ros2cli_42"], eps, ours) == [
        "/_ros2cli_42",
        f"[unnamed participant {THEIRS}]",
    ]
    # while one of the run's own is not yet named, an unnamed participant may be it: not listed
    eps[1] = Publisher("", gid(OURS))
    assert strangers(["/pen_sim"], eps, ours) == []
    assert strangers(["/pen_sim", "/pen_controller"], [], ours) == []
    # named_first: only these must be named before unnamed participants count (a run without a recorder)
    assert strangers(["/pen_sim"], [Publisher("", gid(THEIRS))], ours | {"/pen_hand"}, named_first={"/pen_sim"}) == [
        f"[unnamed participant {THEIRS}]"
    ]


def test_allow_foreign_comes_from_the_environment_and_reaches_pen_sim_only(monkeypatch, tmp_path):
    """``$PEN_HAND_ALLOW_FOREIGN`` (issue 11, item 3): unset or 0, pen-hand run passes pen_sim
    ``allow_foreign:=false`` (refuse a stranger at start-up), 1 ``true``; a bad value is refused."""
    import pytest

    from pen_common.core.params import ConfigError, load_config
    from pen_common.ros import graph
    from pen_hand.ros import processes
    from pen_hand.ros.orchestrator import run_graph

    cfg = tmp_path / "config.yaml"
    monkeypatch.delenv(processes.ALLOW_FOREIGN_ENV, raising=False)
    assert not processes.allow_foreign()
    assert "allow_foreign:=false" in processes.node_command(graph.SIM, cfg, False, 1.0)
    for yes in ("1", "true", "YES"):
        monkeypatch.setenv(processes.ALLOW_FOREIGN_ENV, yes)
        assert processes.allow_foreign()
    assert "allow_foreign:=true" in processes.node_command(graph.SIM, cfg, False, 1.0)
    assert not any(a.startswith("allow_foreign") for a in processes.node_command(graph.CONTROLLER, cfg, False, 1.0))
    monkeypatch.setenv(processes.ALLOW_FOREIGN_ENV, "0")
    assert not processes.allow_foreign()
    monkeypatch.setenv(processes.ALLOW_FOREIGN_ENV, "maybe")
    with pytest.raises(ConfigError, match="PEN_HAND_ALLOW_FOREIGN"):  # before any process or folder
        run_graph(load_config(), duration=1.0, out=tmp_path / "never", quiet=True)
    assert not (tmp_path / "never").exists()
