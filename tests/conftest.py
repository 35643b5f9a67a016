"""The suite's two phases (``make test``; docs/guide.md, "Set-up").

Most tests may share the machine: ``make test`` runs them first on ``TEST_JOBS``
pytest-xdist workers (three on this 2-core machine kind), whole modules per worker
(``--dist loadscope``), so that a module's graph run is started once and both cores
stay busy while a graph test waits.
A test marked ``exclusive`` measures the machine's own pace or a wall-clock
window (a real-time run's pacing, a compile limit derived from timed imports,
late wake-ups, a bag's loss window); beside another worker it would skip or
measure the wrong thing, so the second phase runs those alone.
``--exclusive`` picks the phase; the default runs everything, as a plain
``pytest`` always did.

Each test process that may start a node graph runs a node server (:func:`node_server`), which the
graph runs of its tests have fork their node processes.
"""

from __future__ import annotations

import os
import warnings
from fnmatch import fnmatch
from pathlib import Path

import pytest

PHASES = ("include", "skip", "only")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--exclusive",
        choices=PHASES,
        default="include",
        help="tests marked exclusive (they measure the machine's pace): run them with the rest (include, "
        "the default), leave them out (skip: make test's parallel phase) or run only them (only: its second phase)",
    )


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """The second phase (``--exclusive=only``) does not import a test module whose text never names the
    marker: it holds no exclusive test, and importing the whole suite cost that phase about 3 s of its
    11 (its modules' imports: matplotlib, scipy, dask, the kernels).  A marker that reached a test some
    other way would be missed here: tests/test_suite_phases.py would fail (the phase would lack it)."""
    if config.getoption("--exclusive") != "only" or not any(
        fnmatch(collection_path.name, pattern) for pattern in config.getini("python_files")
    ):
        return None
    return True if "exclusive" not in collection_path.read_text(encoding="utf-8") else None


def _exclusive(item: pytest.Item) -> bool:
    return item.get_closest_marker("exclusive") is not None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    phase = config.getoption("--exclusive")
    if phase != "include":
        keep, drop = [], []
        for item in items:
            (keep if _exclusive(item) == (phase == "only") else drop).append(item)
        if drop:
            config.hook.pytest_deselected(items=drop)
            items[:] = keep
    # No order of our own: --dist loadscope hands out the modules with most tests first (xdist's default
    # reorder).  Modules with slow tests first (--no-loadscope-reorder and a sort here) put the graph
    # modules on every worker at once: 2 of its 3 runs had graph tests fail (a node blocked in Fast DDS's
    # teardown; a discovery that never completed), none of 3 in this order, and no gain in time that
    # the machine's noise lets one see (docs/results.md, "Set-up")


def _runs_graphs(items: list[pytest.Item]) -> bool:
    """Whether the session holds tests that start node graphs, the ``slow`` ones: only then is a node
    server worth its start (about 2 s of CPU per test process; the fast tier starts no graph)."""
    return any(item.get_closest_marker("slow") for item in items)


@pytest.fixture(scope="session", autouse=True)
def node_server(request: pytest.FixtureRequest):
    """One node server per test process (pen_hand.ros.node_server): the graph runs of the suite have it
    fork their node processes instead of starting fresh interpreters (about 3 s of CPU less per run).

    Set in the environment before the session, ``PEN_HAND_NODE_SERVER`` is left as it is (empty: no
    server, every node fresh); a server that cannot start is a warning, and every node starts fresh.  The tests that must prove the fresh start (``ros2 launch``'s command
    lines, a cold numba cache, the node processes started by hand) start their processes themselves or
    with an environment the server refuses; tests/integration/test_node_server.py proves the two give the same run.
    """
    from pen_hand.ros.served_process import NODE_SERVER_ENV, start_server

    if NODE_SERVER_ENV in os.environ or not _runs_graphs(request.session.items):
        yield os.environ.get(NODE_SERVER_ENV) or None
        return
    try:
        server = start_server()  # ready: imported and loaded; dies with this process
    except (OSError, RuntimeError) as exc:  # the suite still proves everything, each node started fresh
        warnings.warn(f"no node server for this test process ({exc}): every node starts fresh", stacklevel=1)
        yield None
        return
    os.environ[NODE_SERVER_ENV] = server.socket
    try:
        yield server.socket
    finally:
        os.environ.pop(NODE_SERVER_ENV, None)
        server.stop()
