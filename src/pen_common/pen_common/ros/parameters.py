"""A node's configuration from its declared ROS parameters (the loader's builder, on the node's sections)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pen_common.core.params import Config, build_config
from pen_common.core.schema import SCHEMA, SHARED
from pen_common.ros import graph

__all__ = ["node_config"]


def node_config(node: str, values: Mapping[str, Any], source: str = "ROS parameters") -> Config:
    """The validated Config of one node from its parameter values.

    Parameters
    ----------
    node : str
        ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` or ``pen_hand``.
    values : mapping
        Every parameter of :func:`pen_common.core.schema.node_specs` (shared ones
        included) under its dotted ROS name.

    Raises
    ------
    ConfigError
        As :func:`pen_common.core.params.build_config`, which it calls on the shared
        section and the node's: naming the parameter, its value and what is allowed.
    """
    section = graph.SECTION[node]
    sections: dict[str, dict[str, Any]] = {SHARED: {}, section: {}}
    for key, value in values.items():
        sections[SHARED if key in SCHEMA[SHARED] else section][key] = value
    return build_config(sections, source=source, only=(SHARED, section))
