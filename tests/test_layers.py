"""The tree shows its layers: rclpy-free cores in ``core/`` folders, ROS wiring in
``ros/`` folders, the command line in ``cli/`` folders (pen_hand's and pen_lab's);
the product never imports the lab; manifests declare what the code imports; a core
reads parameters through the typed sections, never by a flat string key.  Checked
from the source (AST), folder by folder, so a new module is covered the day it is
added."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = ("pen_common", "pen_sim_node", "pen_estimator_node", "pen_controller_node", "pen_hand", "pen_lab")
#: the lab: experiments, calibration, report; it may import the product, never the other way
LAB = "pen_lab"
#: the product: what runs a graph and reads its results, and the nodes it runs
PRODUCT = tuple(p for p in PACKAGES if p != LAB)
#: layer folders each package may have (pen_hand and pen_lab have a command line: pen-hand's verbs)
LAYERS = {pkg: ("core", "ros") for pkg in PACKAGES} | {pkg: ("core", "ros", "cli") for pkg in ("pen_hand", LAB)}
#: what a core module must never import: ROS client library, messages, bag I/O
ROS_MODULES = (
    "rclpy",
    "rcl_interfaces",
    "builtin_interfaces",
    "rosgraph_msgs",
    "std_msgs",
    "sensor_msgs",
    "geometry_msgs",
    "diagnostic_msgs",
    "visualization_msgs",
    "tf2_msgs",
    "rosbags",
    "mcap",
    "ament_index_python",
)
#: import name -> rosdep key of package.xml
ROSDEP = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "numba": "python3-numba",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "PIL": "python3-pil",
    "foxglove": "python3-foxglove-sdk-pip",
    "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip",
    "dask": "python3-dask-pip",
    "distributed": "python3-distributed-pip",
}
#: imported only for building or testing, never at run time
NOT_RUNTIME = {"setuptools", "pytest"}


def imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-local imports too)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            raise AssertionError(f"{path}: relative import; use the absolute module name")
    return out


def modules(pkg: str) -> list[Path]:
    return sorted((SRC / pkg / pkg).rglob("*.py"))


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_module_sits_in_a_layer_folder(pkg):
    root = SRC / pkg / pkg
    for f in modules(pkg):
        rel = f.relative_to(root)
        if len(rel.parts) == 1:
            assert rel.name in ("__init__.py", "__main__.py"), f"{rel}: put it in one of {LAYERS[pkg]}"
        else:
            assert rel.parts[0] in LAYERS[pkg], f"{pkg}/{rel}: layer folders are {LAYERS[pkg]}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_core_folders_never_import_ros(pkg):
    core = SRC / pkg / pkg / "core"
    assert core.is_dir(), f"{pkg} has no core/ folder"
    for f in sorted(core.rglob("*.py")):
        for name in imports(f):
            top = name.split(".")[0]
            assert top not in ROS_MODULES, f"{f.relative_to(SRC)} imports {name}"
            parts = name.split(".")
            assert not (top in PACKAGES and len(parts) > 1 and parts[1] in ("ros", "cli")), (
                f"{f.relative_to(SRC)} imports {name}: a core depends on cores only"
            )


def test_ros_layer_never_imports_the_command_line():
    for pkg in PACKAGES:
        for f in sorted((SRC / pkg / pkg / "ros").rglob("*.py")):
            assert not any(n.split(".")[0] in PACKAGES and n.split(".")[1:2] == ["cli"] for n in imports(f)), f


@pytest.mark.parametrize("pkg", PRODUCT)
def test_the_product_never_imports_the_lab(pkg):
    """pen_lab may import pen_hand, the nodes and pen_common; none of them imports pen_lab (not even
    inside a function): the product installs and runs without the lab."""
    files = modules(pkg) + sorted((SRC / pkg / "launch").glob("*.launch.py"))
    assert files, pkg
    for f in files:
        lab = sorted(n for n in imports(f) if n.split(".")[0] == LAB)
        assert not lab, f"{f.relative_to(SRC)} imports {lab}: the product never depends on the lab"
    manifest = ET.parse(SRC / pkg / "package.xml").getroot()
    assert LAB not in {e.text for e in manifest.iter("exec_depend")}, f"{pkg}/package.xml depends on {LAB}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_manifest_declares_exactly_what_the_code_imports(pkg):
    used = set()
    # launch files (share/<pkg>/launch) run too: `ros2 launch` imports them
    for f in modules(pkg) + sorted((SRC / pkg / "launch").glob("*.launch.py")):
        for name in imports(f):
            top = name.split(".")[0]
            if top in sys.stdlib_module_names or top in NOT_RUNTIME or top == pkg:
                continue
            used.add(ROSDEP.get(top, top))
    if (SRC / pkg / pkg / "ros").is_dir():
        used.add("rclpy")  # a package with ROS wiring declares its client library, even if only through pen_common
    manifest = ET.parse(SRC / pkg / "package.xml").getroot()
    declared = {e.text for e in manifest.iter("exec_depend")}
    assert declared == used, (
        f"{pkg}/package.xml: missing {sorted(used - declared)}, declared but unused {sorted(declared - used)}"
    )


#: the loader and the declarations: the one place parameters are handled by their dotted names
FLAT_KEY_HOMES = {"pen_common/core/params.py", "pen_common/core/schema.py", "pen_common/core/sections.py"}


def _flat_parameter_names() -> set[str]:
    from pen_common.core.params import derived_values, load_config
    from pen_common.core.schema import SCHEMA, SHARED

    names = set(derived_values(load_config().sections))
    for section, specs in SCHEMA.items():
        for key in specs:
            names.add(key)
            if section != SHARED:
                names.add(f"{section}.{key}")
    return {n for n in names if "." in n}  # undotted names ("kind", "duration") are every dict's keys too


def flat_key_reads(path: Path, names: set[str]) -> list[str]:
    """Where a file reads a parameter by its flat string key: ``x["pen.width"]``, ``x.get("pen.width")``,
    ``cfg.node("pen_sim")`` (a flat dict of a section), ``cfg.sections[...]``, ``cfg.derived[...]``."""
    from pen_common.core.schema import SCHEMA

    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        where = f"{path.relative_to(SRC) if path.is_relative_to(SRC) else path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Subscript):
            s = node.slice
            if isinstance(s, ast.Constant) and s.value in names:
                out.append(f"{where}: [{s.value!r}]")
            elif isinstance(node.value, ast.Attribute) and node.value.attr in ("sections", "derived"):
                out.append(f"{where}: .{node.value.attr}[...]")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.args:
            arg = node.args[0]
            if not isinstance(arg, ast.Constant):
                continue
            if node.func.attr == "get" and arg.value in names:
                out.append(f"{where}: .get({arg.value!r})")
            elif node.func.attr == "node" and arg.value in SCHEMA:
                out.append(f"{where}: .node({arg.value!r})")
    return out


def test_flat_key_reads_are_found(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        'w = cfg.get("pen.width")\nk = p["contact.stiffness"]\nn = cfg.node("pen_sim")\ns = cfg.sections[x]\n'
    )
    assert len(flat_key_reads(probe, _flat_parameter_names())) == 4


@pytest.mark.parametrize("pkg", PACKAGES)
def test_cores_read_typed_sections_not_flat_keys(pkg):
    names = _flat_parameter_names()
    hits = []
    for f in sorted((SRC / pkg / pkg / "core").rglob("*.py")):
        if str(f.relative_to(SRC / pkg)) not in FLAT_KEY_HOMES:
            hits += flat_key_reads(f, names)
    assert not hits, "read the typed sections (cfg.world.pen.width, cfg.sim.contact.stiffness): " + ", ".join(hits)


def test_pen_hand_run_s_own_process_imports_neither_rclpy_nor_numba_nor_scipy_optimize():
    """What `pen-hand run` loads before any node starts (the CLI, the rmw check, the orchestrator, the shipped
    configuration): no rclpy (its nodes and recorder hold the DDS participants), no plant kernels (numba:
    0.3-0.45 s) and no root solver (scipy.optimize: 0.3 s; only an unshipped restitution needs it)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import pen_hand.cli.run\n"
        "from pen_common.core.params import load_config\n"
        "from pen_hand.ros.domain import check_rmw\n"
        "from pen_hand.ros.orchestrator import run_graph\n"
        "load_config()\n"
        "check_rmw('localhost')\n"
        "print(sorted(m for m in ('rclpy', 'numba', 'scipy.optimize') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
