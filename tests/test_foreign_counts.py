"""A run's ``messages_foreign`` counts every stranger's message the recorder took, the ones it wrote to the
bag and the ones it only counted (pen_hand.ros.recorder.STRANGER_MESSAGES_WRITTEN): the bag's custom data
wins where it says more than the bag's stranger channels hold; a bag without it, or with a damaged one,
gives what its channels hold, or what the recorder's last state said."""

from __future__ import annotations

import json

import yaml

from pen_hand.ros.bag import FOREIGN_KEY, foreign_counts

IN_BAG = {"/clock": {"/flood (participant a)": 1000, "/flood (participant b)": 40}}


def _bag(tmp_path, custom: dict | None):
    info: dict = {"version": 9}
    if custom is not None:
        info["custom_data"] = custom
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}))
    return tmp_path


def test_the_recorder_s_counts_win_where_they_say_more_than_the_bag_holds(tmp_path):
    recorded = {
        "/clock": {"/flood (participant a)": 25_000, "/flood (participant b)": 40},
        "/joint_states": {"/flood (participant a)": 7},
    }
    got = foreign_counts(_bag(tmp_path, {FOREIGN_KEY: json.dumps(recorded)}), IN_BAG)
    assert got == recorded
    assert IN_BAG["/clock"]["/flood (participant a)"] == 1000  # the caller's counts are not changed


def test_a_bag_without_the_recorder_s_counts_gives_its_channels_counts(tmp_path):
    assert foreign_counts(_bag(tmp_path, None), IN_BAG) == IN_BAG
    assert foreign_counts(tmp_path / "no_such_bag", IN_BAG) == IN_BAG


def test_the_recorder_s_last_state_counts_when_it_did_not_close_the_bag(tmp_path):
    live = {"/clock": {"/flood (participant a)": 9_000}}
    got = foreign_counts(_bag(tmp_path, None), IN_BAG, live)
    assert got["/clock"] == {"/flood (participant a)": 9_000, "/flood (participant b)": 40}


def test_damaged_custom_data_is_ignored_never_raised(tmp_path):
    for bad in ("not json", json.dumps([1, 2]), json.dumps({"/clock": 5}), json.dumps({"/clock": {"x": "many"}})):
        assert foreign_counts(_bag(tmp_path, {FOREIGN_KEY: bad}), IN_BAG) == IN_BAG, bad
    # a metadata.yaml cut short, or whose custom data is not a mapping: as if there were none
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  custom_data: {a: [1,\n")
    assert foreign_counts(tmp_path, IN_BAG) == IN_BAG
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {"custom_data": [1]}}))
    assert foreign_counts(tmp_path, IN_BAG) == IN_BAG
