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

from dp_hil.analysis.metrics import compute_metrics
from dp_hil.analysis.samples import trajectory_from_samples
from dp_hil.node_params import params_file_data, params_yaml, scenario_parameters
from dp_hil.ros.conversions import (
    eta_from_pose,
    pose_msg,
)
from dp_hil.ros.node import RT_PRIORITY_ENV
from dp_hil.ros.qos import CHAIN_READER_QOS, DIAGNOSTICS_QOS, SETPOINT_QOS
from dp_hil.ros.topics import (
    CLOCK,
    CONTROL_WRENCH,
    DIAGNOSTICS,
    DISTURBANCE_ESTIMATE,
    DISTURBANCE_TRUTH,
    POSE,
    SETPOINT,
    THRUST_ALLOCATED,
    THRUST_APPLIED,
    THRUST_COMMAND,
    THRUST_SOURCE_TOPICS,
    TWIST,
)
from dp_hil.scenario.scenario import Scenario
from dp_hil.sim.trajectory import Trajectory

NODE_MODULES = {
    "plant": "dp_plant.plant_node",
    "observer": "dp_observer.observer_node",
    "controller": "dp_control.controller_node",
    "allocator": "dp_allocation.allocator_node",
}
RECORDER_MODULE = "dp_hil.bag.recorder_node"
MODULES = {**NODE_MODULES, "recorder": RECORDER_MODULE}
# topic -> (type, publishers, subscribers) the launcher must see before it starts the plant;
# the launcher's own monitor is one of the subscribers, the observer's thrust input is added
# by connections().
CONNECTIONS: dict[str, tuple[type, int, int]] = {
    POSE: (PoseStamped, 1, 2),
    TWIST: (TwistStamped, 1, 3),
    THRUST_APPLIED: (WrenchStamped, 1, 1),
    DISTURBANCE_TRUTH: (WrenchStamped, 1, 1),
    DISTURBANCE_ESTIMATE: (WrenchStamped, 1, 2),
    CONTROL_WRENCH: (WrenchStamped, 1, 2),
    THRUST_COMMAND: (JointState, 1, 2),
    SETPOINT: (PoseStamped, 1, 1),
}


# published only for an observer that reads it (allocator parameter publish_allocated)
_ON_DEMAND: dict[str, tuple[type, int, int]] = {THRUST_ALLOCATED: (WrenchStamped, 1, 1)}


def connections(observer_thrust: str) -> dict[str, tuple[type, int, int]]:
    """CONNECTIONS with the observer counted on the thrust topic it reads."""
    topic = THRUST_SOURCE_TOPICS[observer_thrust]
    msg_type, pubs, subs = {**CONNECTIONS, **_ON_DEMAND}[topic]
    return {**CONNECTIONS, topic: (msg_type, pubs, subs + 1)}


STOP_TIMEOUT_S = 10.0
RECORDER_STOP_TIMEOUT_S = 60.0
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
        MODULES[name],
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
class NodeReport:
    """The last diagnostics key/values one node published."""

    values: dict[str, str] = field(default_factory=dict)
    received: int = 0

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
        self.connections = connections(scn.observer_thrust)
        self.raw: dict[str, list[bytes]] = {
            topic: [] for topic in self.connections if topic != SETPOINT
        }
        for topic, (msg_type, _, _) in self.connections.items():
            if topic != SETPOINT:
                self.create_subscription(
                    msg_type, topic, self._recorder(topic), CHAIN_READER_QOS, raw=True
                )
        self.reports: dict[str, NodeReport] = {}
        self.plant = self.report("plant")
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self._setpoint_pub = self.create_publisher(PoseStamped, SETPOINT, SETPOINT_QOS)
        self._setpoint = scn.eta_d
        self.start_client = self.create_client(Trigger, "plant/start")

    def _recorder(self, topic: str) -> Callable[[bytes], None]:
        samples = self.raw[topic]
        return samples.append

    def report(self, node: str) -> NodeReport:
        return self.reports.setdefault(node, NodeReport())

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith("dp_hil/") and status.hardware_id == self.get_namespace():
                report = self.report(status.name.removeprefix("dp_hil/"))
                report.values = {kv.key: kv.value for kv in status.values}
                report.received += 1

    def publish_setpoint(self) -> None:
        self._setpoint_pub.publish(pose_msg(self._setpoint, 0))

    def missing_connections(self, lockstep: bool) -> list[str]:
        missing = []
        for topic, (_, pubs, subs) in self.connections.items():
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


def expected_counts(steps: int, observer_thrust: str = "applied") -> dict[str, int]:
    """Messages published per chain topic in a run of `steps` samples: states 0..N, and the
    control side answers every state (also N, which the plant no longer integrates)."""
    counts = {
        POSE: steps + 1,
        TWIST: steps + 1,
        DISTURBANCE_ESTIMATE: steps + 1,
        CONTROL_WRENCH: steps + 1,
        THRUST_COMMAND: steps + 1,
        THRUST_APPLIED: steps,
        DISTURBANCE_TRUTH: steps,
    }
    if observer_thrust == "allocated":
        counts[THRUST_ALLOCATED] = steps + 1
    return counts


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
    record: bool = True,
) -> RunResult:
    """Run the scenario through the node graph; raises RunError naming what went wrong.

    param_overrides: per-node parameter values applied on top of the scenario's.
    record: also run the recorder (started first, stopped last) into <out>/bag.
    """
    out = out_dir or default_out_dir(scn, mode)
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    lockstep = mode == "lockstep"
    ns = namespace if namespace.startswith("/") else "/" + namespace
    params = scenario_parameters(scn, mode)
    for node, values in (param_overrides or {}).items():
        params[node].update(values)
    run_info = {"scenario": scn.name, "mode": mode, "namespace": ns, "parameters": params}
    names = list(NODE_MODULES)
    if record:
        params = {
            **params,
            "recorder": {
                "output": str(out / "bag"),
                "topics": [""],
                "flush_period_s": 0.5,
                "run_info": params_yaml(run_info),
            },
        }
        names.insert(0, "recorder")  # up first, so nothing is published before it listens
    params_file = out / "params.yaml"
    params_file.write_text(params_yaml(params_file_data(params, ns, use_sim_time=lockstep)))
    env = ros_environment(domain_id, rt_priority if not lockstep else 0)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    domain = int(env.get("ROS_DOMAIN_ID", "0"))
    need = expected_counts(scn.steps, scn.observer_thrust)

    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    procs: dict[str, NodeProcess] = {}
    codes: dict[str, int] = {}
    try:
        with _StopFlag() as stop:
            monitor = RunMonitor(scn, ns, context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(monitor)
            # the recorder is not in the loop: normal priority, so it never competes with it
            recorder_env = {**env, RT_PRIORITY_ENV: "0"}
            procs = {
                n: start_node(n, ns, params_file, recorder_env if n == "recorder" else env, log_dir)
                for n in names
            }
            monitor.publish_setpoint()

            def spin() -> None:
                executor.spin_once(timeout_sec=0.02)
                if stop.requested:
                    raise RunError("interrupted")
                for p in procs.values():
                    code = p.popen.poll()
                    if code is not None:
                        raise RunError(
                            f"node {p.name} exited with code {code} during the run; "
                            f"its log {p.log_path}:\n{p.tail()}"
                        )

            def wait(
                what: str, done: Callable[[], bool], until: float, detail: Callable[[], str]
            ) -> None:
                while not done():
                    if time.monotonic() > until:
                        raise RunError(f"{what}: {detail()}")
                    spin()

            deadline = time.monotonic() + connect_timeout_s
            wait(
                f"graph not connected after {connect_timeout_s:.0f} s",
                lambda: not monitor.missing_connections(lockstep),
                deadline,
                lambda: "; ".join(monitor.missing_connections(lockstep)),
            )
            # visible in the graph is not matched: every node reports its own endpoints
            wait(
                f"graph not connected after {connect_timeout_s:.0f} s",
                lambda: monitor.plant.values.get("ready") == "True",
                deadline,
                lambda: f"plant reports {monitor.plant.values or 'nothing'}",
            )
            if record:
                topics = {f"{ns}/{t}" for t in need} | ({CLOCK} if lockstep else set())
                wait(
                    f"recorder not subscribed after {connect_timeout_s:.0f} s",
                    lambda: (
                        topics
                        <= set(monitor.report("recorder").values.get("recording", "").split(","))
                    ),
                    deadline,
                    lambda: f"recorder reports {monitor.report('recorder').values}",
                )
            future = monitor.start_client.call_async(Trigger.Request())
            wait(
                "plant/start did not answer",
                future.done,
                time.monotonic() + 10.0,
                lambda: "no response",
            )
            response = future.result()
            if response is None or not response.success:
                raise RunError(f"plant refused to start: {getattr(response, 'message', None)}")
            run_start = time.monotonic()
            _wait_for_end(monitor, scn, need, spin, progress, lockstep, run_start, stall_timeout_s)
            run_wall = time.monotonic() - run_start
            # last diagnostics: the plant's latency figures, the recorder's counts
            settle = time.monotonic() + 3.0
            controller_reports = monitor.report("controller").received
            while time.monotonic() < settle and not (
                monitor.plant.values.get("finished") == "True"
                and monitor.report("controller").received > controller_reports
                and (not record or _recorder_has(monitor, ns, need))
            ):
                spin()
            recorder = procs.pop("recorder", None)
            codes = stop_nodes(list(procs.values()))
            if recorder is not None:  # last, and it may need a moment to write the summary
                codes.update(stop_nodes([recorder], RECORDER_STOP_TIMEOUT_S))
            procs = {}
    finally:
        if procs:
            codes.update(stop_nodes(list(procs.values())))
        rclpy.try_shutdown(context=context)
    failed = {name: code for name, code in codes.items() if code != 0}
    if failed:
        raise RunError(f"nodes did not exit cleanly: {failed} (logs in {log_dir})")
    traj = trajectory_from_samples(monitor.raw, scn.plant.thruster_names, scn.plant.B)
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
        "omega_hat_max_abs": monitor.report("controller").number("omega_hat_max_abs"),
    }
    traj.save_npz(str(out / "trajectory.npz"))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return RunResult(traj, metrics, codes, metrics["graph"]["messages"], run_wall, out)


def _recorder_has(monitor: RunMonitor, ns: str, need: dict[str, int]) -> bool:
    values = monitor.report("recorder").values
    return all(int(values.get(f"count[{ns}/{t}]", "0")) >= c for t, c in need.items())


def _wait_for_end(
    monitor: RunMonitor,
    scn: Scenario,
    need: dict[str, int],
    spin: Callable[[], None],
    progress: TextIO | None,
    lockstep: bool,
    run_start: float,
    stall_timeout_s: float,
) -> None:
    """Spin until every chain topic holds the whole run (states 0..N, controls 0..N-1)."""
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
