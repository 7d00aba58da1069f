"""ament_python package dp_hil: one package, several Python modules (one per subsystem).

Two ways to install, one file:
- colcon (native ROS 2 Jazzy): `setup.py install` / `develop` with setup.cfg's script dir puts
  every executable under `lib/dp_hil/`, where `ros2 run dp_hil <exe>` finds it and no shell
  does; rclpy and the messages come from the ROS install, install_requires is not processed.
- pip (`pip install .`, any Python 3.11): a wheel with the Python libraries as dependencies and
  one command on PATH, `dp-hil`; the node executables are not put on PATH under generic names
  (run a node with `python -m dp_plant.plant_node`, or the whole graph with `dp-hil run`). ROS 2
  Jazzy from PyPI wheels is the extra `ros` (`pip install .[ros]`).
"""

import sys
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "dp_hil"
# the ros2-run executables: `ros2 run dp_hil <name>` (colcon only, see above)
NODE_SCRIPTS = [
    "plant = dp_plant.plant_node:main",
    "observer = dp_observer.observer_node:main",
    "controller = dp_control.controller_node:main",
    "allocator = dp_allocation.allocator_node:main",
    "recorder = dp_hil.bag.recorder_node:main",
    "lifecycle_manager = dp_hil.graph.lifecycle:main",
    "foxglove = dp_hil.viz.foxglove_node:main",
    "consequence = dp_allocation.consequence_node:main",
    "nmea = dp_plant.nmea_node:main",
    "sensor_input = dp_observer.input_node:main",
    "commands_udp = dp_plant.command_udp_node:main",
]
COMMAND = "dp-hil = dp_hil.cli:main"
# pip builds a wheel (PEP 517: bdist_wheel, editable_wheel); colcon runs install or develop
WHEEL = any(arg in ("bdist_wheel", "editable_wheel", "dist_info") for arg in sys.argv)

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
        ("share/" + PACKAGE + "/config/vessels", glob("config/vessels/*.yaml")),
        ("share/" + PACKAGE + "/config/foxglove", glob("config/foxglove/*.json")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    python_requires=">=3.11",
    # What the package imports besides ROS. ROS packages (rclpy, messages) are not required: on
    # a native install they come from the ROS distribution, so pip never pulls a second rclpy
    # over it; on a plain machine `pip install .[ros]` adds the Jazzy wheels from PyPI.
    install_requires=[
        "numpy>=1.24",
        "PyYAML>=6.0",
        "daqp>=0.7",
        "pymap3d>=3.0",
        "pynmea2>=1.18",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
        "rosbags>=0.10",
        "matplotlib>=3.7",
    ],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]==7.1.6", "ros-jazzy-common-interfaces==5.3.6"],
        "campaign": ["dask>=2024.1", "distributed>=2024.1", "optuna>=4.0"],
        "foxglove": ["foxglove-sdk>=0.30"],
    },
    zip_safe=True,
    maintainer="dp_hil maintainers",
    maintainer_email="dp-hil@example.org",
    description="Dynamic positioning HIL node graph for CyberShip II (backstepping + NDO).",
    license="Apache-2.0",
    entry_points={"console_scripts": [COMMAND] if WHEEL else [*NODE_SCRIPTS, COMMAND]},
)
