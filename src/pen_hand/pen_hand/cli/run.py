"""`pen-hand run`: the default oscillation (or any configuration), in-process or as the node graph."""

from __future__ import annotations

from pen_common.ros import graph

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): after the drop
ORDER = 20

EXAMPLE = """\
pen-hand run --in-process
pen-hand run --in-process --set reference.frequency=12 --duration 2 --json"""


def register(subparsers) -> None:
    from pen_hand.cli import add_config_arguments

    p = subparsers.add_parser(
        "run",
        help="run the closed loop (plant, sensors, estimator, controller) and summarise it",
        description="Run the pen oscillation q_r = A sin(ωt) (default A = 0.7 rad, ω = 19 rad/s, 5 s). "
        "With --in-process the four cores run in this process without ROS "
        "(pen_hand.core.inprocess.run); otherwise the node graph runs (pen_hand.ros.orchestrator). "
        "The trajectory (every state, perceived variable, estimate, reference and command) is "
        "saved as trajectory.npz in the run folder with summary.json and the config used "
        "(a graph run also keeps its bag; its trajectory holds the 100 Hz samples).",
        epilog="example: pen-hand run --in-process | pen-hand run --in-process --set reference.frequency=12 --json",
        allow_abbrev=False,  # --realtim is a typo, not --realtime
    )
    p.add_argument("--in-process", action="store_true", help="run without ROS, in this process")
    add_config_arguments(p, example="reference.frequency=12")
    p.add_argument(
        "--duration", metavar="S", default=None, help="simulated seconds (default: pen_hand.duration of the config)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="run folder (default: runs/<timestamp>-inprocess/, or the graph runner's; never overwritten)",
    )
    p.add_argument("--progress", action="store_true", help="show a progress bar of the simulated samples")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="node graph only: pace the simulation clock by the wall clock instead of lockstep; "
        "runs the delay-tolerant controller (pen_controller.kind=predictive) unless --set chooses",
    )
    p.add_argument(
        "--keep-alive",
        action="store_true",
        help="node graph only: run in real time until Ctrl-C (for ros2 topic echo and the like)",
    )
    p.add_argument(
        "--rt-priority",
        metavar="N",
        type=int,
        default=None,
        help="with --realtime/--keep-alive: run the four nodes SCHED_FIFO at priority N (1-99), as "
        "ros2_control runs its loop; needs CAP_SYS_NICE or `ulimit -r` >= N, else said and ignored "
        "(default: normal priority)",
    )
    p.add_argument(
        "--foxglove",
        action="store_true",
        help="node graph only: serve every topic over the Foxglove WebSocket protocol while the run lasts "
        "(ws://127.0.0.1:8765; in Foxglove: Open connection, Foxglove WebSocket; layout "
        "config/foxglove/pen_hand_layout.json); best with --keep-alive",
    )
    p.add_argument(
        "--foxglove-port",
        metavar="PORT",
        default=None,
        help="with --foxglove: the TCP port, 0-65535 (default 8765; 0: any free port, printed)",
    )
    p.add_argument(
        "--network",
        choices=("localhost", "subnet"),
        default=None,
        help="node graph only: where its DDS traffic may go. localhost (default): loopback and shared "
        "memory only, ROS_STATIC_PEERS ignored; subnet: Fast DDS's defaults (every interface, multicast "
        "discovery, ROS_STATIC_PEERS honoured), to reach the graph from another machine deliberately",
    )
    p.set_defaults(func=main)


#: the controller of a real-time run when none is asked for (one home: the graph's table, the launch file's too)
REALTIME_KIND = graph.REALTIME_CONTROLLER


def _sets_controller_kind(overrides) -> bool:
    """Whether ``--set`` chose the controller."""
    from pen_common.core.params import resolve_key

    return any(resolve_key(o.partition("=")[0].strip()) == ("pen_controller", "kind") for o in overrides or ())


def format_summary(s: dict, folder=None) -> str:
    """The human-readable summary of a run."""
    lines = [
        f"closed loop in-process: {s['duration_sim_s']:.3f} s simulated in {s['wall_s']:.3f} s wall "
        f"({s['realtime_factor']:.1f}x real time)",
        f"  q_max     = {s['q_max']:.4f} rad   (max |pen angle|)",
        f"  theta_max = {s['theta_max']:.4f} rad   (max |wrist angle|)",
    ]
    if s.get("fault"):
        lines.append(f"  plant fault: {s['fault']}")
    if s.get("runaway"):
        lines.append(f"  RUNAWAY: the state left its physical bounds: {s['runaway']}")
    if s["pen_lost"]:
        lines.append(f"  pen LOST at t = {s['t_lost']:.3f} s: {s['lost_reason']}")
    elif not s.get("runaway"):
        lines.append("  pen kept for the whole run")
    lines.append(
        f"  estimator: rms |q̂ - q| = {s['estimator_rms_q_err']:.3g} rad, "
        f"rms |p̂ - p| = {s['estimator_rms_pos_err'] * 1e3:.3g} mm, "
        f"pen felt in {100 * s['detected_fraction']:.1f} % of samples"
    )
    if folder is not None:
        lines.append(f"  saved: {folder}/trajectory.npz, summary.json, config.yaml")
    return "\n".join(lines)


def _is_the_command() -> bool:
    """Whether this process is the ``pen-hand`` command itself (not a caller of :func:`main` in its own
    process): its run then leaves Ctrl-C, SIGTERM and SIGHUP ignored once the exit code is decided and
    said, so the exit code follows the first cause, never a late signal (issue 11;
    :class:`pen_hand.ros.run_setup.Interrupts`)."""
    import os
    import sys

    prog = os.path.normpath(sys.argv[0] if sys.argv else "")
    return os.path.basename(prog) == "pen-hand" or prog.endswith(os.path.join("pen_hand", "__main__.py"))


def _named(path, write) -> None:
    """``write(path)``; an OSError that does not name its file (numpy's zip writer) is given ``path``."""
    try:
        write(path)
    except OSError as exc:
        if exc.filename is None:
            exc.filename = str(path)
        raise


def _foxglove_port(args) -> int | None:
    """The Foxglove server's port of ``--foxglove``/``--foxglove-port`` (None: no server); checked."""
    if args.foxglove_port is not None and not args.foxglove:
        raise ValueError(f"--foxglove-port {args.foxglove_port!r}: applies with --foxglove only (add it)")
    if not args.foxglove:
        return None
    if args.in_process:
        raise ValueError("--foxglove serves the node graph's topics: it applies without --in-process only")
    from pen_hand.ros.foxglove_bridge import DEFAULT_PORT, check_port

    return check_port(args.foxglove_port if args.foxglove_port is not None else DEFAULT_PORT)


def main(args) -> int:

    from pen_common.core.params import check_duration, load_config

    # every input is checked before anything runs
    cfg = load_config(args.config, args.set)
    if args.duration is not None:
        # applied to the configuration, as the graph's run does (pen_hand.ros.run_options): the wall-time rule
        # sees it, and the run folder's config.yaml holds the duration that ran
        cfg = cfg.with_overrides({"pen_hand.duration": check_duration(args.duration)})
    duration = cfg.get("pen_hand.duration")
    foxglove_port = _foxglove_port(args)
    if args.rt_priority is not None:
        if not 1 <= args.rt_priority <= 99:
            raise ValueError(f"--rt-priority {args.rt_priority}: allowed: 1 to 99 (SCHED_FIFO priorities)")
        if not (args.realtime or args.keep_alive):
            raise ValueError("--rt-priority applies to --realtime or --keep-alive runs (lockstep needs no priority)")
    if not args.in_process:
        from pen_hand.ros.domain import check_rmw

        # before rclpy is imported: loading rcl with an rmw it cannot find ends the process (exit 102)
        check_rmw(args.network or "localhost")
        from pen_hand.ros.orchestrator import run_graph

        if (args.realtime or args.keep_alive) and not _sets_controller_kind(args.set):
            # real timing (latency, jitter) loses the study's controller within seconds; the real-time
            # graph runs the delay-tolerant one unless asked otherwise (docs/guide.md, "Controllers and time")
            cfg = cfg.with_overrides({"pen_controller.kind": REALTIME_KIND})
            if not args.json:
                print(
                    f"pen-hand: real time: controller '{REALTIME_KIND}' (the delay-tolerant one; "
                    f"--set pen_controller.kind=study for the study's)",
                    flush=True,
                )
        code = run_graph(
            cfg,
            duration=duration,
            out=args.out,
            realtime=args.realtime,
            keep_alive=args.keep_alive,
            quiet=args.json,
            progress=args.progress,
            foxglove_port=foxglove_port,
            network=args.network or "localhost",
            rt_priority=args.rt_priority or 0,
            ignore_signals_after=_is_the_command(),
        )
        return code

    if args.realtime or args.keep_alive:
        raise ValueError("--realtime and --keep-alive apply to the node graph only (drop --in-process)")
    if args.network is not None:
        raise ValueError("--network applies to the node graph only (drop --in-process)")
    import json

    from pen_hand.core.inprocess import run
    from pen_hand.core.runaway import runaway_reason
    from pen_hand.core.runfolder import new_run_folder, write_first_file

    folder = new_run_folder(args.out, "inprocess")
    write_first_file(folder, "config.yaml", cfg.write)  # a full disk is found now, not after the run
    traj = run(cfg, duration=duration, progress=args.progress)
    summary = traj.summary()
    bounds = cfg.run.runaway
    summary["runaway"] = runaway_reason(traj, bounds.max_pen_angle, bounds.max_wrist_speed)
    summary["run_folder"] = str(folder)
    _named(folder / "trajectory.npz", traj.save)  # a disk that fills now: one line naming the file (pen_hand.cli)
    _named(folder / "summary.json", lambda p: p.write_text(json.dumps(summary, indent=2) + "\n"))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary, folder))
    # a runaway fails a run that would otherwise say the pen was kept; a lost pen is the outcome either way
    return 1 if summary["fault"] or (summary["runaway"] and not summary["pen_lost"]) else 0
