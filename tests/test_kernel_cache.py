"""``make venv``'s kernel compile fills the very cache entries the nodes then load.

numba keys a cached kernel by its source file and its argument types: a warm-up that
called a kernel with other types (an int where the plant passes a float) would cache
an entry the nodes never use, and every node would compile again at its first start.
So: :mod:`pen_hand.core.kernels` (what ``make venv`` runs) first, then, in a fresh
process, the nodes' own warm-ups and real runs of both controllers: every kernel is
loaded from the cache (no miss) and holds the one signature the warm-up cached.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

AFTER = """
import json
from pen_common.core.params import load_config
from pen_controller_node.core import forward_model
from pen_hand.core import inprocess
from pen_sim_node.core import kernel

kernel.warm_up()
forward_model.warm_up()
for kind in ("study", "predictive"):
    inprocess.run(load_config(overrides={"pen_controller.kind": kind}), duration=0.05, record_rate_hz=None)
out = {}
for name, f in (("advance", kernel.advance), ("roll", forward_model.roll), ("roll_many", forward_model.roll_many)):
    out[name] = {"signatures": len(f.signatures), "misses": sum(f.stats.cache_misses.values())}
print(json.dumps(out))
"""


def test_the_set_up_compile_is_what_the_nodes_load():
    setup = subprocess.run([sys.executable, "-m", "pen_hand.core.kernels"], capture_output=True, text=True)
    assert setup.returncode == 0, setup.stderr
    assert "numba kernels: [1/2]" in setup.stdout and "numba kernels: all cached" in setup.stdout
    after = subprocess.run([sys.executable, "-c", AFTER], capture_output=True, text=True)
    assert after.returncode == 0, after.stderr
    stats = json.loads(after.stdout.strip().splitlines()[-1])
    assert stats == {name: {"signatures": 1, "misses": 0} for name in ("advance", "roll", "roll_many")}
