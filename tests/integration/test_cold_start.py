"""A fresh clone's first run: every numba kernel compiled by the nodes themselves, on a busy machine.

The graph starts on an empty ``NUMBA_CACHE_DIR`` (nothing compiled: what a fresh clone's first
``make run`` met before ``make venv`` compiled the kernels) while two CPU burners run, with a
start-up limit (``PEN_HAND_STARTUP_TIMEOUT``) shorter than the compile: the start barrier must keep
waiting while ``pen_sim`` compiles and makes progress, and the run must then connect and run.
The burners are bounded (they end by themselves) and killed at the end.

The limit is derived from the machine's pace at the time, not fixed: the compile is a few seconds
of CPU (``benchmarks/compile_speed.py``), its wall time whatever share of the cores it gets.  Four
nodes' imports side by side under the same burners are timed first; the limit is
:data:`LIMIT_OVER_IMPORTS` times that, which the nodes' own imports fit in while ``pen_sim``'s
imports and compile (about 7 times the imports' CPU) outlast it: measured at load 8 with the
burners, the imports took 14.3 s side by side and the cold graph connected after 33.2 s.  The
controller compiles a kernel too, announced only after 2 s of CPU: on CI's machine it was still
below that when a 1.6× limit passed, and was ended as "still importing" (the barrier now waits for
any node whose kernels are loading while its CPU time grows; the margin is 2× since the graph
starts six processes, not four).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from .conftest import GraphRun

# exclusive: the limit is derived from imports timed just before; another test beside would change the pace between
pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.exclusive]

#: the start-up limit over the wall time of :data:`NODES` imports side by side, timed under the burners
LIMIT_OVER_IMPORTS = 2.0
#: what a node imports before its kernels (measured: 1.1 s of CPU), as many processes as the graph has nodes
IMPORTS, NODES = "import numba, numpy, rclpy, pen_sim_node.ros.sim_node", 4
#: the whole cold run may take this long (the compile under two burners on 2 cores: minutes)
COLD_RUN_TIMEOUT_S = 1200.0
#: each burner ends by itself after this long, whatever happens to the test
BURNER_MAX_S = COLD_RUN_TIMEOUT_S + 60.0
BURNER = "import time, sys\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass\n"


def _imports_wall_s() -> float:
    """Wall seconds :data:`NODES` processes take to import what a node imports, side by side."""
    t0 = time.monotonic()
    procs = [subprocess.Popen([sys.executable, "-c", IMPORTS]) for _ in range(NODES)]
    codes = [p.wait(timeout=COLD_RUN_TIMEOUT_S) for p in procs]
    assert codes == [0] * NODES, codes
    return time.monotonic() - t0


def test_a_graph_on_an_empty_kernel_cache_under_load_compiles_connects_and_runs(tmp_path):
    burners = [subprocess.Popen([sys.executable, "-c", BURNER, str(BURNER_MAX_S)]) for _ in range(2)]
    out = tmp_path / "run"
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    run = None
    try:
        limit_s = LIMIT_OVER_IMPORTS * _imports_wall_s()
        run = GraphRun(
            "--duration",
            "1",
            "--out",
            str(out),
            env={"NUMBA_CACHE_DIR": str(cache), "PEN_HAND_STARTUP_TIMEOUT": f"{limit_s:.1f}"},
        )
        code = run.wait(timeout=COLD_RUN_TIMEOUT_S)
    finally:
        if run is not None:
            run.kill()
        for b in burners:
            b.kill()
            b.wait()
    assert run is not None
    assert code == 0, run.output
    # it said why it waited: the simulator was compiling (the barrier's progress line), then connected
    assert "pen_sim (compiling its numba kernels" in run.output, run.output
    assert "graph connected" in run.output
    assert "compiling its numba kernels" in (out / "logs" / "pen_sim.log").read_text()
    assert list(cache.rglob("*.nbi")), "the kernels were cached where NUMBA_CACHE_DIR points"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 100 and not summary["fault"]
    # the compile outlasted the limit, and was waited for; a compile within it waited for nothing past the
    # limit (a fresh clone, a third burner beside: connected after 7.8 s with a limit of 8.1 s, 4 imports taking
    # 4.0 s): the run still proves a cold start, not the wait
    connected = run.since_launch("graph connected")
    if connected <= float(f"{limit_s:.1f}"):
        pytest.skip(f"the cold graph connected after {connected:.1f} s, within the {limit_s:.1f} s limit here")
