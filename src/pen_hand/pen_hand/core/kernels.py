"""Compile and cache every numba kernel of the nodes: ``python -m pen_hand.core.kernels`` (``make venv``).

A node loads its kernels before it joins the graph (:mod:`pen_common.core.jit_warmup`); from
numba's cache that takes ~0.2 s, from a cold cache it compiles (all of them: about 7 s of CPU,
``benchmarks/compile_speed.py``; more wall time on a busy machine), which the first ``make run``
on a fresh clone paid inside its start-up.  This fills the cache with the very functions the
nodes call (the same source files, hence the same cache entries; the same argument types, hence
the same signatures: one each, so a first run compiles nothing), with a progress line per
kernel.  The cache is in ``__pycache__`` beside each source, or under ``$NUMBA_CACHE_DIR`` when
set (then set it alike for the runs).  No rclpy.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from pen_common.core.jit_warmup import cache_location

__all__ = ["KERNELS", "warm_all", "main"]


def _plant() -> None:
    from pen_sim_node.core import kernel  # lazy: importing it is the load (or compile) this step times

    kernel.warm_up()


def _forward_model() -> None:
    from pen_controller_node.core import forward_model  # lazy: as in _plant

    forward_model.warm_up()


#: (what, warm-up): every node's kernels, as the nodes load them
KERNELS: tuple[tuple[str, Callable[[], None]], ...] = (
    ("pen_sim's plant (pen_sim_node.core.kernel.advance)", _plant),
    ("pen_controller's forward model (pen_controller_node.core.forward_model.roll, roll_many)", _forward_model),
)


def warm_all(say: Callable[[str], None] = print) -> float:
    """Load or compile every kernel of :data:`KERNELS`, one progress line each; total seconds."""
    say(f"numba kernels: compiling or loading {len(KERNELS)} (cache: {cache_location()})")
    t_all = time.monotonic()
    for i, (what, warm) in enumerate(KERNELS, 1):
        t0, cpu0 = time.monotonic(), time.process_time()
        say(f"numba kernels: [{i}/{len(KERNELS)}] {what} ...")
        warm()
        took, cpu = time.monotonic() - t0, time.process_time() - cpu0
        say(f"numba kernels: [{i}/{len(KERNELS)}] done in {took:.1f} s ({cpu:.1f} s of CPU)")
    return time.monotonic() - t_all


def main() -> int:
    """The command line: warm every kernel; exit 0."""
    took = warm_all(lambda text: print(text, flush=True))
    print(f"numba kernels: all cached ({took:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
