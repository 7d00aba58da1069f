"""What each process loads: the cores never import ROS, and a node process loads its own
subsystem, the shared math (dp_common) and the ROS shell (dp_hil.ros), nothing else.

Both lists are discovered from the tree, so a new module is covered without editing this file.
"""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import pytest

from test.paths import ROOT

SUBSYSTEMS = ("dp_plant", "dp_observer", "dp_control", "dp_allocation")
# ROS-free parts of the system package, beside the subsystems' cores and dp_common
PURE_SYSTEM = ("dp_hil.scenario", "dp_hil.sim")
ROS_PACKAGES = ("rclpy", "rosidl_runtime_py", "geometry_msgs", "rcl_interfaces", "lifecycle_msgs")


def _modules(package: str) -> list[str]:
    path = ROOT / package.replace(".", "/")
    return [f"{package}.{m.name}" for m in pkgutil.iter_modules([str(path)]) if not m.ispkg]


def _loaded(imports: list[str]) -> list[str]:
    code = (
        "import importlib, json, sys\n"
        f"for m in {imports!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return list(json.loads(out.stdout))


CORES = [
    m
    for package in ("dp_common", *SUBSYSTEMS, *PURE_SYSTEM)
    for m in _modules(package)
    if not m.endswith("_node")
]
NODES = {
    **{m: p for p in SUBSYSTEMS for m in _modules(p) if m.endswith("_node")},
    "dp_hil.bag.recorder_node": "dp_hil.bag",
}


def test_the_discovered_cores_include_every_subsystem_and_no_node() -> None:
    for package in ("dp_common", *SUBSYSTEMS):
        assert any(m.startswith(package + ".") for m in CORES), package
    assert {"dp_control.fuzzy", "dp_control.reference_model", "dp_control.controller"} <= set(CORES)
    # the loop four, the NMEA output, the sensor input, the UDP command bridge, the consequence
    # analysis, the recorder
    assert len(NODES) == 9


def test_cores_do_not_import_rclpy() -> None:
    bad = [m for m in _loaded(CORES) if m.split(".")[0] in ROS_PACKAGES]
    assert not bad, f"cores imported ROS modules: {bad}"


@pytest.mark.parametrize("node", sorted(NODES))
def test_a_node_process_loads_its_subsystem_the_shared_math_and_the_ros_shell_only(
    node: str,
) -> None:
    own = NODES[node]
    ours = [m for m in _loaded([node]) if m.split(".")[0].startswith("dp_")]
    allowed = (own, "dp_common", "dp_hil.ros")
    strays = [
        m
        for m in ours
        if m not in ("dp_hil",) and not any(m == a or m.startswith(a + ".") for a in allowed)
    ]
    assert not strays, f"{node} loads {strays}"
