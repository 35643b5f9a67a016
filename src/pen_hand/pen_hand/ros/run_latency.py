"""Where a graph run's time goes, sample by sample: latency figures of ``summary.json``.

From the recorder's receive times: :func:`hop_latencies_ms` (hop by hop,
:data:`HOPS`); from the nodes' own wall-clock notes (``logs/<node>.timing.json``):
:func:`tick_latencies_ms` (a sample sent by ``pen_sim`` to its command back there),
:func:`stage_latencies_ms` (:data:`STAGES`) and :func:`controller_notes_ms`.  No rclpy.
"""

from __future__ import annotations

import bisect
import json
import math
import statistics
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pen_common.ros import graph
from pen_common.ros.stamps import stamp_ns

__all__ = [
    "percentiles",
    "latency_stats_ms",
    "tick_latencies_ms",
    "HOPS",
    "hop_latencies_ms",
    "STAGES",
    "stage_latencies_ms",
    "controller_notes_ms",
    "superseded_counts",
]

#: the pipeline's hops, each as (name, the topic that starts it, the topic that ends it); a sample's
#: stage is done when its last output is out (pen_sim publishes /clock first and the lower
#: fingertip's wrench last of what pen_sensors needs; pen_sensors /tactile/contacts last; ...)
HOPS = (
    ("sim: /clock -> truth out", graph.CLOCK_TOPIC, "/sim/fingertip/lower/wrench"),
    ("sensors: truth -> perception", "/sim/fingertip/lower/wrench", "/tactile/contacts"),
    ("estimator: perception -> estimate", "/tactile/contacts", "/pen/estimate_status"),
    ("controller: estimate -> command", "/pen/estimate_status", graph.STAMPED_COMMAND_TOPIC),
    ("hand: command -> next period", graph.STAMPED_COMMAND_TOPIC, graph.CLOCK_TOPIC),
)


def percentiles(values: Iterable[float]) -> tuple[float, float]:
    """Median and 99th percentile of ``values`` (NaN, NaN when there are none).

    Parameters
    ----------
    values : iterable of float

    Returns
    -------
    (p50, p99) : tuple of float
    """
    values = list(values)
    if not values:
        return math.nan, math.nan
    a = np.asarray(values)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def latency_stats_ms(durations_ns) -> dict[str, float]:
    """``{"p50", "p99", "p99.9", "max"}`` [ms] and ``"n"`` of durations in integer nanoseconds."""
    ms = np.asarray(durations_ns, dtype=float) * 1e-6
    return {
        "p50": float(np.percentile(ms, 50)),
        "p99": float(np.percentile(ms, 99)),
        "p99.9": float(np.percentile(ms, 99.9)),
        "max": float(ms.max()),
        "n": int(ms.size),
    }


def tick_latencies_ms(folder: Path) -> list[float]:
    """Per answered sample: ``pen_sim`` sends it -> the command that answers it is back at ``pen_sim`` [ms].

    The graph's reaction time, sample by sample: from ``pen_sim``'s "out" mark of a sample (its
    ``/clock`` and truth published) to its "command_in" mark of the command the controller stamped
    for that sample (the controller's ``command_stamp`` note), both in ``logs/<node>.timing.json``
    and both taken by ``pen_sim`` on one clock, so a run that loses samples or adds commands (the
    real-time control clock's bridged ones) cannot shift the pairing.  Never negative: a command
    answers a sample already sent; when another command of the same stamp (a bridged one) arrived
    first, its arrival is the one noted, and a mark order inverted by that is counted as 0.  Samples
    the controller did not answer are not counted; empty when a node wrote no notes.
    """
    rows = _timing_rows(folder)
    ctl, sim = rows.get("pen_controller", {}), rows.get("pen_sim", {})
    out = []
    for stamp, notes in sorted(ctl.items()):
        c = notes.get("command_stamp")
        sent = sim.get(stamp, {}).get("out")
        back = None if c is None else sim.get(c, {}).get("command_in")
        if sent is not None and back is not None:
            out.append(max(0, back - sent) * 1e-6)
    return out


def superseded_counts(folder: Path) -> dict[str, int]:
    """Per node with a timing log, the samples it dropped unfinished and never completed (``superseded``:
    real time, a stage behind after a stall; ``pen_common.ros.node_shell.subscribe_synced``)."""
    return {
        node: sum(1 for marks in rows.values() if "superseded" in marks and "out" not in marks)
        for node, rows in _timing_rows(folder).items()
    }


def _timing_rows(folder: Path) -> dict[str, dict[int, dict[str, int]]]:
    """Each node's ``logs/<node>.timing.json`` rows by sample stamp (a node that wrote none: absent)."""
    rows: dict[str, dict[int, dict[str, int]]] = {}
    for node in graph.NODES:
        path = Path(folder) / "logs" / f"{node}.timing.json"
        try:
            rows[node] = {int(s): v for s, v in json.loads(path.read_text())["rows"]}
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return rows


def hop_latencies_ms(messages: Iterable[tuple[str, int, Any]]) -> dict[str, dict[str, float]]:
    """Where a sample's time goes, hop by hop (:data:`HOPS`), from the recorder's receive times [ms].

    One observer (the recorder) times every message, so its own delivery
    latency is in both ends of a hop.  The first three hops pair the
    messages of one sample by stamp (a perception's stamp is the truth's when
    no simulated sensory delay is set); a command is paired with the latest
    estimate received before it, and the hand's hop ends at the first
    ``/clock`` after the command (the period that applies it).

    Returns
    -------
    dict
        ``{hop: {"p50": ms, "p99": ms, "max": ms, "n": count}}``; empty when nothing was recorded.
    """
    recv: dict[str, dict[int, int]] = {}
    order: dict[str, list[int]] = {}
    for topic, t, msg in messages:
        order.setdefault(topic, []).append(t)
        if topic == graph.CLOCK_TOPIC:
            s = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        elif hasattr(msg, "header"):
            s = stamp_ns(msg)
        else:
            continue
        recv.setdefault(topic, {}).setdefault(s, t)
    out: dict[str, dict[str, float]] = {}
    for name, a, b in HOPS:
        if a not in recv or b not in recv:
            continue
        if b == graph.STAMPED_COMMAND_TOPIC or b == graph.CLOCK_TOPIC and a == graph.STAMPED_COMMAND_TOPIC:
            starts = sorted(recv[a].values())
            ends = sorted(order.get(b, []))
            d = []
            for t_end in ends if b == graph.STAMPED_COMMAND_TOPIC else []:
                i = bisect.bisect_right(starts, t_end) - 1
                if i >= 0:
                    d.append(t_end - starts[i])
            for t_start in starts if b == graph.CLOCK_TOPIC else []:
                j = bisect.bisect_right(ends, t_start)
                if j < len(ends):
                    d.append(ends[j] - t_start)
        else:
            d = [recv[b][s] - t0 for s, t0 in recv[a].items() if s in recv[b]]
        if d:
            out[name] = latency_stats_ms(d)
    return out


#: the pipeline's stages and hops, per sample, from the nodes' own wall-clock notes: (name, (node, mark)
#: that starts it, (node, mark) that ends it); a command's marks at pen_sim are keyed by its own stamp
STAGES = (
    ("truth: pen_sim -> pen_sensors", ("pen_sim", "out"), ("pen_sensors", "in")),
    ("pen_sensors (sensing, section 3.3)", ("pen_sensors", "in"), ("pen_sensors", "out")),
    ("perception: pen_sensors -> pen_estimator", ("pen_sensors", "out"), ("pen_estimator", "in")),
    ("pen_estimator (eqs 4.1-4.18)", ("pen_estimator", "in"), ("pen_estimator", "out")),
    ("estimate: pen_estimator -> pen_controller", ("pen_estimator", "out"), ("pen_controller", "in")),
    ("pen_controller", ("pen_controller", "in"), ("pen_controller", "out")),
    ("command: pen_controller -> pen_sim", ("pen_controller", "out"), ("pen_sim", "command_in")),
    ("pen_sim: command held until its period", ("pen_sim", "command_in"), ("pen_sim", "command_applied")),
    ("total: sample out -> its command applied", ("pen_sim", "out"), ("pen_sim", "command_applied")),
)


def stage_latencies_ms(folder: Path) -> dict[str, dict[str, float]]:
    """Per stage and hop of :data:`STAGES`: p50, p99, max [ms] and the samples counted.

    Joins the nodes' ``logs/<node>.timing.json`` (written when they stop) by
    the sample's stamp; the command's marks at ``pen_sim`` by the command
    stamp the controller noted for that sample.  A node that did not stop
    cleanly wrote nothing: its stages are missing.
    """
    rows = _timing_rows(folder)
    ctl = rows.get("pen_controller", {})
    sim = rows.get("pen_sim", {})

    def at(node: str, mark: str, stamp: int):
        if node == "pen_sim" and mark.startswith("command"):
            c = ctl.get(stamp, {}).get("command_stamp")
            return None if c is None else sim.get(c, {}).get(mark)
        return rows.get(node, {}).get(stamp, {}).get(mark)

    out: dict[str, dict[str, float]] = {}
    stamps = sorted(rows.get("pen_sensors", {}))
    for name, (n0, m0), (n1, m1) in STAGES:
        d = []
        for s in stamps:
            a, b = at(n0, m0, s), at(n1, m1, s)
            if a is not None and b is not None:
                d.append(b - a)
        if d:
            out[name] = latency_stats_ms(d)
    return out


def controller_notes_ms(folder: Path) -> dict[str, dict[str, float]]:
    """The controller's per-sample notes ending in ``_ns`` (``Controller.notes``: the predictive
    controller's ``motor_latency_ns`` and ``horizon_ns``) from ``logs/pen_controller.timing.json``,
    as {name without ``_ns``: {p50, min, max, last, n}} in ms; empty when it noted none or wrote nothing."""
    path = Path(folder) / "logs" / "pen_controller.timing.json"
    try:
        rows = json.loads(path.read_text())["rows"]
    except (OSError, ValueError, KeyError):
        return {}
    series: dict[str, list[float]] = {}
    for _, marks in sorted(rows, key=lambda r: int(r[0])):
        for name, value in marks.items():
            if name.endswith("_ns") and name != "command_stamp":
                series.setdefault(name[: -len("_ns")], []).append(value * 1e-6)
    return {
        name: {
            "p50": float(statistics.median(v)),
            "min": float(min(v)),
            "max": float(max(v)),
            "last": float(v[-1]),
            "n": len(v),
        }
        for name, v in series.items()
    }
