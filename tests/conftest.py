"""The suite's two phases (``make test``; docs/guide.md, "Set-up").

Most tests may share the machine: ``make test`` runs them first on two
pytest-xdist workers, whole modules per worker (``--dist loadscope``), so
that a module's graph run is started once and the two cores are both used.
A test marked ``exclusive`` measures the machine's own pace or a wall-clock
window (a real-time run's pacing, a compile limit derived from timed imports,
late wake-ups, a bag's loss window); beside another worker it would skip or
measure the wrong thing, so the second phase runs those alone.
``--exclusive`` picks the phase; the default runs everything, as a plain
``pytest`` always did.
"""

from __future__ import annotations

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
    if hasattr(config, "workerinput"):
        # an xdist worker: modules holding slow tests first (stable, a module's tests kept together), so
        # that the last modules handed out are short and neither worker idles long at the end
        slow_modules = {item.nodeid.split("::")[0] for item in items if item.get_closest_marker("slow") is not None}
        items.sort(key=lambda item: item.nodeid.split("::")[0] not in slow_modules)
