"""Each node process's start-up, alone: from its launch to "endpoints created", as a fresh interpreter
(what ``pen-hand run`` and ``ros2 launch`` start) and as a fork of a process that already imported it.

    python benchmarks/node_startup.py [--repeat N] [--no-fork]

Each node is started with the orchestrator's own command line (``pen_hand.ros.processes.node_command``,
on a copy of the repository's parameter file; ``pen_controller`` twice, with ``kind: study``, the
default, and ``kind: predictive``), alone on a domain of its own, and stopped (SIGINT) once its log says
"endpoints created".  Figures: the wall time to that line and the process's CPU time then (user +
system, ``/proc/PID/stat``), and whether numba is in its memory map.  The fork variant (what a
pre-forked node server would pay per node) imports the node's module and loads its kernels in a helper
process first (``parent_cpu_s``: paid once per server), then forks the node from it.

Median of ``--repeat`` (default 3), fresh and forked in turn.  Last line JSON: ``nodes`` (per node:
exec_wall_s, exec_cpu_s, numba, and with the fork fork_wall_s, fork_cpu_s, parent_cpu_s),
``total_exec_cpu_s``, ``total_fork_cpu_s``, ``ok`` (the default controller starts without numba),
``load_average_1min``.  Exit code 1 when not ok.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

READY = b"endpoints created"
#: the longest a node may take to its ready line (a busy machine; a cold numba cache compiles first)
TIMEOUT_S = 120.0


def _cpu_s(pid: int) -> float:
    from pen_hand.ros import proc_stat

    stat = proc_stat.read(pid)
    if stat is None:
        raise RuntimeError(f"process {pid} ended before its CPU time was read")
    return stat.cpu_s


def _has_numba(pid: int) -> bool:
    return "/numba/" in Path(f"/proc/{pid}/maps").read_text()


def _until_ready(pid: int, fd: int, t0: float) -> tuple[float, float, bool]:
    """(wall s since t0, CPU s, numba mapped) once the node's stderr on ``fd`` says it is ready."""
    seen = b""
    while READY not in seen:
        if time.perf_counter() - t0 > TIMEOUT_S:
            raise RuntimeError(f"no {READY.decode()!r} within {TIMEOUT_S} s; its log: {seen[-2000:]!r}")
        chunk = os.read(fd, 65536)
        if not chunk:
            raise RuntimeError(f"the node ended before {READY.decode()!r}; its log: {seen[-2000:]!r}")
        seen += chunk
    return time.perf_counter() - t0, _cpu_s(pid), _has_numba(pid)


def _commands(folder: Path) -> dict[str, list[str]]:
    """The orchestrator's command line of each node, on copies of the parameter file."""
    from pen_common.core.params import DEFAULT_CONFIG
    from pen_common.ros import graph
    from pen_hand.ros.processes import node_command

    text = Path(DEFAULT_CONFIG).read_text()
    configs = {}
    for kind in ("study", "predictive"):
        sub = folder / kind
        (sub / "logs").mkdir(parents=True)
        # the pen_controller section's own `kind:` (a -p would lose to it: rcl's order)
        head, section, tail = text.partition(f"\n{graph.CONTROLLER}:\n")
        tail, n = re.subn(r"(?m)^(    kind:\s*)\w+", rf"\g<1>{kind}", tail, count=1)
        if not section or n != 1:
            raise SystemExit("node_startup: the parameter file has no pen_controller `kind:` line to set")
        (sub / "config.yaml").write_text(head + section + tail)
        configs[kind] = sub / "config.yaml"
    out = {node: node_command(node, configs["study"], False, 5.0) for node in graph.NODES}
    out[graph.CONTROLLER + " (predictive)"] = node_command(graph.CONTROLLER, configs["predictive"], False, 5.0)
    return out


def _exec(cmd: list[str], env: dict) -> dict:
    r, w = os.pipe()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=w, env=env)
    os.close(w)
    try:
        wall, cpu, numba = _until_ready(proc.pid, r, t0)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        os.close(r)
    return {"wall_s": wall, "cpu_s": cpu, "numba": numba}


def _forked(cmd_json: str) -> None:
    """In a helper process: import the node's module and load its kernels, then fork the node; one JSON line."""
    import importlib

    cmd = json.loads(cmd_json)
    module_name, argv = cmd[2], cmd[3:]
    t = time.process_time()
    module = importlib.import_module(module_name)
    for kernel in getattr(module, "kernels_for", lambda a: ())(argv) or ():
        kernel()
    if hasattr(module, "kernel"):  # pen_sim's plant
        module.kernel.warm_up()
    parent_cpu = time.process_time() - t
    r, w = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        try:
            os.dup2(w, 2)
            os.close(r)
            sys.argv = [module_name, *argv]
            module.main()
        finally:
            os._exit(0)
    os.close(w)
    try:
        wall, cpu, numba = _until_ready(pid, r, t0)
    finally:
        os.kill(pid, signal.SIGINT)
        os.waitpid(pid, 0)
    print(json.dumps({"wall_s": wall, "cpu_s": cpu, "numba": numba, "parent_cpu_s": parent_cpu}), flush=True)


def _fork(cmd: list[str], env: dict) -> dict:
    done = subprocess.run(
        [sys.executable, __file__, "--_forked", json.dumps(cmd)],
        env=env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S + 30,
    )
    if done.returncode != 0:
        raise RuntimeError(f"the forking helper failed ({done.returncode}): {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="measurements per node and variant (median)")
    ap.add_argument("--no-fork", action="store_true", help="only the fresh interpreters")
    ap.add_argument("--_forked", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._forked:
        _forked(args._forked)
        return 0
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: allowed: 1 or more")
    from pen_hand.ros.domain import reserve_domain_id

    load0 = os.getloadavg()[0]
    results: dict[str, dict[str, list]] = {}
    with tempfile.TemporaryDirectory() as tmp, reserve_domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        for node, cmd in _commands(Path(tmp)).items():
            for i in range(args.repeat):
                variants = (("exec", _exec),) if args.no_fork else (("exec", _exec), ("fork", _fork))
                for name, measure in variants if i % 2 == 0 else variants[::-1]:
                    m = measure(cmd, env)
                    for key, value in m.items():
                        results.setdefault(node, {}).setdefault(f"{name}_{key}", []).append(value)
                    print(f"{node}: {name} {m['wall_s']:.2f} s wall, {m['cpu_s']:.2f} s CPU", flush=True)
    nodes = {}
    for node, series in results.items():
        nodes[node] = {
            key: (any(v) if key.endswith("numba") else round(statistics.median(v), 3)) for key, v in series.items()
        }
    out = {
        "nodes": nodes,
        "total_exec_cpu_s": round(sum(n["exec_cpu_s"] for k, n in nodes.items() if "(" not in k), 3),
        "total_fork_cpu_s": None
        if args.no_fork
        else round(sum(n["fork_cpu_s"] for k, n in nodes.items() if "(" not in k), 3),
        "ok": not nodes["pen_controller"]["exec_numba"],
        "load_average_1min": [round(load0, 2), round(os.getloadavg()[0], 2)],
    }
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
