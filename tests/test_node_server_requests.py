"""What the node server accepts from its socket (pen_hand.ros.node_server.refusal): every field of a
request is checked before anything is forked, and a malformed one is refused naming it."""

from __future__ import annotations

import copy
import os
import sys

import pytest

from pen_common.ros import graph
from pen_hand.ros.node_server import refusal
from pen_hand.ros.served_process import process_attributes


def _request() -> dict:
    """A request as served_process.start sends it, for this interpreter and environment."""
    return {
        "module": graph.MODULE[graph.ESTIMATOR],
        "argv": ["--ros-args"],
        "env": dict(os.environ),
        "cwd": os.getcwd(),
        "rt_priority": 0,
        "targets": [0, 1, 2],
        "attributes": process_attributes(),
        "executable": sys.executable,
        "prefix": sys.prefix,
    }


def test_a_well_formed_request_is_served():
    assert refusal(_request()) is None


@pytest.mark.parametrize(
    "path, value, needle",
    [
        (("module",), ["pen_estimator_node"], "module"),
        (("module",), "os", "module"),
        (("argv",), "--ros-args", "argv"),
        (("targets",), [-1], "targets"),
        (("attributes", "rlimits"), {"RLIMIT_NOFILE": [1, True]}, "rlimits"),
        (("attributes", "rlimits"), {"setrlimit": [1, 1]}, "rlimits"),
        (("attributes", "rlimits"), {"RLIMIT_NOFILE": [1]}, "rlimits"),
        (("attributes", "umask"), 0o7777, "umask"),
        (("attributes", "nice"), "0", "nice"),
        (("attributes", "affinity"), [0.5], "affinity"),
        (("attributes", "blocked_signals"), "all", "blocked_signals"),
        (("attributes", "ignored_signals"), [100000], "signals"),
        (("executable",), "/bin/sh", "runs"),
    ],
)
def test_a_malformed_field_is_refused_naming_it(path, value, needle):
    request = copy.deepcopy(_request())
    target = request
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    why = refusal(request)
    assert why is not None and needle in why, why


def test_a_missing_attribute_is_refused():
    request = _request()
    del request["attributes"]["blocked_signals"]
    assert "blocked_signals" in refusal(request)
