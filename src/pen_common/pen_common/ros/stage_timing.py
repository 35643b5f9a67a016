"""Where a sample's time goes: each node notes the wall-clock instants of its samples.

``time.time_ns()`` is one clock for every process of the machine, so the
instants one node notes (its input complete, its output published) and the
next node's can be subtracted: a hop's transport and a stage's work, per
sample, without an observer in between.  Every node writes its notes to the
file its ``timing_log`` parameter names when it stops; the orchestrator joins
them (:func:`pen_hand.ros.run_latency.stage_latencies_ms`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

__all__ = ["StageTiming"]


class StageTiming:
    """The instants (and a few values) a node notes per sample stamp [ns]."""

    def __init__(self, node: str):
        self.node = node
        self.rows: dict[int, dict[str, int]] = {}

    def mark(self, stamp: int, what: str) -> None:
        """Note the wall-clock instant of ``what`` for the sample ``stamp`` (the first one counts)."""
        self.rows.setdefault(stamp, {}).setdefault(what, time.time_ns())

    def note(self, stamp: int, what: str, value: int) -> None:
        """Note a value (e.g. the stamp of the command that answered the sample)."""
        self.rows.setdefault(stamp, {})[what] = int(value)

    def write(self, path: str | Path) -> None:
        """Write ``{"node": ..., "rows": [[stamp, {what: ns}], ...]}``."""
        Path(path).write_text(json.dumps({"node": self.node, "rows": sorted(self.rows.items())}))
