"""One declaration per parameter: the typed field's metadata is what the schema, the nodes'
descriptors and docs/reference/parameters.md say; and the loader refuses what would fail late
(a huge integer, deep nesting, a key given twice, a step so small a run would last hours)."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest
from cli_checks import one_line_exit_2

from pen_common.core import schema
from pen_common.core import sections as S
from pen_common.core.params import DEFAULT_CONFIG, MAX_YAML_DEPTH, ConfigError, load_config
from pen_common.core.schema import SCHEMA, SHARED, live_keys
from pen_common.core.spec import PARAM

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "docs" / "reference" / "parameters.md"
#: a source tag: the study's section, equation or table, an assumption, or ROS itself
SOURCE = re.compile(r"^(\[(§[\d.]+|eq [\d.–-]+|Table 1|A-[A-Za-z-]+|ROS)\] ?)+$")


def test_the_reference_table_is_the_generators_output():
    assert REFERENCE.read_text() == schema.markdown(), (
        "docs/reference/parameters.md is stale: regenerate it with "
        "`.venv/bin/python -m pen_common.core.schema --markdown > docs/reference/parameters.md`"
    )


def test_the_generator_command_prints_the_table(capsys):
    assert schema.main(["--markdown"]) == 0
    assert capsys.readouterr().out == schema.markdown()


def test_every_field_is_declared_once_where_it_is_typed():
    for cls in S.SECTION_CLASSES.values():
        stack = [cls]
        while stack:
            c = stack.pop()
            for f in dataclasses.fields(c):
                assert PARAM in f.metadata, f"{c.__name__}.{f.name}: declare it with param(), group() or derived()"
                if isinstance(f.metadata[PARAM], dict) and f.metadata[PARAM].get("group"):
                    stack.append(S.__dict__[str(f.type)] if isinstance(f.type, str) else f.type)


def test_every_parameter_says_what_it_is_and_where_it_comes_from():
    for section, specs in SCHEMA.items():
        for key, spec in specs.items():
            assert spec.doc and "{" not in spec.doc, (section, key, spec.doc)
            assert SOURCE.match(spec.source), (section, key, spec.source)
            assert spec.kind in ("float", "int", "bool", "str", "float_list"), (section, key)
            if spec.kind in ("float", "int"):
                assert spec.lo is not None or spec.hi is not None, (section, key, "no range at all")


def test_every_live_parameter_has_a_finite_range():
    live = [(s, k) for s, specs in SCHEMA.items() for k, spec in specs.items() if spec.live]
    assert live, "the controller's gains and reference are live"
    for section, key in live:
        spec = SCHEMA[section][key]
        assert spec.lo is not None and spec.hi is not None, (section, key)
        assert math.isfinite(spec.lo) and math.isfinite(spec.hi), (section, key)
    assert set(live_keys("pen_controller")) == {
        "grasp.penetration_ref",
        "grasp.gain",
        "manipulation.stiffness",
        "manipulation.damping",
        "reference.amplitude",
        "reference.frequency",
    }


def test_a_huge_live_gain_is_refused():
    with pytest.raises(ConfigError, match=r"'pen_controller.grasp.gain' = 1000000000.0: out of range"):
        load_config(overrides=["grasp.gain=1e9"])


def test_the_descriptors_carry_the_declared_range():
    node_shell = pytest.importorskip("pen_common.ros.node_shell")
    spec = SCHEMA["pen_controller"]["grasp.gain"]
    d = node_shell.descriptor("grasp.gain", spec)
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (spec.lo, spec.hi)
    assert spec.source in d.description and not d.read_only


def test_set_values_are_read_as_their_parameters_type():
    cfg = load_config(
        overrides=[
            "hand.command_delay_samples=3",
            "hand.command_delay_histogram=[1, 0.5]",
            "pen_controller.kind=predictive",
            "friction.enabled=false",
            "reference.frequency=20",
        ]
    )
    assert cfg.sim.hand.command_delay.samples == 3 and cfg.sim.hand.command_delay.histogram == (1.0, 0.5)
    assert cfg.controller.kind == "predictive" and cfg.sim.friction.enabled is False
    assert cfg.controller.reference.frequency == 20.0 and isinstance(cfg.controller.reference.frequency, float)


def test_derived_values_are_returned_not_checked():
    from pen_common.core.params import beta_from_restitution, derived_values

    cfg = load_config()
    assert derived_values(cfg.sections) == {"contact.beta": beta_from_restitution(cfg.sim.contact.restitution)}
    assert cfg.sim.beta == cfg.derived["contact.beta"]
    assert derived_values({SHARED: cfg.sections[SHARED]}) == {}


def test_the_shipped_inverse_restitution_is_the_derived_beta():
    """Turning ``beta_from_restitution`` off keeps the shipped contact: its β is β(ε) to the 4 decimals
    the YAML gives (it had stayed at the β of an earlier ε, 0.445511, when the default set went back to 0.2)."""
    from pen_common.core.params import beta_from_restitution

    c = load_config().sim.contact
    assert c.beta_from_restitution
    assert c.inverse_restitution == pytest.approx(beta_from_restitution(c.restitution), abs=5e-5)


# ------------------------------------------------------------------ what the loader refuses in one line
def _file(tmp_path, text: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def test_a_400_digit_integer_for_a_float_is_one_line(tmp_path, capsys):
    huge = "9" * 400
    path = _file(tmp_path, DEFAULT_CONFIG.read_text().replace("mass: 0.0045 ", f"mass: {huge} ", 1))
    with pytest.raises(ConfigError, match=r"'pen.mass' = 99.*\(400 characters\): a number too large for a float"):
        load_config(path)
    one_line_exit_2(capsys, ["run", "--in-process", "--config", str(path)], "pen.mass", "allowed")
    with pytest.raises(ConfigError, match="pen.mass"):
        load_config(overrides=[f"pen.mass={huge}"])
    with pytest.raises(ConfigError, match="hand.command_delay_histogram"):
        load_config(overrides=[f"hand.command_delay_histogram=[{huge}]"])


@pytest.mark.parametrize("depth", [MAX_YAML_DEPTH + 1, 100_000])
def test_deeply_nested_yaml_is_one_line(tmp_path, capsys, depth):
    path = _file(tmp_path, DEFAULT_CONFIG.read_text() + "\nextra:\n  ros__parameters:\n    x: " + "[" * depth + "\n")
    # ours past MAX_YAML_DEPTH; libyaml's parser (param_file.READER) refuses past its own limit of 1000 first
    nested = f"nested deeper than {MAX_YAML_DEPTH} levels" if depth < 1000 else "exceeded maximum nesting depth"
    with pytest.raises(ConfigError, match=nested):
        load_config(path)
    one_line_exit_2(
        capsys,
        ["run", "--in-process", "--config", str(path)],
        "nested deeper" if depth < 1000 else "exceeded maximum nesting depth",
    )
    with pytest.raises(ConfigError):
        load_config(overrides=["hand.command_delay_histogram=" + "[" * depth])


def test_a_key_given_twice_in_one_mapping_is_refused(tmp_path, capsys):
    text = DEFAULT_CONFIG.read_text().replace("      length: 0.132", "      length: 0.132\n      length: 0.2", 1)
    path = _file(tmp_path, text)
    with pytest.raises(ConfigError, match=r"key 'length' given twice in one mapping \(first on line \d+\)"):
        load_config(path)
    one_line_exit_2(capsys, ["run", "--in-process", "--config", str(path)], "given twice")
    with pytest.raises(ConfigError, match="given twice"):
        load_config(_file(tmp_path, "a: {b: 1, b: 2}\n"))


def test_a_step_so_small_a_run_would_take_hours_is_refused_with_the_estimate(capsys):
    with pytest.raises(ConfigError, match=r"'timing.physics_step' = 1e-09: .* 5e\+09 steps, at least 1.09e\+03 s"):
        load_config(overrides=["timing.physics_step=1e-9"])
    one_line_exit_2(capsys, ["run", "--in-process", "--set", "timing.physics_step=1e-9"], "timing.physics_step")
    load_config(overrides=["timing.physics_step=1e-6"])  # 5e6 steps: about a second
