"""A fresh clone's first run: an empty numba cache, two CPU burners, time to the first step.

    python benchmarks/cold_start.py [--duration S] [--burners N]

One ``pen-hand run`` (lockstep, ``--duration`` simulated seconds, default 1) with
``NUMBA_CACHE_DIR`` an empty temporary folder, so every node compiles its kernels
itself, while ``--burners`` (default 2) busy-loop processes run; they are bounded
(each ends by itself after :data:`BURNER_MAX_S`) and killed at the end.

* ``startup_s``: the orchestrator's start of the processes -> the first step (the
  compile included, which the start barrier waits for while it progresses);
* ``command_s``: the whole command, summary included.

The target: the run succeeds (exit 0, every sample).  Last line JSON: startup_s,
command_s, samples, exit code, ok.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: each burner ends by itself after this long, whatever happens to the benchmark [s]
BURNER_MAX_S = 1800.0
BURNER = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--burners", type=int, default=2)
    args = ap.parse_args()
    burners = [subprocess.Popen([sys.executable, "-c", BURNER, str(BURNER_MAX_S)]) for _ in range(args.burners)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "run"
            cache = Path(tmp) / "numba-cache"
            cache.mkdir()
            env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "pen_hand", "run", "--duration", str(args.duration), "--out", str(out)],
                capture_output=True,
                text=True,
                env=env,
            )
            command_s = time.perf_counter() - t0
            print(proc.stdout[-3000:], flush=True)
            if proc.returncode != 0:
                print(proc.stderr[-2000:], file=sys.stderr)
            summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    finally:
        for b in burners:
            b.kill()
            b.wait()
    from pen_common.core.params import load_config

    want = int(round(args.duration / load_config().get("timing.sensor_period")))
    result = {
        "startup_s": summary.get("startup_s"),
        "command_s": command_s,
        "samples": summary.get("samples"),
        "samples_wanted": want,
        "exit_code": proc.returncode,
        "burners": args.burners,
        "load_average_1min": os.getloadavg()[0],
        "ok": proc.returncode == 0 and summary.get("samples") == want,
    }
    print(json.dumps(result))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
