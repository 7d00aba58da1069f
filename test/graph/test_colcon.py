"""`colcon build` gives the ros2-run layout, and an installed executable starts and answers."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dp_hil.graph.lifecycle import ManagedGraph
from dp_hil.graph.processes import NodeProcess, stop_nodes
from dp_hil.ros.conversions import stamp_ns, wrench_msg
from dp_hil.ros.qos import CHAIN_QOS
from dp_hil.ros.roster import LOOP
from test.paths import ROOT
from test.ros_helpers import private_context, spin_until

pytestmark = pytest.mark.graph
COLCON = Path(sys.executable).with_name("colcon")


@pytest.fixture(scope="module")
def install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not COLCON.exists():
        pytest.fail(f"colcon is not installed beside {sys.executable} (requirements.txt has it)")
    ws = tmp_path_factory.mktemp("ws")
    tracked = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for rel in tracked:
        (ws / "src" / "dp_hil" / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, ws / "src" / "dp_hil" / rel)
    out = subprocess.run(
        [
            str(COLCON),
            "build",
            "--packages-select",  # colcon-package-selection (pinned), as the README's build
            "dp_hil",
            "--base-paths",
            "src",
            "--build-base",
            "build",
            "--install-base",
            "install",
            "--event-handlers",
            "console_direct-",
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return ws / "install"


def test_colcon_install_has_the_ros2_run_layout(install: Path) -> None:
    lib = install / "dp_hil" / "lib" / "dp_hil"
    for exe in (*LOOP, "recorder", "lifecycle_manager", "foxglove", "dp-hil"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), exe
    share = install / "dp_hil" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "dp_hil").is_file()
    assert (share / "dp_hil" / "package.xml").is_file()
    assert (share / "dp_hil" / "launch" / "dp_hil.launch.py").is_file()
    assert (share / "dp_hil" / "config" / "dp_hil.params.yaml").is_file()
    assert (share / "dp_hil" / "config" / "scenarios" / "paper.yaml").is_file()
    assert (share / "dp_hil" / "config" / "foxglove" / "dp_hil.json").is_file()
    assert not (install / "dp_hil" / "bin").exists()  # nothing under generic names on PATH


def test_installed_executable_starts_and_answers(
    install: Path, domain_id: int, tmp_path: Path
) -> None:
    site = next((install / "dp_hil" / "lib").glob("python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(install / "dp_hil"))
    exe = install / "dp_hil" / "lib" / "dp_hil" / "allocator"
    log_path = tmp_path / "allocator.log"
    log = log_path.open("w")
    # cwd elsewhere, so the installed package is used, not the source tree
    popen = subprocess.Popen(
        [str(exe), "--ros-args", "-r", "__ns:=/installed"],
        cwd=tmp_path,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    proc = NodeProcess("allocator", popen, log_path, log)
    try:
        with private_context(domain_id) as ctx:
            node = Node("probe", namespace="/installed", context=ctx)
            # the allocator takes control/wrench only from this namespace's controller node
            controller = Node("controller", namespace="/installed", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            executor.add_node(controller)
            got: list[JointState] = []
            pub = controller.create_publisher(WrenchStamped, "control/wrench", CHAIN_QOS)
            node.create_subscription(JointState, "thrust/command", got.append, CHAIN_QOS)
            # a managed node: configure and activate it as `ros2 lifecycle set` would
            graph = ManagedGraph(node, ["allocator"], lambda: executor.spin_once(timeout_sec=0.02))
            graph.wait_for_services(time.monotonic() + 30.0)
            assert graph.transition("allocator", "configure", time.monotonic() + 10.0)
            graph.transition_until("allocator", "activate", time.monotonic() + 10.0)
            assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 30.0), proc.tail()
            stamp = time.time_ns()  # within the node's stamp window of its (wall) clock
            pub.publish(wrench_msg([1.0, 2.0, 0.3], stamp))
            assert spin_until(executor, lambda: len(got) > 0, 10.0), proc.tail()
            assert stamp_ns(got[0]) == stamp and list(got[0].name)[-1] == "bow"
            executor.shutdown()
            controller.destroy_node()
            node.destroy_node()
        imported = subprocess.run(
            [
                str(Path(sys.executable)),
                "-c",
                "import dp_allocation; print(dp_allocation.__file__)",
            ],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        assert str(site) in imported
    finally:
        codes = stop_nodes([proc])
    assert codes == {"allocator": 0}, proc.log_path.read_text()


def test_a_pip_wheel_puts_only_dp_hil_on_path_and_names_its_dependencies(tmp_path: Path) -> None:
    import zipfile

    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "runs", "build*"))
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    out = subprocess.run(
        [*cmd, "-w", str(tmp_path / "dist"), str(src)], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("dp_hil-*.whl")
    with zipfile.ZipFile(wheel) as z:
        info = next(n for n in z.namelist() if n.endswith(".dist-info/entry_points.txt"))
        scripts = z.read(info).decode()
        meta = z.read(info.replace("entry_points.txt", "METADATA")).decode()
    assert "dp-hil = dp_hil.cli:main" in scripts
    for generic in ("plant", "observer", "controller", "allocator", "recorder", "foxglove"):
        assert f"\n{generic} =" not in scripts, generic
    for dep in ("numpy", "PyYAML", "mcap", "rosbags", "matplotlib"):
        assert f"Requires-Dist: {dep}" in meta, dep
    assert "ros-jazzy-rclpy" in meta and 'extra == "ros"' in meta
