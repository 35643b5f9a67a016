"""Every environment variable the code reads or sets, declared once (no rclpy).

Parameters of the model live in ``config/pen_hand.yaml``; these variables are
about the machine, not the model.  :data:`VARIABLES` is the one list of them:
docs/reference/environment.md is :func:`markdown_table` (regenerate it with
``python -m pen_common.core.environment > docs/reference/environment.md``), and
``tests/test_docs_reference.py`` checks that the document equals it and that
every variable name the code of ``src/`` reads is declared here.

The modules that read a variable keep their own constant (``domain.FORCE_ENV``
and the like) next to the code that parses it; this list is what a user is
told about them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

__all__ = ["BARRIER_ENV", "EnvironmentVariable", "VARIABLES", "names", "markdown_table", "seconds_from_environment"]

#: the start barrier's pipe, passed by the orchestrator to each node it starts (here, not in the spin loop's
#: module: the orchestrator reads it without importing rclpy)
BARRIER_ENV = "PEN_HAND_BARRIER_FD"


@dataclass(frozen=True)
class EnvironmentVariable:
    """One environment variable: its name, its default and what it does.

    ``read_by`` is the module that reads (or sets) it; ``owner`` is ``pen-hand``
    for the project's own variables and the program whose variable it is
    otherwise (ROS 2, Fast DDS, BLAS, the desktop's runtime folder); ``internal``
    marks a variable the code passes to its own processes and a user never sets.
    """

    name: str
    default: str
    meaning: str
    read_by: str
    owner: str = "pen-hand"
    internal: bool = False


_DDS_OPENERS = ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT", "FASTDDS_ENVIRONMENT_FILE")

VARIABLES: tuple[EnvironmentVariable, ...] = (
    EnvironmentVariable(
        "PEN_HAND_CONFIG",
        "`config/pen_hand.yaml` of the source tree, else the installed copy",
        "the parameter file when none is named (`--config`)",
        "pen_common.core.params",
    ),
    EnvironmentVariable(
        "PEN_HAND_DOMAIN_ID",
        "unset: a free id picked from the pid and reserved by a lock",
        "force the run's `ROS_DOMAIN_ID` (an integer 0-232) instead of picking a free one; "
        "refused (exit 2) when another run holds it",
        "pen_hand.ros.domain",
    ),
    EnvironmentVariable(
        "PEN_HAND_ALLOW_FOREIGN",
        "`0`",
        "`1` (or true/yes): in `pen-hand run`, `pen_sim` steps even when a node that is not of the run is on "
        "its domain when the graph connects (warned); `0`/false/no/unset refuses; anything else exits 2",
        "pen_hand.ros.processes",
    ),
    EnvironmentVariable(
        "PEN_HAND_NODE_SERVER",
        "unset: every node process starts as a fresh interpreter",
        "the Unix socket of a running node server (`python -m pen_hand.ros.node_server --socket PATH`): "
        "`pen-hand run` then has it fork the node processes, already imported, with their kernels loaded "
        "(about 3 s of CPU less per run); a node it refuses (another `NUMBA_CACHE_DIR`, ...) starts fresh, "
        "and a socket nobody answers on ends the run (exit 2)",
        "pen_hand.ros.served_process",
    ),
    EnvironmentVariable(
        "PEN_HAND_HANG_TIMEOUT",
        "`2.5`",
        "seconds a pipeline stage may make no progress before the run is stopped as hung (raise it on a "
        "machine busy enough to stall a healthy node that long); a number > 0",
        "pen_hand.ros.watchdog",
    ),
    EnvironmentVariable(
        "PEN_HAND_STARTUP_TIMEOUT",
        "`60`",
        "seconds the nodes may take to load (and the graph to connect after they loaded) before a run is "
        "refused; a node still loading or compiling its numba kernels, and using CPU, is waited for past it; a number > 0",
        "pen_hand.ros.barrier",
    ),
    EnvironmentVariable(
        "PEN_HAND_DASK_TIMEOUT",
        "`10`",
        "seconds a Dask connection (`--scheduler`) may take before the command says no scheduler answered "
        "(exit 2); a number > 0",
        "pen_lab.core.executor",
    ),
    EnvironmentVariable(
        "PEN_HAND_EXECUTOR",
        "`events`",
        "`single` spins the nodes with rclpy's SingleThreadedExecutor (the graph benchmark's "
        "`--executor single`); anything else: EventsExecutor",
        "pen_common.ros.spin",
    ),
    EnvironmentVariable(
        "PEN_HAND_DELIVERY",
        "`thread`",
        "`executor`: a node's per-sample inputs call back on its executor's thread, handed over by the thread "
        "that takes them (the graph benchmark's `--delivery executor`: about a quarter more CPU per sample); "
        "anything else: on that taking thread, under the node's callback lock",
        "pen_common.ros.identified",
    ),
    EnvironmentVariable(
        "PEN_HAND_STALL_LIMIT_MS",
        "`30`",
        "milliseconds by which a node's stall probe (a thread waking every 20 ms) may wake late, or its main thread "
        "or a taking thread run one callback, before its stall probe records that thread's stack in "
        "`logs/<node>.stalls.json`; `0` switches the probe off; a number >= 0",
        "pen_common.ros.stall_probe",
    ),
    EnvironmentVariable(
        "PEN_HAND_START_BARRIER",
        "`1`",
        "`0` lets the node processes create their DDS participants as they come up (the graph benchmark's "
        "`--no-barrier`)",
        "pen_hand.ros.barrier",
    ),
    EnvironmentVariable(
        "PEN_HAND_KEEP_GRAPH_RUNS",
        "unset",
        "set: a node-graph sweep run from Python without an output folder (`run_sweep(..., out=None)`) keeps "
        "each point's run folder in the temporary directory (`pen-hand sweep --graph` always keeps them in "
        "`OUT/runs/`)",
        "pen_lab.ros.graph_point",
    ),
    EnvironmentVariable(
        BARRIER_ENV,
        "unset (a node started by hand waits for nothing)",
        "the pipe of the start barrier, passed by the orchestrator to each node it starts",
        "pen_common.ros.spin",
        internal=True,
    ),
    EnvironmentVariable(
        "PEN_HAND_RECORDER_STATUS_FD",
        "unset (a recorder started by hand tells its state to nobody)",
        "the pipe on which the recorder process tells the orchestrator its counts, the simulator's final word "
        "and a failed write, passed by the orchestrator to the recorder it starts",
        "pen_hand.ros.recorder_link",
        internal=True,
    ),
    EnvironmentVariable(
        "RMW_IMPLEMENTATION",
        "unset: `rmw_fastrtps_cpp`",
        "ROS 2's middleware; `pen-hand run` refuses (exit 2) one whose library is not installed, and on "
        "`--network localhost` (the default) one that is not Fast DDS, whose loopback profile it would ignore",
        "pen_hand.ros.domain",
        owner="ROS 2",
    ),
    EnvironmentVariable(
        "ROS_LOG_DIR",
        "unset: `pen-hand run` sets `<run folder>/logs/ros` for its processes",
        "ROS 2's log-file folder; when unset, `pen-hand run` points it into the run folder for every process of "
        "the run (the orchestrator's too), so that a read-only, unset or impossible `HOME` cannot stop rcl's "
        "logging; a value the user sets is kept",
        "pen_hand.ros.run_setup",
        owner="ROS 2",
    ),
    EnvironmentVariable(
        "ROS_DOMAIN_ID",
        "set by `pen-hand run` for its processes",
        "ROS 2's domain; `pen-hand run` sets the one it reserved (printed at start) for every process of "
        "the run; a ros2 CLI watching the run needs the same",
        "pen_hand.ros.domain",
        owner="ROS 2",
    ),
    EnvironmentVariable(
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
        "`SYSTEM_DEFAULT` + the run's profile; `SUBNET` with `--network subnet`",
        "ROS 2's own. `pen-hand run` (default `--network localhost`) sets `SYSTEM_DEFAULT` for its "
        "processes, whatever it was: the run's Fast DDS profile (`<run>/fastdds_profile.xml`) keeps the "
        "graph on loopback and shared memory; with `--network subnet` it is used as set",
        "pen_hand.ros.domain",
        owner="ROS 2",
    ),
    *(
        EnvironmentVariable(
            name,
            "unset",
            "dropped by `pen-hand run` unless `--network subnet` (said in one line when set): it would "
            "open the graph beyond loopback",
            "pen_hand.ros.domain",
            owner="ROS 2" if name.startswith("ROS_") else "Fast DDS",
        )
        for name in _DDS_OPENERS
    ),
    EnvironmentVariable(
        "ROS_LOCALHOST_ONLY",
        "unset",
        "ROS 2's deprecated localhost switch: dropped by `pen-hand run` in both network modes "
        "(`ROS_AUTOMATIC_DISCOVERY_RANGE` replaces it)",
        "pen_hand.ros.domain",
        owner="ROS 2",
    ),
    EnvironmentVariable(
        "FASTRTPS_DEFAULT_PROFILES_FILE",
        "the run's `fastdds_profile.xml`",
        "Fast DDS 2.x's profile file (Jazzy's 2.14): `pen-hand run` points it at the run's loopback "
        "profile (a user's own is ignored, and said, unless `--network subnet`)",
        "pen_hand.ros.domain",
        owner="Fast DDS",
    ),
    EnvironmentVariable(
        "FASTDDS_DEFAULT_PROFILES_FILE",
        "the run's `fastdds_profile.xml`",
        "Fast DDS 3.x's name of the same; set alongside",
        "pen_hand.ros.domain",
        owner="Fast DDS",
    ),
    EnvironmentVariable(
        "SKIP_DEFAULT_XML_FILE",
        "`1` in a `--network localhost` run",
        "Fast DDS: ignore a `DEFAULT_FASTRTPS_PROFILES.xml` of the working directory",
        "pen_hand.ros.domain",
        owner="Fast DDS",
    ),
    EnvironmentVariable(
        "XDG_RUNTIME_DIR",
        "the desktop's runtime folder; else the temporary directory",
        "where the domain locks live: `$XDG_RUNTIME_DIR/pen-hand/domains/<id>.lock`, else "
        "`/tmp/pen-hand-<uid>/domains/`",
        "pen_hand.ros.domain",
        owner="XDG",
    ),
    EnvironmentVariable(
        "AMENT_PREFIX_PATH",
        "set by sourcing a colcon install",
        "where the installed parameter file is looked for (the ament index) when neither `--config` nor "
        "`PEN_HAND_CONFIG` names one and there is no source tree",
        "pen_common.core.params",
        owner="ROS 2",
    ),
    EnvironmentVariable(
        "LD_LIBRARY_PATH",
        "as the system or a sourced ROS 2 set it",
        "read (never set) by `pen-hand run` to find the installed `RMW_IMPLEMENTATION` libraries "
        "(with `AMENT_PREFIX_PATH` and the venv's `lib`), as rmw_implementation looks for them",
        "pen_hand.ros.domain",
        owner="the dynamic linker",
    ),
    EnvironmentVariable(
        "LD_PRELOAD",
        "unset",
        "compared (never set) by the node server (`PEN_HAND_NODE_SERVER`): a node whose `LD_PRELOAD`, "
        "`LD_LIBRARY_PATH` (as a set), `NUMBA_*`, `PYTHON*` (but `PYTHONUNBUFFERED` and `PYTHONDONTWRITEBYTECODE`, "
        "which the forked node honours), `RMW_IMPLEMENTATION` or BLAS thread counts differ from the server's, "
        "which its imports fixed, is started fresh",
        "pen_hand.ros.node_server",
        owner="the dynamic linker",
    ),
    EnvironmentVariable(
        "NUMBA_CACHE_DIR",
        "unset: `__pycache__` beside each kernel's source",
        "where numba keeps the compiled kernels; `make venv` fills the default place, and a node that finds "
        "an empty one compiles before it joins the graph (and says so)",
        "pen_common.core.jit_warmup",
        owner="numba",
    ),
    *(
        EnvironmentVariable(
            name,
            "`1` unless set",
            "`pen-hand`, every node process and every Dask worker default it to 1 (tiny arrays: extra "
            "BLAS/OpenMP threads only compete for the cores)",
            "pen_hand.cli, pen_hand.ros.domain",
            owner="BLAS/OpenMP",
        )
        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    ),
)


def seconds_from_environment(name: str, default: float) -> float:
    """``$name`` as a number of seconds > 0, or ``default`` when it is unset or empty.

    Raises
    ------
    ValueError
        The variable is set to something that is not a number > 0 (named, with its value).
    """
    text = os.environ.get(name)
    if text is None or text == "":
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and math.isfinite(value)):
        raise ValueError(f"{name} = {text!r}: allowed: a number of seconds > 0")
    return value


def names() -> tuple[str, ...]:
    """The declared names, in the table's order."""
    return tuple(v.name for v in VARIABLES)


def markdown_table() -> str:
    """docs/reference/environment.md: a heading, one paragraph and one row per variable."""
    lines = [
        "# Environment variables",
        "",
        "<!-- generated by `python -m pen_common.core.environment` from pen_common/core/environment.py; "
        "a test keeps them equal: edit the declarations, not this file -->",
        "",
        "Parameters of the model live in `config/pen_hand.yaml`; these switches are about the machine, "
        "not the model, and are all the code reads.",
        "",
        "| variable | whose | effect | default | read by |",
        "| --- | --- | --- | --- | --- |",
    ]
    for v in VARIABLES:
        whose = v.owner + (", internal" if v.internal else "")
        lines.append(f"| `{v.name}` | {whose} | {v.meaning} | {v.default} | `{v.read_by}` |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown_table(), end="")
