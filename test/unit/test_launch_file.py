"""launch/dp_hil.launch.py names the same executables and parameter file as the launcher."""

import ast
import importlib.util
import re

import pytest

from dp_hil.ros.roster import BY_ROLE, LOOP
from test.paths import ROOT

LAUNCH_FILE = ROOT / "launch" / "dp_hil.launch.py"


def _constants() -> dict[str, object]:
    tree = ast.parse(LAUNCH_FILE.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            try:
                out[node.targets[0].id] = ast.literal_eval(node.value)
            except ValueError:  # taken from elsewhere (the roster): the name it is taken from
                out[node.targets[0].id] = ast.unparse(node.value)
    return out


def _console_scripts() -> dict[str, str]:
    setup = (ROOT / "setup.py").read_text()
    return dict(re.findall(r'"([\w-]+) = ([\w.]+):main"', setup))


def test_launch_file_starts_the_launchers_executables_with_the_shipped_params() -> None:
    consts = _constants()
    assert consts["PACKAGE"] == "dp_hil"
    # the executables and the respawned ones are the roster's (what dp-hil run starts)
    assert consts["EXECUTABLES"] == "LOOP" and consts["RESPAWNED"] == "RESPAWNABLE"
    scripts = _console_scripts()
    for exe in LOOP:
        assert scripts[exe] == BY_ROLE[exe].module, exe  # ros2 run runs what dp-hil run runs
    assert scripts[str(consts["RECORDER"])] == BY_ROLE["recorder"].module
    assert scripts[str(consts["MANAGER"])] == BY_ROLE["lifecycle_manager"].module
    assert (ROOT / "config" / str(consts["PARAMS_FILE"])).is_file()
    # setup.py installs config/*.yaml and launch/*.launch.py into share/dp_hil
    assert (
        '"share/" + PACKAGE + "/config", glob("config/*.yaml")' in (ROOT / "setup.py").read_text()
    )


@pytest.mark.skipif(
    importlib.util.find_spec("launch") is None or importlib.util.find_spec("launch_ros") is None,
    reason="the ROS 2 'launch' package is not on PyPI; present only on a native ROS install",
)
def test_launch_description_builds_on_a_native_install() -> None:  # pragma: no cover
    spec = importlib.util.spec_from_file_location("dp_hil_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    description = module.generate_launch_description()
    args = [e for e in description.entities if isinstance(e, DeclareLaunchArgument)]
    names = {a.name for a in args}
    assert names == {"namespace", "params_file", "record", "bag", "foxglove", "foxglove_port"} | {
        "nmea",
        "nmea_port",
        "rt_priority",
        "on_departure",
    }
    loops = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    assert len(loops) == 1  # the four loop nodes, their real-time class from the params file
    # recorder, foxglove, nmea; 2 managers
    assert len(description.entities) == len(args) + 3 + 1 + 2
    shipped = ROOT / "config" / str(_constants()["PARAMS_FILE"])
    assert not module.lockstep(str(shipped))  # realtime: SCHED_FIFO 10 under rt_priority auto
