"""ament_python packaging of pen_sim_node (also ``pip install -e`` into the venv)."""

from setuptools import find_packages, setup

package_name = "pen_sim_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        # ament resource marker: lets ament_index (ros2 run, get_package_share_directory) find the package
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the robot description of the default configuration (pen_common.core.urdf; RViz, Foxglove)
        ("share/" + package_name + "/urdf", ["urdf/pen_hand.urdf"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Penhand maintainers",
    maintainer_email="maintainers@users.noreply.penhand.example",
    description="Plant of the pen-wiggling hand",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pen_sim = pen_sim_node.ros.sim_node:main",
            "pen_sensors = pen_sim_node.ros.sensor_node:main",
        ],
    },
)
