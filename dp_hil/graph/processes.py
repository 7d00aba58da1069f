"""The graph's OS processes: their environment, starting one (in its own session, dying with the
launcher, optionally in a network namespace), stopping them all."""

from __future__ import annotations

import ctypes
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from dp_hil.graph.setns import preexec_into
from dp_hil.ros.process import EXECUTOR_ENV, RT_PRIORITY_ENV
from dp_hil.ros.roster import module_of

# Fast DDS participant profile: announce for 3 s at start-up (the file says why)
DISCOVERY_PROFILE = Path(__file__).with_name("fastdds_discovery.xml")
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
STOP_TIMEOUT_S = 10.0
# the UDP ports the launcher gives its own links (NMEA, the command datagram): below 7400, the
# first DDS port (RTPS: 7400 + 250 domain + ...), above the privileged ones and the common few
LAUNCHER_PORTS = (2000, 7400)
_PR_SET_PDEATHSIG = 1


@dataclass
class NodeProcess:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path
    log: TextIO

    def tail(self, lines: int = 15) -> str:
        if not self.log.closed:
            self.log.flush()
        text = self.log_path.read_text(errors="replace").splitlines()
        return "\n".join(f"    {line}" for line in text[-lines:])


def ros_environment(
    domain_id: int | None, rt_priority: int = 0, executor: str | None = None
) -> dict[str, str]:
    """Environment for every process of a run: DDS on this machine, on the run's domain.

    rt_priority > 0 asks the nodes for SCHED_FIFO at that priority (realtime mode); executor:
    the nodes' executor (dp_common.choices.Executor; None: $DP_HIL_EXECUTOR or the default).
    """
    env = dict(os.environ)
    if executor is not None:
        env[EXECUTOR_ENV] = str(executor)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault(PROFILE_ENV, str(DISCOVERY_PROFILE))
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env[RT_PRIORITY_ENV] = str(rt_priority)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault(
        "PYTHONFAULTHANDLER", "1"
    )  # a crash in the middleware: its Python stack in the log
    return env


def start_node(
    name: str,
    namespace: str,
    params_file: Path,
    env: dict[str, str],
    log_dir: Path,
    log_name: str | None = None,
    netns: str | None = None,
) -> NodeProcess:
    """The node's process (its own session; SIGTERM when the launcher dies); netns: in that
    network namespace (--split netns)."""
    log_path = log_dir / f"{log_name or name}.log"
    log = log_path.open("w")
    cmd = [
        sys.executable,
        "-m",
        module_of(name),
        "--ros-args",
        "-r",
        f"__ns:={namespace}",
        "-r",
        f"__node:={name}",
        "--params-file",
        str(params_file),
    ]
    popen = subprocess.Popen(
        cmd,
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
        preexec_fn=die_with_parent if netns is None else in_netns(netns),
    )
    return NodeProcess(name, popen, log_path, log)


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port nothing listens on now, below DDS's port space: RTPS maps domain d to ports
    from 7400 + 250 d (discovery goes to a range of them for every participant id, from
    processes' ephemeral ports), so a port the system would choose (32768 and up) can be one
    the run's own domain announces itself to, and a stranger's datagrams arrive on it."""
    chooser = random.Random()
    for _ in range(64):
        port = chooser.randrange(*LAUNCHER_PORTS)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind((host, port))
            except OSError:
                continue  # in use: another
        return port
    raise RuntimeError(f"no free UDP port in {LAUNCHER_PORTS} on {host}")


def die_with_parent() -> None:
    """In the child: get SIGTERM if the launcher dies, so no node outlives it (Linux)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def in_netns(netns: str) -> Callable[[], None]:
    """A preexec_fn: die with the parent, and run in network namespace netns."""
    move = preexec_into(netns)

    def prepare() -> None:
        die_with_parent()
        move()

    return prepare


def stop_nodes(procs: list[NodeProcess], timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int]:
    """SIGINT every process group, SIGKILL what is left after timeout_s; returns exit codes."""
    for p in procs:
        if p.popen.poll() is None:
            try:
                os.killpg(p.popen.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + timeout_s
    codes: dict[str, int] = {}
    for p in procs:
        try:
            codes[p.name] = p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.popen.wait()
            codes[p.name] = -signal.SIGKILL
        p.log.close()
    return codes
