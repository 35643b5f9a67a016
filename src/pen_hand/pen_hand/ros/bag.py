"""A run's bag read back: the trajectory and the summary figures from the recorded messages.

:func:`summary_from_bag` reads ``<run>/bag`` with ``rosbags`` (not the
orchestrator's memory), rebuilds every sample's truth, perception, estimate
and command with the very decoders the nodes use
(``*/ros_conversions.py``) and computes :meth:`pen_hand.core.inprocess.Trajectory.summary`
on it plus the message count of every topic: the figures ``summary.json``
holds.  :func:`trajectory_from_messages` is the shared part; the orchestrator
feeds it the messages it recorded, deserialised by rclpy.

Graph-specific figures: ``wall_s`` is the recorded time from the first
``/clock`` to the last command (receive times in the bag), ``q_max`` and
``theta_max`` come from the 100 Hz truth (the bag has no 1 kHz rows; an
in-process run with ``record_rate_hz=None`` computes them the same way).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Iterable

import numpy as np
import yaml

from pen_common.ros import graph
from pen_common.core.params import Config, load_config

PER_SAMPLE = [t.name for t in graph.TOPICS if t.per_sample]
TRUTH_TOPICS = ("/sim/joint_states", "/sim/contacts", "/sim/fingertip/upper/wrench",
                "/sim/fingertip/lower/wrench", "/sim/pen/accel")
PERCEPTION_TOPICS = ("/joint_states", "/fingertip/upper/wrench", "/fingertip/lower/wrench", "/tactile/contacts")
ESTIMATE_TOPICS = ("/pen/pose_estimate", "/pen/twist_estimate", "/pen/estimate_status")


def _stamp(msg) -> int:
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def trajectory_from_messages(messages: Iterable[tuple[str, int, object]], cfg: Config,
                             outcome: dict | None = None):
    """Trajectory of a graph run from its messages.

    Parameters
    ----------
    messages : iterable of (topic, receive time [ns], message)
        In receive order; rclpy or rosbags messages.
    cfg : Config
        The run's configuration (``config.yaml`` of the run folder).
    outcome : dict, optional
        The simulator's ``pen_sim: run`` values; found among ``messages`` when
        not given.

    Returns
    -------
    (Trajectory, counts, extras)
        ``counts``: messages per topic; ``extras``: ``wall_s`` and the
        outcome used.
    """
    from pen_controller_node.core.controller import ImpedanceController
    from pen_controller_node.ros.conversions import command_from_message
    from pen_estimator_node.ros.conversions import estimate_from_messages
    from pen_hand.core.inprocess import (COMMAND_FIELDS, ESTIMATE_FIELDS, PERCEPTION_FIELDS, REFERENCE_FIELDS,
                                    TRUTH_FIELDS, Trajectory, _columns, _truth_row)
    from pen_common.ros.conversions import parse_value, perception_from_messages
    from pen_sim_node.ros.conversions import truth_from_messages

    counts = {t.name: 0 for t in graph.TOPICS}
    counts.update({name: 0 for name, _ in graph.INFRASTRUCTURE_TOPICS})
    by_stamp: dict[str, dict[int, object]] = {name: {} for name in TRUTH_TOPICS + PERCEPTION_TOPICS + ESTIMATE_TOPICS}
    commands = []
    first_clock = last_command = None
    found_outcome = None
    last_held = None
    for topic, t_recv, msg in messages:
        counts[topic] = counts.get(topic, 0) + 1
        if topic in by_stamp:
            by_stamp[topic][_stamp(msg)] = msg
        elif topic == graph.COMMAND_TOPIC:
            commands.append(msg)
            last_command = t_recv
        elif topic == graph.CLOCK_TOPIC:
            if first_clock is None:
                first_clock = t_recv
        elif topic == graph.DIAGNOSTICS_TOPIC:
            for s in msg.status:
                if s.name == graph.RUN_STATUS:
                    found_outcome = {kv.key: parse_value(kv.value) for kv in s.values}
                elif s.name == graph.GRASP_STATUS:
                    for kv in s.values:
                        if kv.key == "commands_held":
                            last_held = parse_value(kv.value)
    if outcome is None:
        # an unbounded (--keep-alive) run has no end-of-run status: the last grasp status counts
        outcome = found_outcome or {"commands_held": last_held}
    stamps = sorted(by_stamp["/sim/joint_states"])
    controller = ImpedanceController(cfg)
    t_rows, truth_rows, per_rows, est_rows, cmd_rows, ref_rows = [], [], [], [], [], []
    nan_cmd = [math.nan] * len(COMMAND_FIELDS)
    for i, s in enumerate(stamps):
        try:
            truth = truth_from_messages(*(by_stamp[name][s] for name in TRUTH_TOPICS))
            perception = perception_from_messages(*(by_stamp[name][s] for name in PERCEPTION_TOPICS))
            estimate = estimate_from_messages(*(by_stamp[name][s] for name in ESTIMATE_TOPICS))
        except KeyError:
            break           # the run was cut in the middle of this sample
        t_rows.append(truth.t_ns * 1e-9)
        truth_rows.append(_truth_row(truth))
        per_rows.append(list(perception.__dict__.values()))
        est_rows.append(list(estimate.__dict__.values()))
        cmd_rows.append(list(command_from_message(commands[i]).__dict__.values()) if i < len(commands) else nan_cmd)
        ref_rows.append(controller.reference(truth.t_ns * 1e-9))
    wall = (last_command - first_clock) * 1e-9 if first_clock is not None and last_command is not None else 0.0
    traj = Trajectory(
        t=np.asarray(t_rows),
        truth=_columns(truth_rows, TRUTH_FIELDS),
        perception=_columns(per_rows, PERCEPTION_FIELDS),
        estimate=_columns(est_rows, ESTIMATE_FIELDS),
        command=_columns(cmd_rows, COMMAND_FIELDS),
        reference=_columns(ref_rows, REFERENCE_FIELDS),
        fine={},
        pen_lost=bool(outcome.get("pen_lost", False)),
        t_lost=outcome.get("t_lost"),
        lost_reason=outcome.get("lost_reason"),
        fault=outcome.get("fault"),
        wall_s=wall,
        t_end=outcome.get("t_end"),
        config_yaml=yaml.safe_dump(cfg.to_yaml_dict(), sort_keys=False),
        meta={"source": "node graph"},
    )
    return traj, counts, {"wall_s": wall, "outcome": outcome}


def summary_of(traj, counts: dict, outcome: dict) -> dict:
    """The figures of summary.json that the messages determine."""
    s = traj.summary()
    s["message_counts"] = dict(counts)
    s["commands_held"] = outcome.get("commands_held")
    return s


def read_messages(bag_path: str | Path):
    """(topic, receive time, message) of every message of a bag, in bag order (rosbags)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(Path(bag_path)) as reader:
        for conn, t, raw in reader.messages():
            yield conn.topic, t, typestore.deserialize_cdr(raw, conn.msgtype)


def load_run_config(run_dir: str | Path) -> Config:
    return load_config(Path(run_dir) / "config.yaml")


def summary_from_bag(run_dir: str | Path) -> dict:
    """Recompute a run's summary figures from its bag alone (and its config.yaml).

    Returns the keys of :meth:`pen_hand.core.inprocess.Trajectory.summary` plus
    ``message_counts`` and ``commands_held``.
    """
    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir)
    traj, counts, extras = trajectory_from_messages(read_messages(run_dir / "bag"), cfg)
    return summary_of(traj, counts, extras["outcome"])


def trajectory_from_bag(run_dir: str | Path):
    """The :class:`~pen_hand.core.inprocess.Trajectory` of a run, from its bag."""
    run_dir = Path(run_dir)
    traj, _, _ = trajectory_from_messages(read_messages(run_dir / "bag"), load_run_config(run_dir))
    return traj


def read_summary(run_dir: str | Path) -> dict:
    return json.loads((Path(run_dir) / "summary.json").read_text())
