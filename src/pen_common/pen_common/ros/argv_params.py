"""One parameter's value as a node's command line sets it, read before rcl is initialised (no rclpy).

A node process must decide some things before ``rclpy.init`` (which its start barrier holds back):
``pen_controller`` loads the predictive controller's numba kernel there, 1.2 s of CPU that the
study's controller never uses.  :func:`parameter_from_argv` reads the ``--ros-args`` of the command
line (``--params-file``, ``-p``, the ``__node`` and ``__ns`` remaps) as rcl resolves them, and
answers only when they leave no doubt; otherwise None, and the caller assumes the costly case.
``tests/test_argv_params.py`` checks every answer against rcl's own resolution.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import yaml

__all__ = ["parameter_from_argv"]

#: ROS arguments that take a value (rcl's ``arguments.h``); the value is never read as a flag
_VALUE_FLAGS = frozenset({"-r", "--remap", "-p", "--param", "--params-file", "-e", "--enclave", "--log-level"})
_VALUE_FLAGS |= {"--log-file-name", "--log-config-file"}


def _ros_args(argv: Sequence[str]) -> list[str]:
    """The tokens inside every ``--ros-args`` ... [``--``] section, in order."""
    out: list[str] = []
    inside = False
    for token in argv:
        if token == "--ros-args":
            inside = True
        elif token == "--" and inside:
            inside = False
        elif inside:
            out.append(token)
    return out


def _lookup(parameters: Any, name: str) -> tuple[bool, Any]:
    """(found, value) of the dotted ``name`` in a ``ros__parameters`` mapping, flat or nested."""
    if not isinstance(parameters, dict):
        return False, None
    if name in parameters:
        return True, parameters[name]
    head, dot, rest = name.partition(".")
    if dot and head in parameters:
        return _lookup(parameters[head], rest)
    return False, None


def parameter_from_argv(argv: Sequence[str], node: str, name: str) -> Any | None:
    """The value the command line ``argv`` gives the parameter ``name`` of the node ``node``, or None.

    Parameters
    ----------
    argv : sequence of str
        The process's command line (``sys.argv``), the ``--ros-args`` sections anywhere in it.
    node : str
        The node's default name; a ``-r __node:=NAME`` remap replaces it.
    name : str
        The parameter's dotted name (``kind``, ``reference.frequency``).

    Returns
    -------
    The value (as YAML reads it) when every ``-p name:=value`` and every entry of the ``--params-file``
    files that addresses this node (its full name, or ``/**``) and sets it agree.  None when nothing
    sets it (the node's declared default applies), when they disagree (rcl's precedence is not
    restated here: a ``-p`` loses to the node's own section of a file, for one), when a file cannot
    be read, or when an entry's node pattern has other wildcards or a remap or override names a node.
    """
    args = _ros_args(argv)
    namespace = "/"
    values: list[Any] = []
    files: list[str] = []
    i = 0
    while i < len(args):
        flag = args[i]
        value = args[i + 1] if i + 1 < len(args) else None
        i += 2 if flag in _VALUE_FLAGS else 1
        if value is None or flag not in _VALUE_FLAGS:
            continue
        if flag == "--params-file":
            files.append(value)
            continue
        target, assign, text = value.partition(":=")
        if not assign:
            continue
        if flag in ("-r", "--remap"):
            if ":" in target:
                return None
            if target in ("__node", "__name"):
                node = text
            elif target == "__ns":
                namespace = text
        elif flag in ("-p", "--param"):
            if ":" in target:
                return None
            if target == name:
                try:
                    values.append(yaml.safe_load(text))
                except yaml.YAMLError:
                    return None
    full = namespace.rstrip("/") + "/" + node
    for path in files:
        try:
            with open(path, encoding="utf-8") as f:
                content = yaml.safe_load(f)
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            return None
        if not isinstance(content, dict):
            return None
        for key, entry in content.items():
            key = str(key)
            if key in ("/**", "**") or "/" + key.lstrip("/") == full:
                found, value = _lookup(entry.get("ros__parameters") if isinstance(entry, dict) else None, name)
                if found:
                    values.append(value)
            elif "*" in key:
                return None
    if not values or any(v != values[0] for v in values):
        return None
    return values[0]
