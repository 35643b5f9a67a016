"""ament_python packaging of pen_hand (also ``pip install -e`` into the venv)."""

from pathlib import Path

from setuptools import find_packages, setup

package_name = "pen_hand"

# The one parameter file lives at the repository root (config/pen_hand.yaml),
# shared by every node; pen_hand installs it to share/pen_hand/config so that an
# installed graph finds it (pen_common.core.params.DEFAULT_CONFIG).  The path is
# relative to this file's directory, which is the working directory of both
# colcon and pip when they run setup.py.
_CONFIG = Path("..") / ".." / "config" / "pen_hand.yaml"
if not (Path(__file__).resolve().parent / _CONFIG).is_file():
    raise SystemExit(f"{package_name}: {_CONFIG} not found; build from a full checkout of the repository")

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        # ament resource marker: lets ament_index (ros2 run, get_package_share_directory) find the package
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", [str(_CONFIG)]),
        # a real hand's ros2_control side (docs/guide.md, "Pointing `pen_controller` at a real hand")
        (
            "share/" + package_name + "/config/ros2_control",
            [str(_CONFIG.parent / "ros2_control" / f) for f in ("hand_controllers.yaml", "hand.ros2_control.xml")],
        ),
        # ros2 launch pen_hand pen_hand.launch.py
        ("share/" + package_name + "/launch", ["launch/pen_hand.launch.py"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Penhand maintainers",
    maintainer_email="maintainers@users.noreply.penhand.example",
    description="The pen-wiggling hand as a whole",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pen-hand = pen_hand.cli:main",
            # the recorder node on its own (ros2 run pen_hand pen_recorder --ros-args -p out:=DIR)
            "pen_recorder = pen_hand.ros.recorder:main",
        ],
        # pen-hand's own verbs; pen_lab registers the lab's in the same group (pen_hand.cli finds them)
        "pen_hand.verbs": [
            "run = pen_hand.cli.run",
            "animate = pen_hand.cli.animate",
            "bag = pen_hand.cli.bag",
        ],
    },
)
