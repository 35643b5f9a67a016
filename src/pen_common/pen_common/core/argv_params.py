"""A choice parameter's value as a node's command line sets it, read before rcl starts (no rclpy).

A node process must decide some things before ``rclpy.init`` (which its start barrier holds back):
``pen_controller`` loads the predictive controller's numba kernel there, 1.2 s of CPU (numba's
import and the model's load, in a node started alone) that the study's controller never uses.
:func:`choice_from_argv` reads the ``--ros-args`` of the command line (``--params-file``, ``-p``,
the ``__node`` and ``__ns`` remaps) and answers only when every place that sets the parameter for
this node agrees; whatever it does not restate of rcl's reading (nested node keys, node patterns,
node-prefixed rules, a file rcl would read otherwise) makes the answer None, and the caller
assumes the costly case.  ``tests/test_argv_params.py`` checks the answers against rcl's own
resolution of the same command lines.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from pen_common.core.param_file import StrictLoader, read_config_text
from pen_common.core.params import flatten_parameters
from pen_common.core.spec import ConfigError

__all__ = ["choice_from_argv"]

#: ROS arguments that take a value (rcl's ``arguments.h``); the value is never read as a flag
_VALUE_FLAGS = frozenset(
    {"-r", "--remap", "-p", "--param", "--params-file", "-e", "--enclave", "--log-level", "--log-file-name"}
    | {"--log-config-file"}
)


#: a choice's spelling (``study``, ``lockstep``): what YAML and rcl read alike, as the same string
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: names that YAML 1.1 or rcl's parser read as a bool, a null or a number
_NOT_STRINGS = frozenset({"y", "n", "yes", "no", "on", "off", "true", "false", "null", "nan", "inf", "infinity"})


def _choice(value: Any) -> str:
    """``value`` if it is a name both readers give as this string, else :class:`_Unsure`."""
    if not (isinstance(value, str) and _NAME.fullmatch(value) and value.lower() not in _NOT_STRINGS):
        raise _Unsure
    return value


class _Unsure(Exception):
    """Something rcl may read otherwise than this module would: no answer."""


def _ros_args(argv: Sequence[str]) -> list[str]:
    """The tokens inside every ``--ros-args`` ... [``--``] section, in order.

    rcl still reads a ``name:=value`` outside them as a remap (deprecated, with a warning): one
    there is :class:`_Unsure`."""
    out: list[str] = []
    inside = False
    for token in argv:
        if token == "--ros-args":
            inside = True
        elif token == "--" and inside:
            inside = False
        elif inside:
            out.append(token)
        elif ":=" in token:
            raise _Unsure
    return out


def _file_values(path: str, full_name: str, name: str) -> list[str]:
    """The values one parameter file gives ``name`` for the node ``full_name`` (``/ns/node``)."""
    try:
        # the loader's own reading (size, type, text) and YAML (a key twice: rcl merges, YAML keeps one)
        content = yaml.load(read_config_text(Path(path), "parameter file"), Loader=StrictLoader)
    except (ConfigError, yaml.YAMLError) as exc:
        raise _Unsure from exc
    if not isinstance(content, dict):
        raise _Unsure
    values = []
    for key, entry in content.items():
        key = str(key)
        if not (isinstance(entry, dict) and list(entry) == ["ros__parameters"]):
            raise _Unsure  # nested node keys (``/**: {node: {ros__parameters: ...}}``) and the like
        if key in ("/**", "**") or "/" + key.lstrip("/") == full_name:
            parameters = entry["ros__parameters"]
            if not isinstance(parameters, dict):
                raise _Unsure
            try:
                flat = flatten_parameters(parameters)
            except ConfigError as exc:  # flat and nested spellings of one name: rcl's order decides
                raise _Unsure from exc
            if name in flat:
                values.append(_choice(flat[name]))
        elif "*" in key:
            raise _Unsure
    return values


def choice_from_argv(argv: Sequence[str], node: str, name: str) -> str | None:
    """The name the command line ``argv`` gives the choice parameter ``name`` of ``node``, or None.

    Parameters
    ----------
    argv : sequence of str
        The process's command line (``sys.argv``), the ``--ros-args`` sections anywhere in it.
    node : str
        The node's name in its code; the first ``-r __node:=NAME`` replaces it, as in rcl.
    name : str
        The parameter's dotted name (``kind``, ``reference.frequency``).

    Returns
    -------
    str or None
        The value when every ``-p name:=value`` and every entry of the ``--params-file`` files
        that addresses this node (its full name, or ``/**``) and sets it agree, and it is a plain
        name (letters, digits, ``_``; not one YAML or rcl reads as a bool, null or number).  None
        when nothing sets it (the node's declared default applies), when they disagree (rcl's
        precedence, by file and entry order, is not restated here), when a value is anything
        else, when a file cannot be read or has a key twice, nested node keys or a node pattern
        other than ``/**``, or when a remap or override names a node, or an argument outside
        ``--ros-args`` is a remap (rcl's deprecated form).
    """
    namespace: str | None = None
    renamed: str | None = None
    values: list[str] = []
    files: list[str] = []
    i = 0
    try:
        args = _ros_args(argv)
        while i < len(args):
            flag = args[i]
            if flag not in _VALUE_FLAGS:
                i += 1
                continue
            if i + 1 >= len(args):
                raise _Unsure  # a flag without its value: rcl refuses the command line
            value = args[i + 1]
            i += 2
            if flag == "--params-file":
                files.append(value)
                continue
            target, assign, text = value.partition(":=")
            if not assign or ":" in target:
                if flag in ("-r", "--remap", "-p", "--param"):
                    raise _Unsure  # malformed, or addressed to a node by name
                continue
            if flag in ("-r", "--remap"):
                # rcl applies the first rule that matches
                if target in ("__node", "__name") and renamed is None:
                    renamed = text
                elif target == "__ns" and namespace is None:
                    namespace = text
            elif flag in ("-p", "--param") and target == name:
                values.append(_choice(text))
        full_name = (namespace or "/").rstrip("/") + "/" + (renamed or node)
        for path in files:
            values += _file_values(path, full_name, name)
    except _Unsure:
        return None
    if not values or any(v != values[0] for v in values):
        return None
    return values[0]
