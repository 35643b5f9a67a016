"""The tree shows its layers: rclpy-free cores in ``core/`` folders, ROS wiring in
``ros/`` folders, the command line in ``cli/`` folders (pen_hand's and pen_lab's);
the product never imports the lab; manifests declare what the code imports.
Checked from the source (AST), folder by folder, so a new module is covered the
day it is added."""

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
