"""`dp-hil run`: start the four nodes as OS processes, wait for the graph, run, stop, report.

The launcher's own rclpy node (RunMonitor) publishes the setpoint, starts the plant through its
~/start service once every connection of the topic contract is discovered, and subscribes raw
(no deserialization on the hot path) to the chain topics to build the run's trajectory.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dp_hil.conversions import (
    eta_from_pose,
    nu_from_twist,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    thrust_from_joint_state,
)
from dp_hil.metrics import compute_metrics
from dp_hil.node_params import params_file_data, params_yaml, scenario_parameters
from dp_hil.node_runtime import RT_PRIORITY_ENV
from dp_hil.qos import CHAIN_QOS, DIAGNOSTICS_QOS, SETPOINT_QOS
from dp_hil.scenario import Scenario
from dp_hil.topics import (
    CLOCK,
    CONTROL_WRENCH,
    DIAGNOSTICS,
    DISTURBANCE_ESTIMATE,
    DISTURBANCE_TRUTH,
    POSE,
    SETPOINT,
    THRUST_APPLIED,
    THRUST_COMMAND,
    TWIST,
)
from dp_hil.trajectory import Trajectory

NODE_MODULES = {
    "plant": "dp_plant.plant_node",
    "observer": "dp_observer.observer_node",
    "controller": "dp_control.controller_node",
    "allocator": "dp_allocation.allocator_node",
}
# topic -> (type, publishers, subscribers) the launcher must see before it starts the plant;
# the launcher's own monitor is one of the subscribers.
CONNECTIONS: dict[str, tuple[type, int, int]] = {
    POSE: (PoseStamped, 1, 2),
    TWIST: (TwistStamped, 1, 3),
    THRUST_APPLIED: (WrenchStamped, 1, 2),
    DISTURBANCE_TRUTH: (WrenchStamped, 1, 1),
    DISTURBANCE_ESTIMATE: (WrenchStamped, 1, 2),
    CONTROL_WRENCH: (WrenchStamped, 1, 2),
    THRUST_COMMAND: (JointState, 1, 2),
    SETPOINT: (PoseStamped, 1, 1),
}
STOP_TIMEOUT_S = 10.0
_PR_SET_PDEATHSIG = 1


class RunError(RuntimeError):
    """The run could not complete; the message says which node or connection failed."""


def _die_with_parent() -> None:
    """In the child: get SIGTERM if the launcher dies, so no node outlives it (Linux)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class NodeProcess:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path
    log: TextIO

    def tail(self, lines: int = 15) -> str:
        self.log.flush()
        text = self.log_path.read_text(errors="replace").splitlines()
        return "\n".join(f"    {line}" for line in text[-lines:])


def ros_environment(domain_id: int | None, rt_priority: int = 0) -> dict[str, str]:
    """Environment for every process of a run: DDS on this machine, on the run's domain.

    rt_priority > 0 asks the nodes for SCHED_FIFO at that priority (realtime mode).
    """
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env[RT_PRIORITY_ENV] = str(rt_priority)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def start_node(
    name: str, namespace: str, params_file: Path, env: dict[str, str], log_dir: Path
) -> NodeProcess:
    log_path = log_dir / f"{name}.log"
    log = log_path.open("w")
    cmd = [
        sys.executable,
        "-m",
        NODE_MODULES[name],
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
        preexec_fn=_die_with_parent,
    )
    return NodeProcess(name, popen, log_path, log)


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


@dataclass
class PlantReport:
    values: dict[str, str] = field(default_factory=dict)

    def integer(self, key: str) -> int | None:
        try:
            return int(self.values[key])
        except (KeyError, ValueError):
            return None

    def number(self, key: str) -> float | None:
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return None


class RunMonitor(Node):
    """Setpoint publisher, plant starter and raw recorder of the chain topics for one run."""

    def __init__(self, scn: Scenario, namespace: str, context: Context) -> None:
        super().__init__("dp_hil_launcher", namespace=namespace, context=context)
        self.raw: dict[str, list[bytes]] = {topic: [] for topic in CONNECTIONS if topic != SETPOINT}
        for topic, (msg_type, _, _) in CONNECTIONS.items():
            if topic != SETPOINT:
                self.create_subscription(
                    msg_type, topic, self._recorder(topic), CHAIN_QOS, raw=True
                )
        self.plant = PlantReport()
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self._setpoint_pub = self.create_publisher(PoseStamped, SETPOINT, SETPOINT_QOS)
        self._setpoint = scn.eta_d
        self.start_client = self.create_client(Trigger, "plant/start")

    def _recorder(self, topic: str) -> Callable[[bytes], None]:
        samples = self.raw[topic]
        return samples.append

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == "dp_hil/plant" and status.hardware_id == self.get_namespace():
                self.plant.values = {kv.key: kv.value for kv in status.values}

    def publish_setpoint(self) -> None:
        self._setpoint_pub.publish(pose_msg(self._setpoint, 0))

    def missing_connections(self, lockstep: bool) -> list[str]:
        missing = []
        for topic, (_, pubs, subs) in CONNECTIONS.items():
            name = self.resolve_topic_name(topic)
            n_pub, n_sub = self.count_publishers(name), self.count_subscribers(name)
            if n_pub < pubs or n_sub < subs:
                missing.append(f"{name}: {n_pub}/{pubs} publishers, {n_sub}/{subs} subscribers")
        if lockstep and self.count_publishers(CLOCK) < 1:
            missing.append(f"{CLOCK}: no publisher")
        if not self.start_client.service_is_ready():
            missing.append(f"{self.resolve_topic_name('plant/start')}: service not ready")
        return missing

    def latest_pose(self) -> np.ndarray | None:
        samples = self.raw[POSE]
        return eta_from_pose(deserialize_message(samples[-1], PoseStamped)) if samples else None


@dataclass
class RunResult:
    trajectory: Trajectory
    metrics: dict[str, Any]
    exit_codes: dict[str, int]
    counts: dict[str, int]
    wall_time_s: float
    out_dir: Path


def _by_stamp(
    samples: list[bytes], msg_type: type, convert: Callable[[Any], np.ndarray]
) -> dict[int, np.ndarray]:
    out = {}
    for raw in samples:
        msg = deserialize_message(raw, msg_type)
        out[stamp_ns(msg)] = convert(msg)
    return out


def trajectory_from_samples(raw: dict[str, list[bytes]], scn: Scenario) -> Trajectory:
    """Assemble the run's Trajectory from the recorded raw CDR samples, matched by stamp."""
    names = scn.plant.thruster_names
    poses = _by_stamp(raw[POSE], PoseStamped, eta_from_pose)
    stamps = sorted(poses)
    if not stamps:
        raise RunError("no state samples were received")
    twists = _by_stamp(raw[TWIST], TwistStamped, nu_from_twist)
    estimates = _by_stamp(raw[DISTURBANCE_ESTIMATE], WrenchStamped, tau_from_wrench)
    wrenches = _by_stamp(raw[CONTROL_WRENCH], WrenchStamped, tau_from_wrench)
    commands = _by_stamp(
        raw[THRUST_COMMAND], JointState, lambda m: thrust_from_joint_state(m, names)
    )
    applied = _by_stamp(raw[THRUST_APPLIED], WrenchStamped, tau_from_wrench)
    truth = _by_stamp(raw[DISTURBANCE_TRUTH], WrenchStamped, tau_from_wrench)
    nan3 = np.full(3, np.nan)
    steps = stamps[:-1]
    eta = np.array([poses[s] for s in stamps])
    eta[:, 2] = np.unwrap(eta[:, 2])
    tau_applied = np.array([applied.get(s, nan3) for s in steps]).reshape(-1, 3)
    # thrust/applied carries B u_applied; per-thruster forces come back through pinv(B): exact
    # for a square B (CS2), only the minimum-norm split for more thrusters than DOF
    b_pinv = np.linalg.pinv(scn.plant.B)
    return Trajectory(
        t=(np.array(stamps) - stamps[0]) * 1e-9,
        eta=eta,
        nu=np.array([twists.get(s, nan3) for s in stamps]),
        d_hat=np.array([estimates.get(s, nan3) for s in stamps]),
        tau_cmd=np.array([wrenches.get(s, nan3) for s in steps]).reshape(-1, 3),
        u_cmd=np.array([commands.get(s, np.full(len(names), np.nan)) for s in steps]).reshape(
            -1, len(names)
        ),
        u_applied=(tau_applied @ b_pinv.T).reshape(-1, len(names)),
        tau_applied=tau_applied,
        d_true=np.array([truth.get(s, nan3) for s in steps]).reshape(-1, 3),
        thruster_names=names,
    )


def default_out_dir(scn: Scenario, mode: str) -> Path:
    return Path("runs") / f"{scn.name}-{mode}-{datetime.now():%Y%m%d-%H%M%S}"


class _StopFlag:
    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.requested = True

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def run_graph(
    scn: Scenario,
    mode: str = "lockstep",
    out_dir: Path | None = None,
    domain_id: int | None = None,
    namespace: str = "/cs2",
    progress: TextIO | None = sys.stderr,
    connect_timeout_s: float = 30.0,
    stall_timeout_s: float = 20.0,
    param_overrides: dict[str, dict[str, Any]] | None = None,
    rt_priority: int = 0,
) -> RunResult:
    """Run the scenario through the node graph; raises RunError naming what went wrong.

    param_overrides: per-node parameter values applied on top of the scenario's.
    """
    out = out_dir or default_out_dir(scn, mode)
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    lockstep = mode == "lockstep"
    params = scenario_parameters(scn, mode)
    for node, values in (param_overrides or {}).items():
        params[node].update(values)
    params_file = out / "params.yaml"
    params_file.write_text(params_yaml(params_file_data(params, namespace, use_sim_time=lockstep)))
    env = ros_environment(domain_id, rt_priority if not lockstep else 0)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    domain = int(env.get("ROS_DOMAIN_ID", "0"))

    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    procs: list[NodeProcess] = []
    codes: dict[str, int] = {}
    try:
        with _StopFlag() as stop:
            monitor_ns = namespace if namespace.startswith("/") else "/" + namespace
            monitor = RunMonitor(scn, monitor_ns, context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(monitor)
            procs = [start_node(n, monitor_ns, params_file, env, log_dir) for n in NODE_MODULES]
            monitor.publish_setpoint()

            def spin(check_stop: bool = True) -> None:
                executor.spin_once(timeout_sec=0.02)
                if check_stop and stop.requested:
                    raise RunError("interrupted")
                for p in procs:
                    code = p.popen.poll()
                    if code is not None:
                        raise RunError(
                            f"node {p.name} exited with code {code} during the run; "
                            f"its log {p.log_path}:\n{p.tail()}"
                        )

            deadline = time.monotonic() + connect_timeout_s
            while missing := monitor.missing_connections(lockstep):
                if time.monotonic() > deadline:
                    raise RunError(
                        f"graph not connected after {connect_timeout_s:.0f} s: "
                        + "; ".join(missing)
                    )
                spin()
            # graph visible; now every writer/reader pair must be matched (the plant knows)
            while monitor.plant.values.get("ready") != "True":
                if time.monotonic() > deadline:
                    raise RunError(
                        f"graph not connected after {connect_timeout_s:.0f} s: plant reports "
                        f"{monitor.plant.values or 'nothing'}"
                    )
                spin()
            future = monitor.start_client.call_async(Trigger.Request())
            while not future.done():
                spin()
            response = future.result()
            if response is None or not response.success:
                raise RunError(f"plant refused to start: {getattr(response, 'message', None)}")
            run_start = time.monotonic()
            _wait_for_end(monitor, scn, spin, progress, lockstep, run_start, stall_timeout_s)
            run_wall = time.monotonic() - run_start
            # the plant's last diagnostics carry its latency and deadline figures
            report_deadline = time.monotonic() + 2.5
            while monitor.plant.values.get("finished") != "True":
                if time.monotonic() > report_deadline:
                    break
                spin()
            codes = stop_nodes(procs)
            procs = []
    finally:
        if procs:
            codes = stop_nodes(procs)
        rclpy.try_shutdown(context=context)
    failed = {name: code for name, code in codes.items() if code != 0}
    if failed:
        raise RunError(f"nodes did not exit cleanly: {failed} (logs in {log_dir})")
    traj = trajectory_from_samples(monitor.raw, scn)
    metrics = compute_metrics(traj, scn.eta_d)
    sim_time = float(traj.t[-1])
    metrics["graph"] = {
        "mode": mode,
        "wall_time_s": run_wall,
        "real_time_factor": sim_time / run_wall if run_wall > 0 else math.inf,
        **{
            k: monitor.plant.integer(k)
            for k in ("deadline_misses", "late_commands", "lockstep_timeouts", "samples")
        },
        **{
            k: monitor.plant.number(k)
            for k in ("latency_p50_ms", "latency_p99_ms", "latency_max_ms")
        },
        "messages": {topic: len(samples) for topic, samples in monitor.raw.items()},
    }
    traj.save_npz(str(out / "trajectory.npz"))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return RunResult(traj, metrics, codes, metrics["graph"]["messages"], run_wall, out)


def _wait_for_end(
    monitor: RunMonitor,
    scn: Scenario,
    spin: Callable[[], None],
    progress: TextIO | None,
    lockstep: bool,
    run_start: float,
    stall_timeout_s: float,
) -> None:
    """Spin until every chain topic holds the whole run (states 0..N, controls 0..N-1)."""
    n = scn.steps
    need = {
        POSE: n + 1,
        TWIST: n + 1,
        DISTURBANCE_ESTIMATE: n + 1,
        CONTROL_WRENCH: n,
        THRUST_COMMAND: n,
        THRUST_APPLIED: n,
        DISTURBANCE_TRUTH: n,
    }
    last_count, last_change, last_print = -1, time.monotonic(), 0.0
    while any(len(monitor.raw[t]) < count for t, count in need.items()):
        spin()
        now = time.monotonic()
        count = len(monitor.raw[POSE])
        if count != last_count:
            last_count, last_change = count, now
        elif now - last_change > stall_timeout_s:
            short = {
                t: f"{len(monitor.raw[t])}/{c}" for t, c in need.items() if len(monitor.raw[t]) < c
            }
            raise RunError(
                f"run stalled for {stall_timeout_s:.0f} s at sample {count - 1}: {short}; "
                f"plant says {monitor.plant.values or 'nothing'}"
            )
        if progress is not None and now - last_print >= 1.0 and count > 0:
            last_print = now
            eta = monitor.latest_pose()
            sim_t = (count - 1) * scn.dt
            if eta is not None:
                pos = float(np.hypot(*(eta[:2] - scn.eta_d[:2])))
                rtf = sim_t / max(now - run_start, 1e-9)
                print(
                    f"[{'lockstep' if lockstep else 'realtime'}] t = {sim_t:6.2f} / "
                    f"{scn.duration_s:.1f} s   |e| = {pos:7.4f} m   RTF {rtf:5.2f}",
                    file=progress,
                    flush=True,
                )
