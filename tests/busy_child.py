"""A child process's source that keeps about half a core busy, for the tests of "slow, not hung".

The orchestrator counts a process as busy from :data:`pen_hand.ros.proc_stat.BUSY_CPU_FRACTION` (5 %)
of a core; a child spinning a whole core would only take CPU from the tests that run beside it
(``make test`` runs them on parallel workers).  10 ms of CPU then 10 ms asleep is half a core on a quiet
machine; given 1/15 of a core it is 6.2 % (a whole-core spinner: 6.7 %), about where either would
start to look blocked.
"""

from __future__ import annotations

__all__ = ["BUSY_FOR"]

#: defines ``busy_for(seconds)``: alternate 10 ms of CPU and 10 ms asleep for that long (wall time)
BUSY_FOR = """
def busy_for(seconds):
    import time
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        t = time.process_time()
        while time.process_time() - t < 0.01:
            pass
        time.sleep(0.01)
"""
