"""The numpy cores never import rclpy (they must run and be tested without ROS)."""

import subprocess
import sys

CORE_MODULES = [
    "dp_common.frames",
    "dp_common.validation",
    "dp_hil.scenario.scenario",
    "dp_hil.sim.closed_loop",
    "dp_hil.analysis.metrics",
    "dp_plant.dynamics",
    "dp_common.thrusters",
    "dp_plant.plant",
    "dp_observer.observer",
    "dp_control.backstepping",
    "dp_allocation.allocation",
]


def test_cores_do_not_import_rclpy() -> None:
    code = (
        "import importlib, sys\n"
        f"for m in {CORE_MODULES!r}: importlib.import_module(m)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'rosidl_runtime_py', 'geometry_msgs', 'rcl_interfaces'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"cores imported ROS modules: {out.stdout}"
