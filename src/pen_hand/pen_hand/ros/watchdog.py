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

from collections import deque
from collections.abc import Mapping, Sequence

from pen_common.core.environment import seconds_from_environment
from pen_common.ros import graph
from pen_hand.ros import proc_stat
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
    "hang_hint",
    "PACE_FACTOR",
    "BUSY_CPU_FRACTION",
    "SLOW_MAX_FACTOR",
]

HANG_TIMEOUT_S = 2.5  # a pipeline stage silent this long (while the run is on) has hung
#: the environment variable that overrides :data:`HANG_TIMEOUT_S` (a machine busy enough to stall a
#: healthy stage that long: e.g. two graphs on two cores)
HANG_TIMEOUT_ENV = "PEN_HAND_HANG_TIMEOUT"


#: the hang limit is at least this many times the longest gap between two samples the run has shown
PACE_FACTOR = 5.0
#: a blamed process that used less than this fraction of a core over the limit's window is blocked (hung)
BUSY_CPU_FRACTION = proc_stat.BUSY_CPU_FRACTION
#: the orchestrator checks every 50 ms: a longer gap between two checks than this is a pause of the
#: watcher itself (SIGSTOP, a swapped machine), whose silence is not counted against the nodes [s]
WATCHER_PAUSE_S = 1.0
#: a process still busy is waited for up to this many limits before it is called hung (busy, no sample)
SLOW_MAX_FACTOR = 10.0


def hang_hint(limit: float) -> str:
    """The words every hang failure ends with: the setting that changes the limit."""
    return f"set {HANG_TIMEOUT_ENV} (seconds; now {limit:g}) to wait longer"


def hang_timeout_s() -> float:
    """:data:`HANG_TIMEOUT_S`, or ``$PEN_HAND_HANG_TIMEOUT`` [s] when set.

    Raises
    ------
    ValueError
        The variable is set to something that is not a number > 0 (named, with its value).
    """
    return seconds_from_environment(HANG_TIMEOUT_ENV, HANG_TIMEOUT_S)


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
    """Watches the stages' counts; raises when the pipeline stops moving and the stage to blame is hung.

    Hang means hung, not slow: a stage silent past the limit is blamed only when its process makes no
    progress either, read from the kernel (:mod:`pen_hand.ros.proc_stat`): stopped (SIGSTOP), or using
    under :data:`BUSY_CPU_FRACTION` of a core over the limit's window (blocked: a deadlock, a lost
    message it waits for).  One still using CPU is slow (a busy machine), and waited for up to
    :data:`SLOW_MAX_FACTOR` limits.  The limit follows the run's measured pace: at least
    :data:`PACE_FACTOR` times the longest gap seen so far between two samples of a stage.  A pause of
    the watcher itself (the orchestrator stopped, the machine swapping) blames no one: the silence it
    did not watch is not counted.  The counts are what the recorder took (``eyes``): while its process is
    busy and it has seen no stage move over the last limit, a silent stage whose process is idle may only be
    unseen (the recorder behind the graph: a flood of strangers' messages, a starved core), and is waited for
    as a slow one (up to :data:`SLOW_MAX_FACTOR` limits: a graph that hangs whole while the recorder is busy
    is named that much later).  A recorder that sees other stages move is not behind: in real time the
    graph goes on around a stage that hangs, which is then named at the limit.

    Parameters
    ----------
    stages : sequence of (node, topics)
        The pipeline, upstream first (default :data:`STAGES`).
    timeout : float
        Seconds without progress of some stage that count as a hang (``$PEN_HAND_HANG_TIMEOUT``).
    pids : mapping, optional
        Process id per node; without one a node is judged by its messages alone.
    eyes : str, optional
        The process (a key of ``pids``) whose counts these are: the recorder's.
    """

    def __init__(
        self,
        stages: Stages = STAGES,
        timeout: float = HANG_TIMEOUT_S,
        pids: Mapping[str, int] | None = None,
        eyes: str | None = None,
    ):
        self.stages = tuple(stages)
        self.eyes = eyes
        self.timeout = timeout
        self.pids = dict(pids or {})
        self.progress: dict[str, tuple[int, float]] = {}
        self.pace_s = 0.0  # the longest gap between two samples of one stage seen so far [s]
        self.cpu: dict[str, deque[tuple[float, float]]] = {}  # node -> (when, CPU seconds) readings
        self.last_check: float | None = None
        self.slow: set[str] = set()  # stages found slow (not hung) past the limit, once each

    @property
    def limit_s(self) -> float:
        """The silence that may mean a hang: the setting, or more when the run's pace is slower."""
        return max(self.timeout, PACE_FACTOR * self.pace_s)

    def reset(self, counts: Mapping[str, int], now: float) -> None:
        """Start watching: every stage's count as of ``now`` (monotonic seconds)."""
        self.progress = {node: (stage_count(counts, topics), now) for node, topics in self.stages}
        self.last_check = now
        # CPU readings from the same moment as the counts: a stage silent past the limit is then always
        # judged by its CPU (read first at the next check, a busy one was blamed "by its messages")
        self._note_cpu(now)

    def _note_cpu(self, now: float) -> None:
        keep = SLOW_MAX_FACTOR * self.limit_s
        for node, pid in self.pids.items():
            stat = proc_stat.read(pid)
            if stat is None:
                continue
            readings = self.cpu.setdefault(node, deque())
            readings.append((now, stat.cpu_s))
            while len(readings) > 2 and readings[1][0] < now - keep:
                readings.popleft()

    def _cpu_over(self, node: str, window: float, now: float) -> float | None:
        """CPU seconds ``node`` used over the last ``window`` seconds (None: not known)."""
        readings = self.cpu.get(node)
        if not readings or readings[0][0] > now - window + 0.5:
            return None
        then = next((c for t, c in reversed(readings) if t <= now - window), readings[0][1])
        return readings[-1][1] - then

    def check(self, counts: Mapping[str, int], now: float) -> None:
        """Note the stages that moved since the last call; raise if one has not for :attr:`limit_s` and is hung.

        Parameters
        ----------
        counts : mapping
            Messages received so far per topic.
        now : float
            Monotonic seconds.

        Raises
        ------
        RunFailure
            ``hung=True``, naming :func:`hung_stage`, every stage's count, why the process is taken for
            hung and the setting that changes the limit.
        """
        if not self.progress:
            self.reset(counts, now)
        if self.last_check is not None and now - self.last_check > WATCHER_PAUSE_S:
            # the watcher itself did not run (paused): the silence it missed is nobody's
            gap = now - self.last_check
            self.progress = {n: (c, t + gap) for n, (c, t) in self.progress.items()}
        self.last_check = now
        for node, topics in self.stages:
            c = stage_count(counts, topics)
            if c != self.progress[node][0]:
                self.pace_s = max(self.pace_s, now - self.progress[node][1])
                self.progress[node] = (c, now)
        self._note_cpu(now)
        stalled = min(t for _, t in self.progress.values())
        silent = now - stalled
        limit = self.limit_s
        if silent <= limit:
            return
        blamed = hung_stage(counts, self.stages)
        why = self._why_hung(blamed, silent, limit, now)
        if why is None:
            return  # slow, not hung
        raise RunFailure(
            blamed,
            f"stopped answering: no progress for {silent:.1f} s (samples finished: "
            + ", ".join(f"{n} {stage_count(counts, t)}" for n, t in self.stages)
            + f"); {why}; the limit: {limit:g} s, {hang_hint(self.timeout)}",
            hung=True,
        )

    def _why_hung(self, node: str, silent: float, limit: float, now: float) -> str | None:
        """Why ``node`` is taken for hung, or None while it is only slow (its process uses CPU)."""
        pid = self.pids.get(node)
        stat = proc_stat.read(pid) if pid is not None else None
        if stat is None:
            return "its process could not be examined" if pid is not None else "judged by its messages"
        if stat.stopped:
            return f"its process is stopped (state {stat.state}: SIGSTOP?)"
        used = self._cpu_over(node, limit, now)
        if used is None:
            return "judged by its messages (no CPU readings yet)"
        if used < BUSY_CPU_FRACTION * limit:
            # the recorder judged as a stage is, over the last limit: busy now and seeing no stage move,
            # perhaps behind (a flood); one that sees the others move is not behind (a real-time run goes on
            # around a stage that hangs)
            seeing = self._cpu_over(self.eyes, limit, now) if self.eyes is not None else None
            saw_any = max(t for _, t in self.progress.values()) > now - limit
            if self.eyes is not None and not saw_any and seeing is not None and seeing >= BUSY_CPU_FRACTION * limit:
                if silent <= SLOW_MAX_FACTOR * limit:
                    self.slow.add(self.eyes)  # the recorder busy: perhaps behind, the stage unseen
                    return None
                return (
                    f"its process used {used:.2f} s of CPU in the last {limit:g} s (blocked, not busy), and "
                    f"the recorder ({self.eyes}), busy ({seeing:.2f} s of CPU in the last {limit:g} s), saw no sample "
                    f"in {SLOW_MAX_FACTOR:g} limits"
                )
            return f"its process used {used:.2f} s of CPU in the last {limit:g} s (blocked, not busy)"
        if silent > SLOW_MAX_FACTOR * limit:
            return f"its process is busy ({used:.2f} s of CPU in {limit:g} s) but finished no sample"
        self.slow.add(node)
        return None
