"""The parameter schema, derived from the declarations (no rclpy).

Every parameter is declared once, as a typed field of a dataclass in
:mod:`pen_common.core.sections` with its unit, range, meaning, source and
live flag (:func:`pen_common.core.spec.param`).  This module derives from
them what the rest of the code reads: :data:`SCHEMA` (section -> dotted key
-> :class:`Spec`, the loader's checks), :func:`node_specs` (what a node
declares as ROS parameters) and docs/reference/parameters.md::

    python -m pen_common.core.schema --markdown > docs/reference/parameters.md

(``tests/test_param_declarations.py`` checks the file equals that output).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

from pen_common.core import sections
from pen_common.core.spec import (
    ACCELERATION_INSTANTS,
    APPROACH_MEMORIES,
    CONTROL_RATES,
    CONTROLLER_KINDS,
    FEEDBACK_READINGS,
    GAIN_UNITS,
    JITTER_KINDS,
    KIND_OF_TYPE,
    PLAYOUT_MODES,
    RESTICK_RULES,
    ConfigError,
    Spec,
    check_value,
)

__all__ = [
    "SHARED",
    "NODES",
    "JITTER_KINDS",
    "PLAYOUT_MODES",
    "CONTROLLER_KINDS",
    "ACCELERATION_INSTANTS",
    "APPROACH_MEMORIES",
    "RESTICK_RULES",
    "FEEDBACK_READINGS",
    "GAIN_UNITS",
    "CONTROL_RATES",
    "ConfigError",
    "Spec",
    "SCHEMA",
    "node_specs",
    "live_keys",
    "check_value",
    "markdown",
]

SHARED = "/**"
NODES = ("pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand")


def _kind(section: str, key: str, kind: Any) -> str:
    name = kind.__name__ if isinstance(kind, type) else str(kind)
    if name not in KIND_OF_TYPE:
        raise TypeError(f"parameter '{section}.{key}': type {name} is not one of {sorted(KIND_OF_TYPE)}")
    return KIND_OF_TYPE[name]


def _derive() -> dict[str, dict[str, Spec]]:
    out: dict[str, dict[str, Spec]] = {}
    for section, cls in sections.SECTION_CLASSES.items():
        out[section] = {
            key: dataclasses.replace(spec, kind=_kind(section, key, kind))
            for key, kind, spec in sections.declarations(cls)
        }
    return out


#: Every parameter of every section, derived from :mod:`pen_common.core.sections`.
#: Keys are the dotted ROS parameter names.
SCHEMA: dict[str, dict[str, Spec]] = _derive()


def node_specs(node: str) -> dict[str, Spec]:
    """Specs of every parameter a node declares (shared ones included)."""
    specs = dict(SCHEMA[SHARED])
    specs.update(SCHEMA[node])
    return specs


def live_keys(section: str) -> tuple[str, ...]:
    """The parameters of ``section`` a running node accepts (declared ``live=True``)."""
    return tuple(key for key, spec in SCHEMA[section].items() if spec.live)


#: the header of docs/reference/parameters.md
MARKDOWN_HEADER = """# Parameters

Generated from the declarations in `src/pen_common/pen_common/core/sections.py` by
`python -m pen_common.core.schema --markdown > docs/reference/parameters.md`; a test checks this file
equals that output.  The values are in `config/pen_hand.yaml`; `--set key=value` overrides one for a run.

Source tags: `[§x.y]`, `[eq x.y]`, `[Table 1]` the study; `[A-name]` an assumption of ours (docs/model.md,
"Assumptions"); `[A-calibrated]`, `[A-front]` a calibrated value.  *live*: a running node accepts a new value
(`ros2 param set`); every other parameter is read at start-up only (declared read-only, ROS refuses a set).

The parameter services are unauthenticated: without SROS2, any participant on the run's ROS domain can
set a live parameter, within its range (every live range is finite for that reason).
"""


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown() -> str:
    """docs/reference/parameters.md: one table of every parameter."""
    rows = [
        MARKDOWN_HEADER,
        "| name | node | type | unit | range | live | source | meaning |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for section, specs in SCHEMA.items():
        node = "every node (`/**`)" if section == SHARED else f"`{section}`"
        for key, spec in specs.items():
            name = key if section == SHARED else f"{section}.{key}"
            if spec.choices:
                rng = " / ".join(f"`{c}`" for c in spec.choices)
            elif spec.kind == "float_list":
                rng = "weights >= 0, sum > 0"
            else:
                rng = spec.range_text()
            rows.append(
                f"| `{name}` | {node} | {spec.kind} | {_cell(spec.unit)} | {_cell(rng)} | "
                f"{'live' if spec.live else ''} | {_cell(spec.source)} | {_cell(spec.doc)} |"
            )
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pen_common.core.schema", description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print docs/reference/parameters.md")
    args = parser.parse_args(argv)
    if not args.markdown:
        parser.print_help()
        return 2
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
