"""ament_python package dp_hil: one package, several Python modules (one per subsystem)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "dp_hil"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["dp_*"]),
    package_data={"dp_hil.graph": ["fastdds_discovery.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    # ROS packages (rclpy, messages) are deliberately absent: on a native install they come
    # from the ROS distribution, on a plain machine from requirements.txt.
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="dp_hil maintainers",
    maintainer_email="dp-hil@example.org",
    description="Dynamic positioning HIL node graph for CyberShip II (backstepping + NDO).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = dp_plant.plant_node:main",
            "observer = dp_observer.observer_node:main",
            "controller = dp_control.controller_node:main",
            "allocator = dp_allocation.allocator_node:main",
            "recorder = dp_hil.bag.recorder_node:main",
            "lifecycle_manager = dp_hil.graph.lifecycle:main",
            "dp-hil = dp_hil.cli:main",
        ],
    },
)
