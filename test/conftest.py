"""DDS hygiene for every test: localhost discovery and a domain of this run only.

Set here, before any test imports rclpy or starts a process, so children inherit both.
"""

import os
import random
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from test import fault_table
from test.disk import mount_small_disk

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# the launcher's Fast DDS profile (quick discovery of late-starting processes), for the test
# process's own nodes and every process it starts
os.environ.setdefault(
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    os.path.abspath(
        os.path.join(os.path.dirname(__file__), "..", "dp_hil", "graph", "fastdds_discovery.xml")
    ),
)
# A distinct domain per run (parallel CI runs and a developer's own graph never cross-talk).
# Fast DDS's port mapping keeps domains below 233.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randrange(20, 230)))
DOMAIN_ID = int(os.environ["ROS_DOMAIN_ID"])
# Every process this run starts inherits this mark; the clean-up below stops only those, never
# a developer's own dp_hil nodes that happen to be on the same domain.
RUN_MARK = f"DP_HIL_TEST_RUN={os.getpid()}-{time.time_ns()}"
os.environ[RUN_MARK.split("=")[0]] = RUN_MARK.split("=")[1]


@pytest.fixture(scope="session")
def domain_id() -> int:
    return DOMAIN_ID


NODE_PATTERN = (
    r"dp_(plant|observer|control|allocation)\.\w+_node"
    r"|lib/dp_hil/(plant|observer|controller|allocator)"
)


@pytest.fixture(scope="session", autouse=True)
def no_node_survives():
    """After the whole run, no node process of this test run (its RUN_MARK) may be left (they
    are stopped too); other dp_hil processes on the machine are left alone."""
    import subprocess

    yield
    out = subprocess.run(["pgrep", "-f", NODE_PATTERN], capture_output=True, text=True)
    mine = []
    for pid in out.stdout.split():
        try:
            env = open(f"/proc/{pid}/environ", "rb").read().split(b"\0")
        except OSError:
            continue
        if RUN_MARK.encode() in env:
            mine.append(int(pid))
    for pid in mine:
        os.kill(pid, 9)
    assert not mine, f"node processes survived the tests: {mine}"


def pytest_terminal_summary(terminalreporter: Any) -> None:
    """The fault table the fault tests filled (test/fault_table.py), when they ran."""
    if fault_table.rows():
        terminalreporter.section("fault table (realtime graph, test/graph/test_faults.py)")
        for line in [*fault_table.table(), "", *fault_table.NOTES]:
            terminalreporter.write_line(line)
    if fault_table.CONFIG_TABLE:
        terminalreporter.section("configuration errors (test/graph/test_faults.py)")
        for line in ["| file | result | message |", "|---|---|---|", *fault_table.CONFIG_TABLE]:
            terminalreporter.write_line(line)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A real 4 MiB tmpfs (needs root, as CI runs; skipped with the reason otherwise)."""
    disk = tmp_path / "disk"
    mount_small_disk(disk, 4096)
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
