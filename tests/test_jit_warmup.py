"""A node's kernel warm-up says it is compiling only when it is (CPU spent), and tells the start barrier."""

from __future__ import annotations

import os
import time

from pen_common.core import jit_warmup


def _burn(cpu_s: float) -> None:
    t0 = time.process_time()
    while time.process_time() - t0 < cpu_s:
        pass


def test_a_cache_load_is_quiet_and_a_compile_is_announced_on_the_barrier_pipe():
    said: list[str] = []
    assert jit_warmup.warm_up("pen_sim", [lambda: time.sleep(0.6)], notice_after_s=0.3, log=said.append) >= 0.6
    assert said == []  # waiting (a loaded machine) is no compile: nothing said
    read_end, write_end = os.pipe()
    try:
        jit_warmup.warm_up("pen_sim", [lambda: _burn(0.8)], barrier_fd=write_end, notice_after_s=0.3, log=said.append)
        os.close(write_end)
        # "loading" before the first kernel (the barrier waits while the CPU time grows), "compiling" once seen
        assert os.read(read_end, 64) == jit_warmup.LOADING + jit_warmup.COMPILING
    finally:
        os.close(read_end)
    assert said[0].startswith("pen_sim: compiling its numba kernels (a cold cache: ")
    assert said[1].startswith("pen_sim: numba kernels compiled and cached in ")
