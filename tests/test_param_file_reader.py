"""The parameter files' loader (pen_common.core.param_file.StrictLoader) reads what ``yaml.SafeLoader``
reads, value for value and type for type, on libyaml's parser and on PyYAML's own, and refuses on both
what a parameter file never needs (aliases, deep nesting, a key twice)."""

from __future__ import annotations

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


@pytest.fixture(params=["libyaml", "pure-python"])
def loader(request):
    if request.param == "pure-python":
        return param_file.PythonStrictLoader
    if not yaml.__with_libyaml__:
        pytest.skip("this PyYAML has no libyaml")
    assert "CParser" in [c.__name__ for c in param_file.StrictLoader.__mro__]
    return param_file.StrictLoader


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


class _Text(str):
    pass


def test_a_text_python_keeps_undecodable_bytes_in_is_refused_as_safe_loader_refuses_it(loader):
    # a command line's bytes that are not UTF-8 reach Python as lone surrogates (--set x=$'\xff')
    with pytest.raises(yaml.reader.ReaderError, match="special characters are not allowed"):
        yaml.load("a: \udcff", Loader=loader)
    assert yaml.load(_Text("a: [1, 2]"), Loader=loader) == {"a": [1, 2]}  # a str subclass is a str
