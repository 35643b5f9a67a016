"""Reading a child's pipe in a test: never a read that blocks past its deadline (a child that hangs
fails the test with what it said, not the suite with a time-out)."""

from __future__ import annotations

import os
import select
import time


def read_until(fd: int, timeout: float, word: bytes | None = None) -> bytes:
    """What ``fd`` gave until ``word`` came (None: until it closed), it closed, or ``timeout`` seconds passed."""
    said, deadline = b"", time.monotonic() + timeout
    while (word is None or word not in said) and (left := deadline - time.monotonic()) > 0:
        if not select.select([fd], [], [], left)[0]:
            break
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        said += chunk
    return said
