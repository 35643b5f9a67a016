"""The numba kernels' cold compile, paid once at set-up: its CPU time, and that a first run after it compiles nothing.

    python benchmarks/compile_speed.py

1. ``python -m pen_hand.core.kernels`` (what ``make venv`` runs) on an empty ``NUMBA_CACHE_DIR``:
   ``cpu_s`` is the CPU time (user + system) of that whole command, interpreter start and imports
   included (target :data:`TARGET_CPU_S`); ``kernel_cpu_s`` each kernel's share, from its progress
   line; ``specialisations`` how many signatures each jitted function of the kernels' modules was
   compiled for (one each: a second is a compile paid twice, such as a literal argument's).
2. On that cache, a first run of each controller kind (in-process, :data:`RUN_S` simulated
   seconds): ``first_run_cache_misses`` the jitted functions it compiled itself (none: the
   set-up compiled exactly the signatures the runs call), ``first_run_cpu_s`` its CPU time.

CPU time, not wall time: on a machine shared with other work the wall time of a compile is
that of its share of the cores (quote the load average, printed).  Last line JSON: cpu_s,
target_cpu_s, ok, kernel_cpu_s, specialisations, first_run_cache_misses, first_run_cpu_s,
load_average_1min.  Exit code 1 when not ok.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile

#: CPU seconds the whole cold compile may take
TARGET_CPU_S = 10.0
#: simulated seconds of each first run
RUN_S = 0.5

#: the jitted functions of the kernels' modules: {module.function: signatures compiled}
INVENTORY = """
import numba
from pen_controller_node.core import forward_model
from pen_sim_node.core import kernel

def inventory(field):
    out = {}
    for mod in (kernel, forward_model):
        for name, f in vars(mod).items():
            if isinstance(f, numba.core.dispatcher.Dispatcher) and f.py_func.__module__ == mod.__name__:
                out[mod.__name__.rsplit(".", 1)[1] + "." + name] = field(f)
    return out
"""
SET_UP = (
    INVENTORY
    + """
import json, runpy
try:
    runpy.run_module("pen_hand.core.kernels", run_name="__main__", alter_sys=True)
except SystemExit as end:
    assert not end.code, end.code
print(json.dumps(inventory(lambda f: len(f.signatures))))
"""
)
FIRST_RUN = (
    INVENTORY
    + f"""
import json
from pen_common.core.params import load_config
from pen_hand.core import inprocess

for kind in ("study", "predictive"):
    inprocess.run(load_config(overrides={{"pen_controller.kind": kind}}), duration={RUN_S}, record_rate_hz=None)
misses = inventory(lambda f: sum(f.stats.cache_misses.values()))
print(json.dumps({{name: n for name, n in misses.items() if n}}))
"""
)


def _child(code: str, env: dict[str, str]) -> tuple[str, float]:
    """Run ``code`` in a fresh interpreter; (its stdout, its CPU seconds, user + system)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"compile_speed: a child failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc.stdout, cpu


def main(argv: list[str] | None = None) -> int:
    # no options: the parser answers --help (before, --help ran the whole cold compile) and refuses the unknown
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out, cpu_s = _child(SET_UP, env)
        print(out.rstrip(), flush=True)
        lines = out.strip().splitlines()
        specialisations = json.loads(lines[-1])
        kernel_cpu = {
            m.group(1): float(m.group(2))
            for m in re.finditer(r"numba kernels: \[(\d+)/\d+\] done in [\d.]+ s \(([\d.]+) s of CPU\)", out)
        }
        out, first_cpu_s = _child(FIRST_RUN, env)
        misses = json.loads(out.strip().splitlines()[-1])
    result = {
        "benchmark": "compile_speed",
        "cpu_s": round(cpu_s, 2),
        "target_cpu_s": TARGET_CPU_S,
        "kernel_cpu_s": kernel_cpu,
        "specialisations": specialisations,
        "first_run_cache_misses": misses,
        "first_run_cpu_s": round(first_cpu_s, 2),
        "load_average_1min": os.getloadavg()[0],
    }
    result["ok"] = cpu_s <= TARGET_CPU_S and not misses and max(specialisations.values()) <= 1
    print(json.dumps(result))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
