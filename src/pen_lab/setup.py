"""ament_python packaging of pen_lab (also ``pip install -e`` into the venv)."""

from setuptools import find_packages, setup

package_name = "pen_lab"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        # ament resource marker: lets ament_index (ros2 run, get_package_share_directory) find the package
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Penhand maintainers",
    maintainer_email="maintainers@users.noreply.penhand.example",
    description="The lab of the pen-wiggling hand: experiments, calibration, report and figures",
    license="Apache-2.0",
    entry_points={
        # pen-hand's verbs (pen_hand.cli discovers the group, as ros2cli discovers its verbs)
        "pen_hand.verbs": [
            "drop = pen_lab.cli.drop",
            "sweep = pen_lab.cli.sweep",
            "portraits = pen_lab.cli.portraits",
            "report = pen_lab.cli.report",
            "calibrate = pen_lab.cli.calibrate",
        ],
    },
)
