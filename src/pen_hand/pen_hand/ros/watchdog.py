"""Hang detection: is every pipeline stage still finishing samples?

The graph is a pipeline, ``pen_sim`` -> ``pen_sensors`` -> ``pen_estimator``
-> ``pen_controller`` (:data:`STAGES`, in order); a stage has finished a
sample once all its per-sample topics are out.  While the run is on, a stage
whose count has not moved for :data:`HANG_TIMEOUT_S` means the graph is
stuck, and the one to blame is the first stage that finished fewer samples
than its input (:func:`hung_stage`).  After the simulator's final word the
orchestrator waits for the recorder to catch up (:func:`end_wait_over`).

Everything here works on plain message counts (``{topic: n}``), so it is
tested without a graph.  No rclpy.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

from pen_common.ros import graph
from pen_hand.ros.run_failure import RunFailure

__all__ = [
    "HANG_TIMEOUT_S",
    "HANG_TIMEOUT_ENV",
    "hang_timeout_s",
    "END_WAIT_MAX_S",
    "END_GRACE_S",
    "STAGES",
    "Stages",
    "stage_count",
    "hung_stage",
    "end_wait_over",
    "Watchdog",
]

HANG_TIMEOUT_S = 2.5  # a pipeline stage silent this long (while the run is on) has hung
#: the environment variable that overrides :data:`HANG_TIMEOUT_S` (a machine busy enough to stall a
#: healthy stage that long: e.g. two graphs on two cores)
HANG_TIMEOUT_ENV = "PEN_HAND_HANG_TIMEOUT"


def hang_timeout_s() -> float:
    """:data:`HANG_TIMEOUT_S`, or ``$PEN_HAND_HANG_TIMEOUT`` [s] when set.

    Raises
    ------
    ValueError
        The variable is set to something that is not a number > 0 (named, with its value).
    """
    text = os.environ.get(HANG_TIMEOUT_ENV)
    if text is None or text == "":
        return HANG_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and math.isfinite(value)):
        raise ValueError(f"{HANG_TIMEOUT_ENV} = {text!r}: allowed: a number of seconds > 0")
    return value


END_WAIT_MAX_S = 60.0  # after the end of the run, wait at most this long for the recorder to catch up
# ... or until no message has arrived for this long: longer than Fast DDS's heartbeat period (3 s by
# default), at which a reliable writer tells a reader what it missed (samples a busy machine drops in
# transport at the end of a run arrive only then; with 1 s a lockstep run of two graphs on 2 cores was
# failed for a bag missing its last 55 samples)
END_GRACE_S = 4.0

Stages = Sequence[tuple[str, tuple[str, ...]]]
#: pipeline stages, in order: a stage has finished a sample once all its per-sample topics are out
STAGES: Stages = tuple((node, tuple(t.name for t in graph.published_by(node) if t.per_sample)) for node in graph.NODES)


def stage_count(counts: Mapping[str, int], topics: Sequence[str]) -> int:
    """Samples a stage has finished: the fewest messages among its outputs.

    Parameters
    ----------
    counts : mapping
        Messages received so far per topic.
    topics : sequence of str
        The stage's per-sample topics.

    Returns
    -------
    int
    """
    return min(counts[t] for t in topics)


def hung_stage(counts: Mapping[str, int], stages: Stages = STAGES) -> str:
    """The first pipeline stage that finished fewer samples than its input (else the first stage).

    Parameters
    ----------
    counts : mapping
        Messages received so far per topic.
    stages : sequence of (node, topics)
        The pipeline, upstream first.

    Returns
    -------
    str
        The node to blame: with every stage level, the source (``pen_sim``).
    """
    upstream = None
    for node, topics in stages:
        c = stage_count(counts, topics)
        if upstream is not None and c < upstream:
            return node
        upstream = c
    return stages[0][0]


def end_wait_over(counts: Mapping[str, int], samples: int, silent_s: float, waited_s: float) -> bool:
    """After the simulator's final word: may the orchestrator stop waiting for the recorder?

    A loaded machine can leave the recorder behind the graph, so it waits
    while the recorder catches up.

    Parameters
    ----------
    counts : mapping
        Messages recorded so far per topic.
    samples : int
        Samples the simulator reported.
    silent_s : float
        Seconds since the recorder last received a message.
    waited_s : float
        Seconds since the final word arrived.

    Returns
    -------
    bool
        True once every per-sample topic holds ``samples`` messages, or no
        message arrived for :data:`END_GRACE_S`, or :data:`END_WAIT_MAX_S` passed.
    """
    complete = all(counts[t.name] >= samples for t in graph.TOPICS if t.per_sample)
    return complete or silent_s > END_GRACE_S or waited_s > END_WAIT_MAX_S


class Watchdog:
    """Watches the stages' counts; raises when the pipeline stops moving.

    Parameters
    ----------
    stages : sequence of (node, topics)
        The pipeline, upstream first (default :data:`STAGES`).
    timeout : float
        Seconds without progress of some stage that count as a hang.
    """

    def __init__(self, stages: Stages = STAGES, timeout: float = HANG_TIMEOUT_S):
        self.stages = tuple(stages)
        self.timeout = timeout
        self.progress: dict[str, tuple[int, float]] = {}

    def reset(self, counts: Mapping[str, int], now: float) -> None:
        """Start watching: every stage's count as of ``now`` (monotonic seconds)."""
        self.progress = {node: (stage_count(counts, topics), now) for node, topics in self.stages}

    def check(self, counts: Mapping[str, int], now: float) -> None:
        """Note the stages that moved since the last call; raise if one has not for :attr:`timeout`.

        Parameters
        ----------
        counts : mapping
            Messages received so far per topic.
        now : float
            Monotonic seconds.

        Raises
        ------
        RunFailure
            ``hung=True``, naming :func:`hung_stage` and every stage's count.
        """
        if not self.progress:
            self.reset(counts, now)
        for node, topics in self.stages:
            c = stage_count(counts, topics)
            if c != self.progress[node][0]:
                self.progress[node] = (c, now)
        stalled = min(t for _, t in self.progress.values())
        if now - stalled > self.timeout:
            raise RunFailure(
                hung_stage(counts, self.stages),
                f"stopped answering: no progress for {self.timeout:g} s (samples finished: "
                + ", ".join(f"{n} {stage_count(counts, t)}" for n, t in self.stages)
                + ")",
                hung=True,
            )
