"""The three homes of a parameter agree: config/pen_hand.yaml (the value), the
schema (what it may be) and the typed sections (what the cores read)."""

from pen_common.core import sections as S
from pen_common.core.params import load_config
from pen_common.core.schema import SCHEMA, SHARED

SECTION_CLASSES = {
    SHARED: S.World,
    "pen_sim": S.SimParams,
    "pen_sensors": S.SensorParams,
    "pen_estimator": S.EstimatorParams,
    "pen_controller": S.ControllerParams,
    "pen_hand": S.RunParams,
}


def test_every_schema_section_has_a_typed_class():
    assert set(SECTION_CLASSES) == set(SCHEMA)


def test_typed_sections_read_exactly_the_schema_keys():
    for section, cls in SECTION_CLASSES.items():
        assert sorted(S.field_keys(cls)) == sorted(SCHEMA[section]), section


def test_the_yaml_file_holds_exactly_the_schema_keys():
    cfg = load_config()  # refuses an unknown or a missing key
    for section, specs in SCHEMA.items():
        assert set(cfg.sections[section]) == set(specs), section
