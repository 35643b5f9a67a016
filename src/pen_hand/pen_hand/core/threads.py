"""The one-math-library-thread rule of every process the hand starts (no rclpy, no numpy).

The loop's arrays are tiny; the processes (a sweep's workers, Dask workers, the
graph's node processes) are the parallelism.  ``pen-hand`` sets these before numpy
is imported; the graph's node processes and the lab's workers inherit them.
"""

from __future__ import annotations

from collections.abc import MutableMapping

__all__ = ["SINGLE_THREADED", "single_threaded"]

#: one math-library thread per worker process, unless the user set otherwise: the loop's arrays
#: are tiny, the workers (processes, Dask workers, node processes) are the parallelism
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def single_threaded(env: MutableMapping[str, str]) -> None:
    """Set :data:`SINGLE_THREADED` in ``env`` (``os.environ`` or a child's environment) where the user
    has not set them: before numpy is imported, in every process the hand starts."""
    for key, value in SINGLE_THREADED.items():
        env.setdefault(key, value)
