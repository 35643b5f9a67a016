"""The `pen-hand` entry point: subcommand discovery, help, exit codes."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pen_hand import cli

PEN_HAND = Path(sys.executable).parent / "pen-hand"


@pytest.fixture
def extra_subcommands(tmp_path, monkeypatch):
    """Write subcommand modules into a directory searched as part of the
    pen_hand.cli package, and list them in SUBCOMMANDS."""

    def add(**modules: str) -> None:
        for name, body in modules.items():
            (tmp_path / f"{name}.py").write_text(textwrap.dedent(body))
        monkeypatch.setattr(cli, "SUBCOMMANDS", tuple(modules))
        for name in modules:
            monkeypatch.delitem(sys.modules, f"pen_hand.cli.{name}", raising=False)

    monkeypatch.setattr(cli, "__path__", [*cli.__path__, str(tmp_path)])
    return add


RAISES = """
    def register(subparsers):
        p = subparsers.add_parser("{name}", help="raises {exc}")
        p.set_defaults(func=run)

    def run(args):
        {body}
"""


def test_subcommand_without_example_gets_a_help_line(extra_subcommands):
    extra_subcommands(ok=RAISES.format(name="ok", exc="nothing", body="return 0"))
    parser = cli.build_parser()
    names = parser._subparsers._group_actions[0].choices
    assert list(names) == ["ok"]
    assert "pen-hand ok --help" in parser.format_help()  # fallback example


def test_broken_subcommand_import_is_not_hidden(extra_subcommands):
    extra_subcommands(broken="import a_module_that_is_not_there_xyz\n")
    with pytest.raises(ModuleNotFoundError, match="a_module_that_is_not_there_xyz"):
        cli.build_parser()


@pytest.mark.parametrize(
    "body, code, message",
    [
        ("raise ValueError('gap must be > 0, got -1')", 2, "pen-hand: error: gap must be > 0, got -1"),
        (
            "from pen_common.core.params import load_config; load_config(overrides=['pen.mass=-1'])",
            2,
            "pen-hand: error: parameter 'pen.mass' = -1",
        ),
        ("raise KeyboardInterrupt", 130, "pen-hand: interrupted"),
        ("return 3", 3, ""),
    ],
)
def test_exit_codes(extra_subcommands, capsys, body, code, message):
    extra_subcommands(go=RAISES.format(name="go", exc="something", body=body))
    assert cli.main(["go"]) == code
    err = capsys.readouterr().err
    assert err.startswith(message)
    assert "Traceback" not in err


def test_traceback_flag_reraises(extra_subcommands):
    extra_subcommands(go=RAISES.format(name="go", exc="ValueError", body="raise ValueError('x')"))
    with pytest.raises(ValueError):
        cli.main(["--traceback", "go"])


def test_no_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([])
    assert stop.value.code == 2
    assert "usage: pen-hand" in capsys.readouterr().err


def test_installed_help_lists_every_subcommand_with_an_example():
    """The console script in the venv answers --help with each subcommand that
    exists in the source tree, and an example line for each, without importing
    the heavy libraries."""
    present = [n for n in cli.SUBCOMMANDS if (Path(cli.__file__).parent / f"{n}.py").is_file()]
    assert present, "no subcommand module at all"
    probe = (
        "import sys, runpy; sys.argv = ['pen-hand', '--help']\n"
        "try:\n    runpy.run_module('pen_hand', run_name='__main__')\n"
        "except SystemExit:\n    pass\n"
        "heavy = sorted(m for m in ('numpy', 'numba', 'rclpy', 'scipy', 'matplotlib') if m in sys.modules)\n"
        "print('HEAVY', heavy)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "HEAVY []" in done.stdout, "pen-hand --help imported a heavy module"
    assert PEN_HAND.exists(), "pen-hand console script not installed in the venv (make venv)"
    shown = subprocess.run([str(PEN_HAND), "--help"], capture_output=True, text=True, timeout=60)
    assert shown.returncode == 0, shown.stderr
    examples = shown.stdout.partition("examples:")[2]
    for name in present:
        assert f"\n    {name} " in shown.stdout, name
        assert f"pen-hand {name}" in examples, name
