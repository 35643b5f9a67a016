"""The `pen-hand` entry point: subcommand discovery, help, exit codes."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pen_hand import cli

PEN_HAND = Path(sys.executable).parent / "pen-hand"


#: the verbs the installed packages register (entry-point group pen_hand.verbs), by package
PRODUCT_VERBS = {"run": "pen_hand.cli.run", "animate": "pen_hand.cli.animate", "bag": "pen_hand.cli.bag"}
LAB_VERBS = {
    "drop": "pen_lab.cli.drop",
    "sweep": "pen_lab.cli.sweep",
    "portraits": "pen_lab.cli.portraits",
    "report": "pen_lab.cli.report",
    "calibrate": "pen_lab.cli.calibrate",
}


@pytest.fixture
def extra_subcommands(tmp_path, monkeypatch):
    """Write verb modules into a directory on sys.path and make them the only registered verbs
    (in place of the entry points of the installed packages)."""

    def add(**modules: str) -> None:
        for name, body in modules.items():
            (tmp_path / f"verb_under_test_{name}.py").write_text(textwrap.dedent(body))
            monkeypatch.delitem(sys.modules, f"verb_under_test_{name}", raising=False)
        monkeypatch.setattr(cli, "verb_modules", lambda: {name: f"verb_under_test_{name}" for name in modules})

    monkeypatch.syspath_prepend(str(tmp_path))
    return add


def test_the_verbs_are_discovered_from_the_entry_points():
    """pen_hand registers run, animate and bag; pen_lab the lab's verbs; --help lists them in a reading order."""
    assert cli.verb_modules() == PRODUCT_VERBS | LAB_VERBS
    names = list(cli.build_parser().commands)
    assert names == ["drop", "run", "animate", "sweep", "portraits", "report", "calibrate", "bag"]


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


def test_a_broken_verb_is_one_warning_line_and_the_others_work(extra_subcommands, capsys):
    extra_subcommands(
        broken="import a_module_that_is_not_there_xyz\n",
        empty="X = 1\n",
        ok=RAISES.format(name="ok", exc="nothing", body="return 0"),
    )
    assert cli.main(["ok"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2, err
    assert err[0].startswith("pen-hand: warning: command 'broken' (verb_under_test_broken) is not available: ")
    assert "a_module_that_is_not_there_xyz" in err[0]
    assert err[1].startswith("pen-hand: warning: command 'empty' (verb_under_test_empty) is not available: ")
    assert "register" in err[1]
    assert not any("Traceback" in line for line in err)


def test_a_verb_whose_register_fails_is_one_warning_line(extra_subcommands, capsys):
    extra_subcommands(
        half="def register(subparsers):\n    subparsers.add_parser('half')\n    raise RuntimeError('oops')\n",
        ok=RAISES.format(name="ok", exc="nothing", body="return 0"),
    )
    assert cli.main(["ok"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "command 'half' (verb_under_test_half) is not available: RuntimeError: oops" in err
    with pytest.raises(SystemExit) as stop:
        cli.main(["half"])
    assert stop.value.code == 2
    assert "command 'half' is not available" in capsys.readouterr().err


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
    """The console script in the venv answers --help with each verb the installed packages register,
    and an example line for each, without importing the heavy libraries."""
    present = list(cli.verb_modules())
    assert set(present) == set(PRODUCT_VERBS) | set(LAB_VERBS), "pen_hand or pen_lab not installed (make venv)"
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
    assert "warning" not in shown.stderr, shown.stderr
    examples = shown.stdout.partition("examples:")[2]
    for name in present:
        assert f"\n    {name} " in shown.stdout, name
        assert f"pen-hand {name}" in examples, name


def test_version_goes_to_stdout(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    out, err = capsys.readouterr()
    assert out.startswith("pen-hand ") and not err


def test_traceback_flag_after_the_subcommand(extra_subcommands, capsys):
    extra_subcommands(go=RAISES.format(name="go", exc="ValueError", body="raise ValueError('x')"))
    with pytest.raises(ValueError):
        cli.main(["go", "--traceback"])
    assert cli.main(["go"]) == 2  # not given anywhere: one line
    assert "pen-hand: error: x" in capsys.readouterr().err


@pytest.mark.parametrize("typo, meant", [("rnu", "run"), ("sweeep", "sweep"), ("portrait", "portraits")])
def test_a_misspelled_subcommand_gets_did_you_mean(capsys, typo, meant):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--traceback", typo, "--in-process"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"unknown command '{typo}'; did you mean '{meant}'?" in err
    assert "calibrate" not in err  # one suggestion, not the list


def test_no_near_subcommand_lists_them(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["xyzzy"])
    assert stop.value.code == 2
    assert "choose from drop, run, animate, sweep" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, typo",
    [
        (["--traceb", "run"], "--traceb"),
        (["run", "--realtim", "--in-process"], "--realtim"),
        (["drop", "--ga", "0.01"], "--ga"),
        (["sweep", "--omega-mi", "3"], "--omega-mi"),
        (["portraits", "--jo", "2"], "--jo"),
        (["report", "--qui"], "--qui"),
    ],
)
def test_abbreviated_options_are_refused_everywhere(capsys, argv, typo):
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    assert stop.value.code == 2
    assert typo in capsys.readouterr().err


def test_portraits_refuses_a_folder_holding_something_else(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert cli.main(["portraits", "--out", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert f"output folder '{out}' is not empty and holds more than portraits (notes.txt)" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # nothing written, nothing overwritten
    file = tmp_path / "a_file"
    file.write_text("x")
    assert cli.main(["portraits", "--out", str(file)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_portraits_help_says_it_is_not_resumable(capsys):
    with pytest.raises(SystemExit):
        cli.main(["portraits", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Not resumable" in text and "refused, never overwritten" in text and "--no-progress" in text


def test_portraits_shows_progress_and_redraws_its_own_folder(tmp_path, capsys):
    out = tmp_path / "portraits"
    argv = ["portraits", "--out", str(out), "--duration", "0.3", "--jobs", "1"]
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert "portraits: 100%" in err and "6/6" in err
    first = {p.name for p in out.iterdir()}
    assert "portraits.json" in first
    assert cli.main([*argv, "--no-progress"]) == 0  # an earlier portraits folder is redrawn, not refused
    assert "portraits:" not in capsys.readouterr().err
    assert {p.name for p in out.iterdir()} == first


def test_the_reports_progress_bars_carry_their_experiments_name(tmp_path, monkeypatch):
    from pen_common.core.params import load_config
    from pen_lab.core.experiments import report

    labels = []

    def fake_run_sweep(spec, cfg, folder, label="sweep", progress=False, **kw):
        labels.append((label, progress))
        return folder

    monkeypatch.setattr(report, "run_sweep", fake_run_sweep)  # the name report.run_sweeps calls
    report.run_sweeps(load_config(), tmp_path, jobs=1, progress=True, quick=True)
    assert labels == [
        ("frequency response (1/3)", True),
        ("bifurcation (2/3)", True),
        ("imposed wrist (3/3)", True),
    ]


def test_a_sweeps_progress_bar_shows_its_label(capsys):
    from pen_common.core.params import load_config
    from pen_lab.core.experiments.sweep import SweepSpec, run_sweep

    spec = SweepSpec(omegas=(19.0,), duration=0.2)
    run_sweep(spec, load_config(), None, jobs=1, progress=True, label="bifurcation (2/3)")
    err = capsys.readouterr().err
    assert "bifurcation (2/3): 100%" in err and "sweep:" not in err


def test_a_report_that_would_delete_another_experiment_s_sweeps_is_refused_unless_replace(tmp_path, capsys):
    """``pen-hand report --quick`` into the default docs/report deleted the full study's sweeps without a word
    (found by a review): now refused before anything runs, naming the folders; ``--replace`` allows it."""
    from pen_common.core.params import load_config
    from pen_lab.core.experiments import report
    from pen_lab.core.experiments.sweep import config_identity
    from pen_lab.core.experiments.sweep_folder import SweepFolder

    cfg = load_config()
    h, tree = config_identity(cfg)
    folder = tmp_path / "rep" / "data" / "sweep"
    SweepFolder(folder).prepare(report.report_specs(quick=False)["sweep"].identity(), h, tree)  # a full study's
    assert report.sweeps_replaced(cfg, tmp_path / "rep", quick=False) == []
    assert report.sweeps_replaced(cfg, tmp_path / "rep", quick=True) == [str(folder)]
    assert cli.main(["report", "--quick", "--out", str(tmp_path / "rep"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert str(folder) in err and "--replace" in err, err
    assert (folder / "experiment.json").exists()


def test_drop_s_json_names_the_plot_it_wrote(tmp_path, capsys):
    """``drop --plot d.jpg`` writes d.jpg.png (a PNG always); its JSON said ``"plot": "d.jpg"`` (a review)."""
    import json

    assert cli.main(["drop", "--duration", "0.05", "--json", "--plot", str(tmp_path / "d.jpg")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["plot"] == s["plot_files"][0] == str(tmp_path / "d.jpg.png") and (tmp_path / "d.jpg.png").is_file()
