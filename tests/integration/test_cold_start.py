"""A fresh clone's first run: every numba kernel compiled by the nodes themselves, on a busy machine.

The graph starts on an empty ``NUMBA_CACHE_DIR`` (nothing compiled: what a fresh clone's first
``make run`` met before ``make venv`` compiled the kernels) while two CPU burners run, with a
start-up limit (``PEN_HAND_STARTUP_TIMEOUT``) shorter than the compile: the start barrier must keep
waiting while ``pen_sim`` compiles and makes progress, and the run must then connect and run.
The burners are bounded (they end by themselves) and killed at the end.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from .conftest import GraphRun

pytestmark = [pytest.mark.integration, pytest.mark.slow]

#: a start-up limit well under the plant's compile (36 s of CPU), which it must therefore outlast
STARTUP_LIMIT_S = 20.0
#: the whole cold run may take this long (the compile under two burners on 2 cores: minutes)
COLD_RUN_TIMEOUT_S = 1200.0
#: each burner ends by itself after this long, whatever happens to the test
BURNER_MAX_S = COLD_RUN_TIMEOUT_S + 60.0
BURNER = "import time, sys\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass\n"


def test_a_graph_on_an_empty_kernel_cache_under_load_compiles_connects_and_runs(tmp_path):
    burners = [subprocess.Popen([sys.executable, "-c", BURNER, str(BURNER_MAX_S)]) for _ in range(2)]
    out = tmp_path / "run"
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    run = GraphRun(
        "--duration",
        "1",
        "--out",
        str(out),
        env={"NUMBA_CACHE_DIR": str(cache), "PEN_HAND_STARTUP_TIMEOUT": str(STARTUP_LIMIT_S)},
    )
    try:
        code = run.wait(timeout=COLD_RUN_TIMEOUT_S)
    finally:
        run.kill()
        for b in burners:
            b.kill()
            b.wait()
    assert code == 0, run.output
    # it said why it waited: the simulator was compiling (the barrier's progress line), then connected
    assert "pen_sim (compiling its numba kernels" in run.output, run.output
    assert "graph connected" in run.output
    assert "compiling its numba kernels" in (out / "logs" / "pen_sim.log").read_text()
    assert list(cache.rglob("*.nbi")), "the kernels were cached where NUMBA_CACHE_DIR points"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 100 and not summary["fault"]
    assert run.since_launch("graph connected") > STARTUP_LIMIT_S  # the compile outlasted the limit, and was waited for
