"""The one-math-library-thread rule of every process the hand starts (no rclpy, no numpy).

The loop's arrays are tiny; the processes (a sweep's workers, Dask workers, the
graph's node processes) are the parallelism.  ``pen-hand`` sets these before numpy
is imported; the graph's node processes and the lab's workers inherit them.
"""

from __future__ import annotations

__all__ = ["SINGLE_THREADED"]

#: one math-library thread per worker process, unless the user set otherwise: the loop's arrays
#: are tiny, the workers (processes, Dask workers, node processes) are the parallelism
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
