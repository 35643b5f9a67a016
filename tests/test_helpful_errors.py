"""A mistyped parameter name gets a "did you mean", not the list of every name (issue 12)."""

from __future__ import annotations

import pytest

from pen_common.core.params import ConfigError, did_you_mean, load_config


@pytest.mark.parametrize(
    "typo, meant",
    [
        ("reference.frequncy", "pen_controller.reference.frequency"),
        ("pen_controller.reference.frequncy", "pen_controller.reference.frequency"),
        ("contact.stifness", "pen_sim.contact.stiffness"),
        ("pen.mas", "pen.mass"),
    ],
)
def test_a_mistyped_set_key_names_the_key_meant(typo, meant):
    with pytest.raises(ConfigError) as err:
        load_config(overrides=[f"{typo}=1"])
    message = str(err.value)
    assert f"unknown parameter '{typo}'; did you mean '{meant}'?" in message, message
    assert message.count("'") <= 4, message  # one suggestion, not a list


def test_no_near_name_says_where_the_names_are():
    assert "config/pen_hand.yaml" in did_you_mean("nonsense.key")


def test_a_mistyped_key_in_the_file_is_named_with_the_one_meant(tmp_path):
    from pen_common.core.params import DEFAULT_CONFIG

    bad = tmp_path / "bad.yaml"
    bad.write_text(DEFAULT_CONFIG.read_text().replace("stiffness: 200000.0", "stifness: 200000.0", 1))
    with pytest.raises(
        ConfigError,
        match=r"unknown parameter 'pen_sim.contact.stifness' = 200000.0; did you mean "
        r"'pen_sim.contact.stiffness'\?",
    ):
        load_config(bad)


def test_an_abbreviated_option_of_run_is_refused(capsys):
    from pen_hand.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["run", "--realtim", "--in-process"])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --realtim" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--gap", "-1"], "drop gap = -1.0: must be a finite number > 0"),
        (["--gap", "0.001"], "narrower than the pen"),  # needs the config, not the kernel
        (["--offset", "nan"], "drop offset = nan"),
        (["--duration", "99"], "drop duration = 99.0"),
    ],
)
def test_drop_refuses_a_bad_argument_before_the_heavy_imports(args, message):
    import subprocess
    import sys
    import time

    probe = (
        "import sys\nfrom pen_hand.cli import main\ncode = main(['drop', *sys.argv[1:]])\n"
        "print('CODE', code, 'NUMBA', 'numba' in sys.modules)"
    )
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True, text=True, timeout=60)
    wall = time.monotonic() - start
    assert "CODE 2 NUMBA False" in done.stdout, (done.stdout, done.stderr)
    assert message in done.stderr, done.stderr
    assert wall < 20, wall  # generous: a busy machine; the kernel's import is what is excluded above


@pytest.mark.parametrize(
    "args, message",
    [
        (["--realtime", "--rt-priority", "0"], "--rt-priority 0: allowed: 1 to 99"),
        (["--realtime", "--rt-priority", "100"], "--rt-priority 100: allowed: 1 to 99"),
        (["--rt-priority", "50"], "--rt-priority applies to --realtime or --keep-alive runs"),
        (["--in-process", "--rt-priority", "50"], "--rt-priority applies to --realtime or --keep-alive runs"),
    ],
)
def test_a_bad_rt_priority_is_refused_before_anything_runs(args, message, tmp_path, capsys):
    from pen_hand.cli import main

    assert main(["run", "--out", str(tmp_path / "run"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # nothing ran
