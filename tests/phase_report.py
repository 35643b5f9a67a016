"""A pytest plugin for tests/test_suite_phases.py: ``-p phase_report`` (``tests`` on ``PYTHONPATH``)
writes, to the JSON file ``$PHASE_REPORT``, the items a collection found before any
``pytest_collection_modifyitems`` ran (the whole suite), those it kept after (the phase), and each
item's marker names (what pytest's own ``-m`` matches on)."""

from __future__ import annotations

import json
import os

import pytest


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]):
    found = list(items)
    yield
    report = {
        "found": [item.nodeid for item in found],
        "kept": [item.nodeid for item in items],
        # read after every modifyitems hook ran, as pytest's own -m reads them
        "markers": {item.nodeid: sorted({m.name for m in item.iter_markers()}) for item in found},
    }
    with open(os.environ["PHASE_REPORT"], "w") as f:
        json.dump(report, f)
