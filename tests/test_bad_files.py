"""Bad files and paths get one line, not a traceback: refused before anything
runs, exit 2, one line naming the file and what is wrong with it."""

from __future__ import annotations

import pytest
from cli_checks import one_line_exit_2

from pen_common.core.params import MAX_CONFIG_BYTES, ConfigError, load_config


@pytest.fixture
def alias_bomb(tmp_path):
    """The billion laughs in YAML: 9 levels of 9 aliases (9^9 strings once expanded)."""
    lines = ['a0: &a0 ["lol"]']
    for i in range(1, 10):
        refs = ", ".join([f"*a{i - 1}"] * 9)
        lines.append(f"a{i}: &a{i} [{refs}]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda tmp: tmp, "is a directory"),
        (lambda tmp: "/dev/zero", "is not a regular file"),
        (
            lambda tmp: (tmp / "bin.yaml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe") and tmp / "bin.yaml",
            "UTF-8",
        ),
        (lambda tmp: (tmp / "nul.yaml").write_bytes(b"pen_sim:\x00\n") and tmp / "nul.yaml", "NUL bytes"),
        (lambda tmp: (tmp / "big.yaml").write_text("#" * (MAX_CONFIG_BYTES + 1)) and tmp / "big.yaml", "at most"),
    ],
    ids=["directory", "dev-zero", "binary", "nul", "over-1MiB"],
)
def test_a_bad_config_file_is_one_line_naming_it(capsys, tmp_path, make, needle):
    path = str(make(tmp_path))
    for argv in (["run", "--in-process", "--config", path], ["run", "--config", path], ["drop", "--config", path]):
        one_line_exit_2(capsys, argv, needle, f"config file '{path}'")


def test_an_alias_bomb_is_refused_at_once(alias_bomb, capsys):
    with pytest.raises(ConfigError, match="aliases"):
        load_config(alias_bomb)
    assert one_line_exit_2(capsys, ["run", "--in-process", "--config", str(alias_bomb)], "aliases") < 30.0


def test_an_alias_in_a_set_value_is_not_expanded():
    with pytest.raises(ConfigError):
        load_config(overrides=["reference.frequency=*a"])


@pytest.mark.parametrize(
    "out, needle",
    [("/proc/pen-hand-run", "cannot be created"), ("{file}/run", "cannot be created")],
    ids=["under-proc", "under-a-regular-file"],
)
@pytest.mark.parametrize("mode", [["--in-process"], []], ids=["in-process", "graph"])
def test_an_impossible_run_folder_is_refused_before_anything_runs(capsys, tmp_path, out, needle, mode):
    regular = tmp_path / "regular"
    regular.write_text("x")
    out = out.format(file=regular)
    one_line_exit_2(capsys, ["run", *mode, "--duration", "0.1", "--out", out], needle)


def test_drop_refuses_an_unwritable_plot_before_simulating(capsys, tmp_path):
    regular = tmp_path / "regular"
    regular.write_text("x")
    for plot, needle in (
        ("/proc/drop.png", "cannot write"),
        (f"{regular}/drop.png", "does not exist"),
        (str(tmp_path), "is a directory"),
        (str(tmp_path / "missing" / "drop.png"), "does not exist"),
    ):
        assert one_line_exit_2(capsys, ["drop", "--plot", plot], needle) < 30.0


@pytest.mark.parametrize("duration", ["1e9", "inf", "nan", "-1", "11"])
def test_drop_refuses_a_duration_it_cannot_hold(capsys, duration):
    one_line_exit_2(capsys, ["drop", "--duration", duration], "drop duration")
