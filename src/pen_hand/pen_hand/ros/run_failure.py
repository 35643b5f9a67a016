"""How a node-graph run failed: the one exception every orchestration part raises.

:class:`RunFailure` names the node that died or hung (or none, when the graph
as a whole could not run); :func:`failure_record` is its form in
``summary.json``; :func:`recording_stopped` is the failure of a run whose bag
could not be written.  No rclpy.
"""

from __future__ import annotations

__all__ = ["RunFailure", "failure_record", "recording_stopped"]


class RunFailure(RuntimeError):
    """A node died or hung (``node``), or the graph could not run (``node`` None).

    Parameters
    ----------
    node : str or None
        The node (``pen_sim``, ...) to blame, or None for the run as a whole.
    reason : str
        What happened, in words (printed and written to ``summary.json``).
    hung : bool
        True when the node stopped answering (it is then SIGKILLed at once).
    """

    def __init__(self, node: str | None, reason: str, hung: bool = False):
        super().__init__(f"{node}: {reason}" if node else reason)
        self.node = node
        self.reason = reason
        self.hung = hung

    @property
    def kind(self) -> str:
        """``"hung"``, ``"died"`` (a node is named) or ``"run"`` (none is)."""
        return "hung" if self.hung else "died" if self.node else "run"


def failure_record(failure: RunFailure | None, *, with_kind: bool = True) -> dict | None:
    """The ``failure`` entry of ``summary.json``.

    Parameters
    ----------
    failure : RunFailure or None
        The run's failure, if any.
    with_kind : bool
        Include ``kind`` (the full summary does; the minimal one written when
        no figures could be computed does not).

    Returns
    -------
    dict or None
        ``{"node", "reason"[, "kind"]}``, or None when the run did not fail.
    """
    if failure is None:
        return None
    record = {"node": failure.node, "reason": failure.reason}
    if with_kind:
        record["kind"] = failure.kind
    return record


def recording_stopped(recorder) -> str:
    """The failure of a run whose bag could not be written, in one line (path, error, free space).

    Parameters
    ----------
    recorder : pen_hand.ros.recorder.Recorder
        Its ``write_error`` is set.
    """
    state = (
        "the bag is closed with what reached it"
        if recorder.bag_closed
        else f"the bag needs: pen-hand bag repair {recorder.bag_path.parent}"
    )
    return f"recording stopped: {recorder.write_error}; {state}"
