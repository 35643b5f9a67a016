"""The parameter files' loader (pen_common.core.param_file.StrictLoader) reads what ``yaml.SafeLoader``
reads, value for value and type for type, on libyaml's parser and on PyYAML's own, and refuses on both
what a parameter file never needs (aliases, deep nesting, a key twice)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest
import yaml

from pen_common.core import param_file

REPO = Path(__file__).resolve().parent.parent

#: scalars whose type YAML 1.1's resolver decides (the resolver is PyYAML's on both parsers)
TRICKY = """\
node:
  ros__parameters:
    small: 1e-5
    signed: -1.5e+3
    nan: .nan
    inf: -.inf
    hex: 0x1f
    octal: 017
    sexagesimal: 1:30
    yes_word: yes
    off_word: off
    tilde: ~
    empty:
    quoted: "0.5"
    single: 'it''s'
    folded: >
      two
      lines
    literal: |
      kept
    list: [1, 0.5, -2, "x"]
    block:
      - a
      - b: 1
    date: 2026-12-25
    unicode: "δ_r"
"""


def _typed(value):
    """A loaded tree with every scalar's type beside its repr (nan != nan; 1 == 1.0 == True)."""
    if isinstance(value, dict):
        return {repr(k): _typed(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_typed(v) for v in value]
    return (type(value).__name__, repr(value))


def _pure_python_module(monkeypatch):
    """param_file imported again with libyaml's parser hidden: the fallback a PyYAML without it takes."""
    monkeypatch.setitem(sys.modules, "yaml._yaml", None)
    fresh = importlib.reload(param_file)
    monkeypatch.undo()
    return fresh


@pytest.fixture(params=["libyaml", "pure-python"])
def loader(request, monkeypatch):
    if request.param == "libyaml":
        if not yaml.__with_libyaml__:
            pytest.skip("this PyYAML has no libyaml")
        assert param_file.READER[0].__name__ == "CParser"
        yield param_file.StrictLoader
        return
    fresh = _pure_python_module(monkeypatch)
    assert fresh.READER[0] is yaml.reader.Reader
    yield fresh.StrictLoader
    importlib.reload(param_file)  # back to the module every other test imported


@pytest.mark.parametrize("path", sorted(str(p.relative_to(REPO)) for p in (REPO / "config").rglob("*.yaml")))
def test_every_config_file_reads_as_safe_loader_reads_it(loader, path):
    text = (REPO / path).read_text(encoding="utf-8")
    assert _typed(yaml.load(text, Loader=loader)) == _typed(yaml.load(text, Loader=yaml.SafeLoader))


def test_scalars_are_typed_as_safe_loader_types_them(loader):
    got = yaml.load(TRICKY, Loader=loader)
    assert _typed(got) == _typed(yaml.load(TRICKY, Loader=yaml.SafeLoader))
    assert isinstance(got["node"]["ros__parameters"]["small"], str)  # YAML 1.1: no dot, no float


@pytest.mark.parametrize(
    "text, match",
    [
        ("a: &x 1\nb: *x\n", "aliases"),
        ("a: " + "[" * 40 + "]" * 40 + "\n", "nested deeper than"),
        ("a: 1\nb: 2\na: 3\n", r"key 'a' given twice in one mapping \(first on line 1\)"),
    ],
)
def test_what_a_parameter_file_never_needs_is_refused_on_either_parser(loader, text, match):
    with pytest.raises(yaml.YAMLError, match=match):
        yaml.load(text, Loader=loader)


def test_bad_yaml_is_an_error_of_the_parser(loader):
    with pytest.raises(yaml.YAMLError):
        yaml.load("a: [1, 2\nb: 3\n", Loader=loader)
