"""Speed of the lockstep node graph: the whole ``pen-hand run`` command for 5 s of
sim time through the four-process graph in at most 3 s, of which the stepping at
most 1 s and the start-up (the processes' start to the first /clock) at most 1 s,
on this 2-core machine (the speed issue's targets; before it, 3 s of wall after
start-up and a start-up of at most 5 s).

    python benchmarks/graph_speed.py [--repeat N] [--duration S] [--executor events|single] [--no-barrier] [--node-server]
                                     [--delivery thread|executor|both]

Each repeat is one ``pen-hand run`` (lockstep, a fresh run folder in a temp
dir): four node processes plus the recorder, over DDS on loopback.  With
``--node-server`` a node server (``pen_hand.ros.node_server``) is started and
warmed first, and every repeat has it fork the five processes
(``$PEN_HAND_NODE_SERVER``): what a user who keeps one running waits for.

* ``startup_s``: orchestrator start of the processes -> first /clock recorded
  (imports, DDS discovery, every endpoint matched);
* ``wall_s``: first /clock -> last command recorded (the run itself);
* ``tick_latency_ms_p50/_p99``: per sample, /clock received -> that sample's
  command received, at the recorder: the pipeline sim -> sensors -> estimator
  -> controller -> (recorder) latency;
* ``budget_s``: the whole command, step by step, from the wall-clock marks the
  run writes into ``summary.json``'s ``timing`` (``at_unix_s``, ``steps_s``) and
  this script's own launch and exit times: ``imports`` (interpreter, imports,
  configuration: launch -> the run entered), ``process_start`` (the four
  processes forked and imported, up to the start barrier's go), ``discovery``
  (rclpy and the recorder, DDS discovery, every endpoint matched, the first
  /clock), ``stepping``, ``drain`` (the recorder catching up), ``stop`` (every
  process stopped), ``bag_close``, ``summary`` (decoding the recorded messages,
  the figures), ``trajectory_rebuild`` (every sample's record, trajectory.npz),
  ``exit`` (summary written, rclpy shut down, the process gone), ``other``
  (the rest: the run folder, domain); they add up to ``command_s``;
* ``stepping_ms_per_sample`` and ``hop_ms_p50``: the stepping per sample, and
  per hop of a sample the nodes' own wall-clock notes (``hop_latency_ms``);
* ``cpu_s_per_sim_s``: per process (the four nodes and the recorder ``pen_hand``)
  and in ``total``, CPU seconds (user + system, ``/proc/<pid>/stat``, read every
  :data:`CPU_POLL_S` by this script) spent while the graph stepped (the run's
  ``connected`` -> ``final_word`` marks, readings interpolated to them) per
  simulated second; ``cpu_s_whole`` per process: its whole life's CPU seconds
  (imports and start-up included), its last reading before it ended.

* ``--delivery both``: every repeat twice in turn, the nodes' per-sample callbacks on their taking
  threads and then on their executors' (``$PEN_HAND_DELIVERY``); ``delivery_ratio`` gives thread over
  executor per pair and the pairs' median, for the stepping per sample, the CPU per simulated second
  and the sample's way round the loop (the headline figures are the thread delivery's).

Prints each repeat; last line JSON with wall_s, startup_s, tick_latency_ms_p50,
tick_latency_ms_p99, budget_s, stepping_ms_per_sample, hop_ms_p50 (the median
repeat by wall_s), cpu_s_per_sim_s (per process, the median repeat by total),
the load average, targets, ok, and each repeat's figures.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pen_common.ros import graph
from pen_common.ros.identified import DELIVERY_ENV
from pen_hand.ros import proc_stat
from pen_hand.ros.served_process import NODE_SERVER_ENV

#: the targets [s]: the whole command, its stepping, its start-up (``startup_s``)
COMMAND_TARGET_S, STEPPING_TARGET_S, STARTUP_TARGET_S = 3.0, 1.0, 1.0

#: the budget's parts, each the sum of the run's own steps (``summary.json``'s ``timing.steps_s``)
BUDGET_PARTS = {
    "process_start": ("process_start", "node_imports"),
    "discovery": ("discovery",),
    "stepping": ("stepping",),
    "drain": ("drain",),
    "stop": ("stop_nodes", "stop_recorder"),
    "bag_close": ("bag_close",),
    "summary": ("decode", "summary"),
    "trajectory_rebuild": ("trajectory_rebuild", "trajectory_save"),
}


def budget(summary: dict, t_launch: float, t_exit: float) -> dict[str, float]:
    """The whole command's seconds, part by part (:data:`BUDGET_PARTS`, ``imports``, ``exit``, ``other``)."""
    at, steps = summary["timing"]["at_unix_s"], summary["timing"]["steps_s"]
    out = {"imports": at["entered"] - t_launch}
    out.update({part: sum(steps.get(s, 0.0) for s in names) for part, names in BUDGET_PARTS.items()})
    out["exit"] = t_exit - at["summarised"]
    out["other"] = (t_exit - t_launch) - sum(out.values())
    return out


#: seconds between two readings of the run's processes' CPU time (the kernel counts in 10 ms ticks)
CPU_POLL_S = 0.02


def _ppid(pid: int) -> int | None:
    stat = proc_stat.read(pid)
    return None if stat is None else stat.ppid


def child_processes(parent: int, server: int | None = None) -> dict[int, str]:
    """The run's processes, children of ``parent`` (the ``pen-hand run`` process): pid -> node name, from
    the module its command line runs; with ``server`` (a node server's pid), its children too, named by their
    ``comm`` (the server names each after its node; its own command line is theirs)."""
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            ppid = _ppid(int(entry))
            if server is not None and ppid == server:
                name = Path(f"/proc/{entry}/comm").read_text().strip()
                if name in graph.MODULE:
                    out[int(entry)] = name
                continue
            if ppid != parent:
                continue
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                argv = f.read().decode("utf-8", "replace").split("\0")
        except (OSError, ValueError, IndexError):
            continue
        if "-m" in argv and argv.index("-m") + 1 < len(argv):
            node = graph.NODE_OF_MODULE.get(argv[argv.index("-m") + 1])  # its name in cpu_s_per_sim_s
            if node is not None:
                out[int(entry)] = node
    return out


def watch_cpu(
    proc: subprocess.Popen, server: int | None = None, served: set[str] | None = None
) -> dict[str, list[tuple[float, float]]]:
    """Until ``proc`` ends: per process of the run, its (unix time, CPU seconds) readings; ``served``
    gets the names of those that were children of ``server``."""
    readings: dict[str, list[tuple[float, float]]] = {}
    known: dict[int, str] = {}
    while proc.poll() is None:
        if len(known) < len(graph.MODULE):  # /proc is listed only until every process is known: cheap polling
            found = child_processes(proc.pid, server)
            known.update(found)
            if served is not None and server is not None:
                served.update(name for pid, name in found.items() if _ppid(pid) == server)
        now = time.time()
        for pid, name in known.items():
            stat = proc_stat.read(pid)
            if stat is not None and stat.state != "Z":
                readings.setdefault(name, []).append((now, stat.cpu_s))
        time.sleep(CPU_POLL_S)
    return readings


def cpu_at(readings: list[tuple[float, float]], t: float) -> float:
    """CPU seconds at unix time ``t``, interpolated between the two readings around it."""
    times = [r[0] for r in readings]
    cpus = [r[1] for r in readings]
    if t <= times[0]:
        return cpus[0]
    for i in range(1, len(times)):
        if times[i] >= t:
            w = (t - times[i - 1]) / max(1e-9, times[i] - times[i - 1])
            return cpus[i - 1] + w * (cpus[i] - cpus[i - 1])
    return cpus[-1]


def cpu_figures(readings: dict[str, list[tuple[float, float]]], summary: dict) -> tuple[dict, dict]:
    """Per process: CPU seconds while stepping per simulated second (and ``total``), and whole-life CPU seconds."""
    at = summary["timing"]["at_unix_s"]
    sim_s = max(1e-9, summary["duration_sim_s"])
    per_sim = {}
    for name, r in sorted(readings.items()):
        per_sim[name] = round((cpu_at(r, at["final_word"]) - cpu_at(r, at["connected"])) / sim_s, 4)
    per_sim["total"] = round(sum(per_sim.values()), 4)
    whole = {name: round(r[-1][1], 3) for name, r in sorted(readings.items())}
    return per_sim, whole


def one_run(
    duration: float,
    executor: str,
    barrier: bool = True,
    server: tuple[int, str] | None = None,
    delivery: str = "thread",
) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        env = dict(os.environ, PEN_HAND_EXECUTOR=executor, PEN_HAND_START_BARRIER="1" if barrier else "0")
        env[DELIVERY_ENV] = delivery
        if server is not None:
            env[NODE_SERVER_ENV] = server[1]
        t0 = time.perf_counter()
        t_launch = time.time()  # wall clock: compared with the run's own marks
        with tempfile.TemporaryFile("w+") as stdout, tempfile.TemporaryFile("w+") as stderr:
            popen = subprocess.Popen(
                [sys.executable, "-m", "pen_hand", "run", "--duration", str(duration), "--out", str(out), "--json"],
                stdout=stdout,
                stderr=stderr,
                text=True,
                env=env,
            )
            served: set[str] = set()
            readings = watch_cpu(popen, server[0] if server is not None else None, served)
            stdout.seek(0)
            stderr.seek(0)
            proc = subprocess.CompletedProcess(popen.args, popen.returncode, stdout.read(), stderr.read())
        total = time.perf_counter() - t0
        t_exit = time.time()
        if proc.returncode != 0:
            print(proc.stdout[-2000:], proc.stderr[-2000:], file=sys.stderr)
            raise SystemExit(f"pen-hand run failed with exit code {proc.returncode}")
        s = json.loads((out / "summary.json").read_text())
    if server is not None and served != set(graph.MODULE):
        raise SystemExit(f"--node-server: the server forked only {sorted(served)} (the rest started fresh)")
    cpu_per_sim_s, cpu_whole = cpu_figures(readings, s)
    return {
        "wall_s": s["wall_s"],
        "startup_s": s["startup_s"],
        "tick_latency_ms_p50": s["tick_latency_ms_p50"],
        "tick_latency_ms_p99": s["tick_latency_ms_p99"],
        "samples": s["samples"],
        "duration_sim_s": s["duration_sim_s"],
        "pen_lost": s["pen_lost"],
        "command_s": total,
        "budget_s": budget(s, t_launch, t_exit),
        "stepping_ms_per_sample": 1e3 * s["timing"]["steps_s"]["stepping"] / max(1, s["samples"]),
        "hop_ms_p50": {hop: v["p50"] for hop, v in s["hop_latency_ms"].items()},
        "cpu_s_per_sim_s": cpu_per_sim_s,
        "cpu_s_whole": cpu_whole,
        "delivery": delivery,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument(
        "--no-barrier",
        action="store_true",
        help="let each node create its DDS participant as soon as it has imported (comparison)",
    )
    ap.add_argument(
        "--node-server",
        action="store_true",
        help="start the node processes from a node server (pen_hand.ros.node_server, started and warmed first)",
    )
    ap.add_argument(
        "--delivery",
        choices=("thread", "executor", "both"),
        default="thread",
        help="where the nodes' per-sample callbacks run ($PEN_HAND_DELIVERY): on the taking thread (default), "
        "on the executor's, or both in turn, repeat by repeat (--repeat N each), their ratio in delivery_ratio",
    )
    args = ap.parse_args()
    with contextlib.ExitStack() as stack:
        server = stack.enter_context(node_server()) if args.node_server else None
        deliveries = ("thread", "executor") if args.delivery == "both" else (args.delivery,)
        runs = [one_run_said(i, args, server, d) for i in range(args.repeat) for d in deliveries]
    return report(args, runs)


@contextlib.contextmanager
def node_server():
    """A node server, ready (imported and loaded): (pid, socket)."""
    from pen_hand.ros.served_process import start_server

    server = start_server()
    print(server.log.read_text().strip().splitlines()[-1], flush=True)
    try:
        yield server.pid, server.socket
    finally:
        server.stop()


def one_run_said(i: int, args: argparse.Namespace, server: tuple[int, str] | None, delivery: str) -> dict:
    """One repeat, printed."""
    r = one_run(args.duration, args.executor, not args.no_barrier, server, delivery)
    print(
        f"repeat {i} ({delivery} delivery): {r['duration_sim_s']:.2f} s simulated ({r['samples']} samples) in {r['wall_s']:.3f} s wall, "
        f"start-up {r['startup_s']:.2f} s, tick latency p50 {r['tick_latency_ms_p50']:.2f} ms "
        f"p99 {r['tick_latency_ms_p99']:.2f} ms, whole command {r['command_s']:.2f} s",
        flush=True,
    )
    print("  budget: " + ", ".join(f"{k} {v:.2f} s" for k, v in r["budget_s"].items()), flush=True)
    print("  CPU s per sim s: " + ", ".join(f"{k} {v:.3f}" for k, v in r["cpu_s_per_sim_s"].items()), flush=True)
    return r


def report(args: argparse.Namespace, runs: list[dict]) -> int:
    """The last line (JSON) from the repeats (with ``--delivery both``, the headline from the thread
    delivery's); exit code 0 when the targets are met."""
    everything = runs
    if args.delivery == "both":
        runs = [r for r in everything if r["delivery"] == "thread"]
    median = sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2]
    median_cpu = sorted(runs, key=lambda r: r["cpu_s_per_sim_s"]["total"])[len(runs) // 2]
    out = {
        "wall_s": median["wall_s"],
        "startup_s": median["startup_s"],
        "tick_latency_ms_p50": median["tick_latency_ms_p50"],
        "tick_latency_ms_p99": median["tick_latency_ms_p99"],
        "command_s": median["command_s"],
        "budget_s": median["budget_s"],
        "stepping_ms_per_sample": median["stepping_ms_per_sample"],
        "hop_ms_p50": median["hop_ms_p50"],
        "cpu_s_per_sim_s": median_cpu["cpu_s_per_sim_s"],
        "load_average": os.getloadavg(),
        "command_target_s": COMMAND_TARGET_S,
        "stepping_target_s": STEPPING_TARGET_S,
        "startup_target_s": STARTUP_TARGET_S,
        "ok": median["command_s"] <= COMMAND_TARGET_S
        and median["budget_s"]["stepping"] <= STEPPING_TARGET_S
        and median["startup_s"] <= STARTUP_TARGET_S,
        "duration_sim_s": median["duration_sim_s"],
        "executor": args.executor,
        "start_barrier": not args.no_barrier,
        "node_server": args.node_server,
        "delivery": args.delivery,
        "repeats": everything,
    }
    if args.delivery == "both":
        out["delivery_ratio"] = delivery_ratio(everything)
    print(json.dumps(out))
    return 0 if out["ok"] else 1


def delivery_ratio(runs: list[dict]) -> dict:
    """Thread delivery over executor delivery, per pair of repeats run in turn: the median ratio of the
    stepping per sample, of the graph's CPU per simulated second and of the sample's way round the loop."""
    pairs = list(zip(runs[0::2], runs[1::2], strict=True))
    loop = "total: sample out -> its command applied"

    def ratios(get) -> list[float]:
        return [round(get(t) / get(e), 3) for t, e in pairs]

    out = {
        "stepping_ms_per_sample": ratios(lambda r: r["stepping_ms_per_sample"]),
        "cpu_s_per_sim_s": ratios(lambda r: r["cpu_s_per_sim_s"]["total"]),
        "loop_ms_p50": ratios(lambda r: r["hop_ms_p50"][loop]),
    }
    return {f"{k}_median": statistics.median(v) for k, v in out.items()} | {"per_pair": out}


if __name__ == "__main__":
    sys.exit(main())
