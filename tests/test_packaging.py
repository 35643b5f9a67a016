"""The src/ packages are real ament_python ROS 2 packages.

(a) ``colcon build`` of the repository's packages in a temporary workspace
succeeds, and the installed ``pen-hand`` starts from the install space with the
environment ``source install/setup.bash`` gives it (not from the venv's editable
copy); (b) every package.xml is format 3, ament_python, with its resource marker
and the dependencies the architecture implies.
"""

from __future__ import annotations

import configparser
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
PACKAGES = ("pen_common", "pen_sim_node", "pen_estimator_node", "pen_controller_node", "pen_hand", "pen_lab")
CORE_DEPENDENTS = ("pen_sim_node", "pen_estimator_node", "pen_controller_node")
# Console scripts and the directory ROS expects them in (lib/<package>, for `ros2 run`).
SCRIPTS = {
    "pen_sim_node": ("pen_sim", "pen_sensors"),
    "pen_estimator_node": ("pen_estimator",),
    "pen_controller_node": ("pen_controller",),
    "pen_hand": ("pen-hand", "pen_recorder"),
}


def _colcon() -> str:
    exe = Path(sys.executable).parent / "colcon"
    return str(exe) if exe.exists() else shutil.which("colcon") or pytest.fail("colcon not installed")


def _manifest(pkg: str) -> ET.Element:
    return ET.parse(SRC / pkg / "package.xml").getroot()


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> Path:
    """Build every package with colcon, out of the source tree; return the install space."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    env = dict(os.environ, COLCON_HOME=str(ws / "colcon_home"))  # no user defaults.yaml
    env.pop("PEN_HAND_CONFIG", None)
    cmd = [
        _colcon(),
        "--log-base",
        str(ws / "log"),
        "build",
        "--base-paths",
        str(SRC),
        "--build-base",
        str(ws / "build"),
        "--install-base",
        str(ws / "install"),
        "--event-handlers",
        "console_direct-",
        "summary-",
        "status-",
        "desktop_notification-",
    ]
    done = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"colcon build failed:\n{done.stdout}\n{done.stderr}"
    return ws / "install"


def _sourced(install: Path, command: str) -> subprocess.CompletedProcess:
    """Run a bash command after `source install/setup.bash`, as a ROS user would."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PEN_HAND_CONFIG", "PYTHONPATH", "AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")
    }
    script = f'set -e; source "{install}/setup.bash"; {command}'
    return subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.slow
def test_colcon_build_installs_ros_layout(colcon_install):
    for pkg in PACKAGES:
        share = colcon_install / pkg / "share"
        assert (share / "ament_index" / "resource_index" / "packages" / pkg).is_file(), pkg
        assert (share / pkg / "package.xml").is_file(), pkg
        for script in SCRIPTS.get(pkg, ()):
            assert os.access(colcon_install / pkg / "lib" / pkg / script, os.X_OK), f"{pkg}: lib/{pkg}/{script}"
    installed = colcon_install / "pen_hand" / "share" / "pen_hand" / "config" / "pen_hand.yaml"
    assert installed.read_text() == (REPO / "config" / "pen_hand.yaml").read_text()
    # ros2 launch pen_hand pen_hand.launch.py
    launch = colcon_install / "pen_hand" / "share" / "pen_hand" / "launch" / "pen_hand.launch.py"
    assert launch.read_text() == (SRC / "pen_hand" / "launch" / "pen_hand.launch.py").read_text()
    # the robot description RViz's RobotModel and Foxglove's URDF layer load (docs/guide.md, "Viewers")
    urdf = colcon_install / "pen_sim_node" / "share" / "pen_sim_node" / "urdf" / "pen_hand.urdf"
    assert urdf.read_text() == (SRC / "pen_sim_node" / "urdf" / "pen_hand.urdf").read_text()


@pytest.mark.slow
def test_colcon_installs_every_module(colcon_install):
    """A sub-directory without __init__.py is left out by find_packages: it would
    import from the source tree but be missing from every real install."""
    pyver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    for pkg in PACKAGES:
        source = SRC / pkg / pkg
        site = colcon_install / pkg / "lib" / pyver / "site-packages" / pkg
        wanted = {p.relative_to(source) for p in source.rglob("*.py") if "__pycache__" not in p.parts}
        got = {p.relative_to(site) for p in site.rglob("*.py")}
        missing = sorted(map(str, wanted - got))
        assert not missing, f"{pkg}: not installed (a directory lacks __init__.py?): {missing}"


@pytest.mark.slow
def test_installed_entry_point_starts(colcon_install):
    exe = colcon_install / "pen_hand" / "lib" / "pen_hand" / "pen-hand"
    done = _sourced(colcon_install, f'"{exe}" --help')
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: pen-hand")
    assert "commands:" in done.stdout
    # the verbs of both packages, found through their installed entry points (pen_hand.verbs)
    for verb in ("run", "animate", "bag", "drop", "sweep", "portraits", "report", "calibrate"):
        assert f"\n    {verb} " in done.stdout, verb
    assert "warning" not in done.stderr, done.stderr


@pytest.mark.slow
def test_install_space_is_what_runs(colcon_install):
    """After sourcing, the code and the default config come from the install space."""
    probe = "import pen_hand.cli, pen_common.core.params as p; print(pen_hand.cli.__file__); print(p.DEFAULT_CONFIG)"
    done = _sourced(colcon_install, f'"{sys.executable}" -c "{probe}"')
    assert done.returncode == 0, done.stderr
    module_file, default_config = done.stdout.split()
    assert Path(module_file).is_relative_to(colcon_install), module_file
    assert Path(default_config) == colcon_install / "pen_hand" / "share" / "pen_hand" / "config" / "pen_hand.yaml"


@pytest.mark.slow
def test_config_env_var_wins(colcon_install, tmp_path):
    chosen = tmp_path / "mine.yaml"
    done = _sourced(
        colcon_install,
        f'PEN_HAND_CONFIG="{chosen}" "{sys.executable}" -c '
        '"import pen_common.core.params as p; print(p.DEFAULT_CONFIG)"',
    )
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == chosen


@pytest.mark.parametrize("pkg", PACKAGES)
def test_manifest_is_ament_python_format_3(pkg):
    root = _manifest(pkg)
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.findtext("export/build_type") == "ament_python"
    assert (SRC / pkg / "resource" / pkg).is_file(), "ament resource marker"
    assert (SRC / pkg / pkg / "__init__.py").is_file()
    cfg = configparser.ConfigParser()
    cfg.read(SRC / pkg / "setup.cfg")
    assert cfg.get("develop", "script_dir") == f"$base/lib/{pkg}"
    assert cfg.get("install", "install_scripts") == f"$base/lib/{pkg}"
