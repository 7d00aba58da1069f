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
# Fast DDS's port mapping keeps domains below 233. pytest-xdist's workers (gw0, gw1, ...) inherit
# the run's domain and each takes the next one up, so two workers' graphs never meet either.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randrange(20, 230)))
WORKER = os.environ.get("PYTEST_XDIST_WORKER")
if WORKER is not None:
    os.environ["ROS_DOMAIN_ID"] = str(
        (int(os.environ["ROS_DOMAIN_ID"]) + 1 + int(WORKER[2:])) % 233
    )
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


def pytest_sessionfinish(session: pytest.Session) -> None:
    """In an xdist worker: hand the fault table this worker filled to the controller, which
    prints it (the tables live in the process that ran the fault tests)."""
    output = getattr(session.config, "workeroutput", None)
    if output is not None:
        output["fault_table"] = fault_table.state()


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: Any) -> None:
    """In the xdist controller: take in the fault table of a worker that is done."""
    state = getattr(node, "workeroutput", {}).get("fault_table")
    if state is not None:
        fault_table.merge(state)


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
