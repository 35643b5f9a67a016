"""The two homes of a parameter agree: config/pen_hand.yaml (the value) and its declaration,
the typed field of pen_common.core.sections (what it may be and what the cores read), from
which the schema is derived."""

from pen_common.core import sections as S
from pen_common.core.params import load_config
from pen_common.core.schema import SCHEMA, SHARED

SECTION_CLASSES = S.SECTION_CLASSES
assert SECTION_CLASSES[SHARED] is S.World


def test_every_schema_section_has_a_typed_class():
    assert set(SECTION_CLASSES) == set(SCHEMA)


def test_typed_sections_read_exactly_the_schema_keys():
    for section, cls in SECTION_CLASSES.items():
        assert sorted(S.field_keys(cls)) == sorted(SCHEMA[section]), section


def test_the_yaml_file_holds_exactly_the_schema_keys():
    cfg = load_config()  # refuses an unknown or a missing key
    for section, specs in SCHEMA.items():
        assert set(cfg.sections[section]) == set(specs), section
