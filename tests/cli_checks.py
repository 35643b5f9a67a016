"""What `pen-hand` promises on bad input, checked the same way by every test file that needs it."""

from __future__ import annotations

import time

from pen_hand import cli


def one_line_exit_2(capsys, argv, *needles) -> float:
    """``pen-hand ARGV`` exits 2 with one line on stderr, no traceback, holding every needle;
    returns the seconds it took (a refusal must come before anything runs)."""
    t0 = time.monotonic()
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return time.monotonic() - t0
