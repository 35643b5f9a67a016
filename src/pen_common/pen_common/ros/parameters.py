"""A node's configuration from its declared ROS parameters (the same rules as the YAML loader)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pen_common.core.params import Config, ConfigError, check_value, cross_check
from pen_common.core.schema import SCHEMA, SHARED, node_specs
from pen_common.ros import graph

__all__ = ["node_config"]


def node_config(node: str, values: Mapping[str, Any], source: str = "ROS parameters") -> Config:
    """The validated Config of one node from its parameter values.

    Parameters
    ----------
    node : str
        ``pen_sim``, ``pen_sensors``, ``pen_estimator``, ``pen_controller`` or ``pen_hand``.
    values : mapping
        Every parameter of :func:`pen_common.core.params.node_specs` (shared ones
        included) under its dotted ROS name.

    Raises
    ------
    ConfigError
        As :func:`pen_common.core.params.validate`: naming the parameter, its value
        and what is allowed.
    """
    section = graph.SECTION[node]
    sections: dict[str, dict[str, Any]] = {SHARED: {}, section: {}}
    for key, spec in node_specs(section).items():
        where = SHARED if key in SCHEMA[SHARED] else section
        if key not in values:
            raise ConfigError(f"{source}: missing parameter '{key}'; allowed: {spec.allowed()}")
        sections[where][key] = check_value(where, key, values[key], spec)
    cfg = Config(sections, source=source)
    cross_check(cfg)
    return cfg
