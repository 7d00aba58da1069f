"""`dp-hil run`: start the nodes as OS processes, bring them up through their lifecycle, run,
stop, report.

The launcher's own rclpy node (RunMonitor) publishes the setpoint and drives the lifecycle
transitions (dp_hil.graph.lifecycle: configure all, activate the control side, the recorder,
then the plant); it follows the run on the nodes' /diagnostics. The run's trajectory comes from
the bag when the run is recorded; the launcher subscribes (raw, no deserialization) to the chain
topics itself only when nothing else keeps them: without recording, or with --on-disk-full
continue (the live samples stand in for a bag closed early). A second lossless reader on every
chain topic doubled the recorder's cost to every publisher (docs/performance.md). The plant
deactivates itself when the run is over. Which topics exist, who reads them and how many
messages a run has: the topic table.
"""

from __future__ import annotations

import bisect
import ctypes
import json
import math
import os
import pickle
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from dp_common.params import EXECUTORS
from dp_hil.analysis.metrics import compute_metrics
from dp_hil.analysis.samples import trajectory_from_samples
from dp_hil.bag.bagfile import metadata_counts, read_bag
from dp_hil.graph.keystore import create, middleware_problem, secure_environment
from dp_hil.graph.lifecycle import INACTIVE, LifecycleError, LifecycleSupervisor, ManagedGraph
from dp_hil.graph.lifecycle_policy import OnDeparture
from dp_hil.graph.link import LinkSpec
from dp_hil.graph.netns import Side, SplitError, two_hosts
from dp_hil.graph.setns import preexec_into
from dp_hil.ros.conversions import eta_from_pose, pose_msg
from dp_hil.ros.node import (
    ERROR,
    EXECUTOR_ENV,
    LIFECYCLE_FROM,
    LIFECYCLE_FROM_CHOICES,
    OK,
    RT_PRIORITY_ENV,
    StopFlag,
    diagnostics_msg,
)
from dp_hil.ros.qos import CHAIN_READER_QOS, DIAGNOSTICS_QOS, SETPOINT_QOS
from dp_hil.ros.roster import LAUNCHER, LOOP, RESPAWNABLE, ROLES, host_of, module_of
from dp_hil.ros.topics import (
    BY_NAME,
    DIAGNOSTICS,
    PLANT_POSE_KEYS,
    POSE,
    SENSOR_PATH,
    SETPOINT,
    TRUTH_POSE,
    absolute,
    existing,
    expected_counts,
    message_class,
)
from dp_hil.scenario.params_file import params_file_data, params_yaml
from dp_hil.scenario.scenario import Scenario
from dp_hil.sim.trajectory import Trajectory

NODE_MODULES = {name: module_of(name) for name in LOOP}  # the four loop nodes (the roster)
MODULES = {role.name: role.module for role in ROLES}
# discovery time given to an already running graph before ours is checked against it
DUPLICATE_SETTLE_S = 0.25
# Fast DDS participant profile: announce for 3 s at start-up (the file says why)
DISCOVERY_PROFILE = Path(__file__).with_name("fastdds_discovery.xml")
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
STOP_TIMEOUT_S = 10.0
# what the launcher does when a node process exits during the run (after bring-up)
ON_NODE_EXIT = ("abort", "continue", "respawn")
ON_DISK_FULL = ("stop", "continue")
SENSOR_QOS = ("reliable", "best_effort")
SPLITS = ("netns",)  # --split: the vessel and the control side on two hosts (dp_hil.graph.netns)
MAX_RESPAWNS = 3
EXIT_BAD_PARAMETER = 2  # a node refused its parameters: a respawn would only refuse them again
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


SECURITY_KEYS = tuple(secure_environment(Path(".")))


def secure_graph(keystore: Path) -> dict[str, str]:
    """The security environment of a graph on keystore (made when it does not exist yet);
    RunError when the middleware cannot do it."""
    if not keystore.exists():
        try:
            create(keystore)
        except (RuntimeError, OSError) as exc:
            raise RunError(f"--secure: cannot make the keystore {keystore}: {exc}") from exc
    problem = middleware_problem(keystore)
    if problem:
        raise RunError(f"--secure: {problem}")
    return secure_environment(keystore)


def ros_environment(
    domain_id: int | None, rt_priority: int = 0, executor: str | None = None
) -> dict[str, str]:
    """Environment for every process of a run: DDS on this machine, on the run's domain.

    rt_priority > 0 asks the nodes for SCHED_FIFO at that priority (realtime mode); executor:
    the nodes' executor (dp_hil.ros.node.EXECUTORS; None: $DP_HIL_EXECUTOR or the default).
    """
    env = dict(os.environ)
    if executor is not None:
        env[EXECUTOR_ENV] = executor
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault(PROFILE_ENV, str(DISCOVERY_PROFILE))
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env[RT_PRIORITY_ENV] = str(rt_priority)
    env.setdefault("PYTHONUNBUFFERED", "1")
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
        preexec_fn=_die_with_parent if netns is None else _in_netns(netns),
    )
    return NodeProcess(name, popen, log_path, log)


def _in_netns(netns: str) -> Callable[[], None]:
    move = preexec_into(netns)

    def prepare() -> None:
        _die_with_parent()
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
    """Setpoint publisher, lifecycle driver and, if live, raw reader of the chain topics."""

    def __init__(
        self,
        scn: Scenario,
        params: dict[str, dict[str, Any]],
        namespace: str,
        context: Context,
        live: bool = True,
    ) -> None:
        super().__init__(LAUNCHER, namespace=namespace, context=context)
        self.dt = scn.dt
        self.live = live
        self.chain = [t for t in existing(params) if t.chain] if live else []
        self.raw: dict[str, list[bytes]] = {t.name: [] for t in self.chain}
        self._subs = [
            self.create_subscription(
                message_class(t.type), t.name, self.raw[t.name].append, CHAIN_READER_QOS, raw=True
            )
            for t in self.chain
        ]
        self.reports: dict[str, NodeReport] = {}
        self.plant = self.report("plant")
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self._setpoint_pub = self.create_publisher(PoseStamped, SETPOINT, SETPOINT_QOS)
        self._setpoint = scn.eta_d
        self._events_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.events: list[dict[str, Any]] = []

    def event(self, level: str, message: str, **values: Any) -> None:
        """A fault ("error") or a recovery ("ok"): kept for the metrics and published on
        /diagnostics as dp_hil/launcher, so the bag has it."""
        self.events.append(
            {
                "level": level,
                "message": message,
                "sample": self.samples(),  # not live: resolved from the bag after the run
                "wall_time_ns": time.time_ns(),
                **values,
            }
        )
        code = ERROR if level == "error" else OK
        self._events_pub.publish(diagnostics_msg(self, code, "dp_hil/launcher", message, values))

    def samples(self) -> int:
        """Samples the plant has published as far as the launcher knows (live: seen; else the
        plant's last report)."""
        if self.live:
            return len(self.raw.get(TRUTH_POSE, []))
        step = self.plant.integer("step")
        return 0 if step is None else step + 1

    def sim_time(self) -> float:
        """The plant's time [s] as far as the launcher has seen it."""
        return max(0, self.samples() - 1) * self.dt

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

    def unmatched(self) -> list[str]:
        """Chain topics the monitor's own subscriptions are not matched on yet."""
        return [
            self.resolve_topic_name(t.name)
            for t, sub in zip(self.chain, self._subs, strict=True)
            if sub.get_publisher_count() < 1
        ]

    def latest_pose(self) -> np.ndarray | None:
        """The vessel's latest true pose: the live sample, or the plant's last report."""
        samples = self.raw.get(TRUTH_POSE, [])
        if samples:
            return eta_from_pose(deserialize_message(samples[-1], PoseStamped))
        values = [self.plant.number(k) for k in PLANT_POSE_KEYS]
        return None if None in values else np.array(values, dtype=float)


@dataclass
class RunResult:
    trajectory: Trajectory
    metrics: dict[str, Any]
    exit_codes: dict[str, int]
    counts: dict[str, int]
    wall_time_s: float
    out_dir: Path


_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_namespace(namespace: str) -> None:
    """A ValueError naming what is wrong with a ROS namespace (/cs2, /fleet/vessel_1)."""
    tokens = namespace.strip("/").split("/") if namespace.strip("/") else []
    bad = [t for t in tokens if not _NAME_TOKEN.fullmatch(t)]
    if not tokens:
        raise ValueError(f"namespace {namespace!r}: the graph needs one below / (e.g. /cs2)")
    if bad or "//" in namespace:
        raise ValueError(
            f"namespace {namespace!r} is not a ROS namespace: tokens of letters, digits and _ "
            f"that do not start with a digit, separated by / (e.g. /cs2)"
            + (f"; not valid: {bad}" if bad else "")
        )


def default_out_dir(scn: Scenario, mode: str) -> Path:
    return Path("runs") / f"{scn.name}-{mode}-{datetime.now():%Y%m%d-%H%M%S}"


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
    on_node_exit: str = "respawn",
    on_disk_full: str = "stop",
    executor: str | None = None,
    split: str | None = None,
    link: LinkSpec | None = None,
    sensor_qos: str = "reliable",
    foxglove_port: int | None = None,
    lifecycle_from: str = "any",
    on_lifecycle_departure: str = "restore",
    secure: Path | None = None,
) -> RunResult:
    """Run the scenario through the node graph; raises RunError naming what went wrong.

    param_overrides: per-node parameter values applied on top of the scenario's.
    record: also run the recorder (started and configured first, stopped first) into <out>/bag.
    on_node_exit: when a control-side node (observer, controller, allocator) exits during the
    run: abort the run, continue without it (the plant's watchdog holds the safe state), or
    respawn it (at most MAX_RESPAWNS times; it is configured and activated again and control
    resumes). The plant or the recorder exiting, a node refusing its parameters, or any exit
    during bring-up always aborts. Each fault and recovery is an event on /diagnostics
    (dp_hil/launcher, so in the bag) and in metrics["graph"]["node_events"].
    on_disk_full: when the recorder closes the bag early (the disk under it is full; the bag is
    valid up to then): stop the run (RunError naming the bag) or continue it unrecorded (the
    metrics from the live samples; metrics["graph"]["recording"] says what the bag lacks).
    executor: the nodes' executor, "events" (default) or "single" (dp_hil.ros.node).
    split: "netns" runs the vessel (plant) and the control side (everything else, the
    launcher's own node too) in two network namespaces joined by a veth pair, DDS over UDP
    across it (dp_hil.graph.netns; needs root); None: one host.
    link: with split, the link's delay, jitter and loss (dp_hil.graph.link, in user space);
    None: a plain veth pair. Counters in metrics["graph"]["split"]["link"].
    sensor_qos: the sensor path's QoS (sensors/pose, sensors/twist): "reliable" (the table's)
    or "best_effort" (volatile; a lost sample is not repeated, the observer goes on without it).
    foxglove_port: also run the Foxglove live view (dp_hil.viz.foxglove_node) on this port
    (0: any free one; its log says which); None: no live view.
    lifecycle_from: "any" (every client of a node's lifecycle services) or "manager" (the nodes
    take transitions only while the launcher is their only lifecycle client; dp_hil.ros.node).
    Supervision: a node that leaves active without the launcher asking is brought back
    (on_lifecycle_departure restore) or only reported (report: e.g. an operator pausing the
    plant by hand), an event in metrics["graph"]["node_events"] and a record in
    ["lifecycle_departures"]; the
    vessel leaving every plausible state fails the run (dp_plant.plausibility).
    secure: a DDS-Security keystore (dp_hil.graph.keystore; made there when the directory does
    not exist): every process, the launcher's own node too, runs in its enclave /dp_hil with
    the strategy Enforce. RunError (before any process starts) when this python's middleware
    has no security libraries, saying how to get them.
    """
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)} or None, got {split!r}")
    if executor is not None and executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {list(EXECUTORS)}, got {executor!r}")
    if on_node_exit not in ON_NODE_EXIT:
        raise ValueError(f"on_node_exit must be one of {list(ON_NODE_EXIT)}, got {on_node_exit!r}")
    if on_disk_full not in ON_DISK_FULL:
        raise ValueError(f"on_disk_full must be one of {list(ON_DISK_FULL)}, got {on_disk_full!r}")
    if link is not None and split is None:
        raise ValueError("a link setting needs split='netns' (--split netns)")
    if sensor_qos not in SENSOR_QOS:
        raise ValueError(f"sensor_qos must be one of {list(SENSOR_QOS)}, got {sensor_qos!r}")
    check_namespace(namespace)
    if foxglove_port is not None and not 0 <= foxglove_port <= 65535:
        raise ValueError(f"foxglove port must be 0-65535, got {foxglove_port}")
    if on_lifecycle_departure not in set(OnDeparture):
        raise ValueError(
            f"on_lifecycle_departure must be one of {[str(c) for c in OnDeparture]}, got "
            f"{on_lifecycle_departure!r}"
        )
    if lifecycle_from not in LIFECYCLE_FROM_CHOICES:
        raise ValueError(
            f"lifecycle_from must be one of {list(LIFECYCLE_FROM_CHOICES)}, got {lifecycle_from!r}"
        )
    args = dict(locals())
    del args["split"], args["link"]
    if split == "netns":
        return _run_split(args, link)
    return _run_graph(**args)


def _run_split(args: dict[str, Any], link: LinkSpec | None) -> RunResult:
    """The run with --split netns: the namespaces made here, the launcher itself in a child
    process in the control namespace (Fast DDS reads its profile once per process: the child's
    is the control side's, and this process keeps its own for later runs)."""
    scn: Scenario = args["scn"]
    out: Path = args["out_dir"] or default_out_dir(scn, args["mode"])
    args["out_dir"] = out
    progress = args.pop("progress")
    try:
        with two_hosts(out / "netns", link=link) as sides:
            job, answer = out / "netns" / "job.pickle", out / "netns" / "result.pickle"
            job.write_bytes(
                pickle.dumps({**args, "sides": sides, "progress": progress is not None})
            )
            env = {
                **os.environ,
                PROFILE_ENV: str(sides["control"].profile),
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            }
            cmd = [sys.executable, "-m", "dp_hil.graph.launcher", str(job), str(answer)]
            log_path = out / "logs" / "launcher.log"
            log_path.parent.mkdir(parents=True, exist_ok=True)
            # Ctrl-C reaches the child too: it stops the run, then this process goes on
            with StopFlag(), log_path.open("w") as log:
                child = subprocess.Popen(
                    cmd,
                    env=env,
                    stdout=log,
                    stderr=sys.stderr if progress is not None else log,
                    preexec_fn=_in_netns(sides["control"].netns),
                )
                child.wait()
            if not answer.exists():
                raise RunError(
                    f"the control side's launcher exited with code {child.returncode}; its log "
                    f"{log_path}:\n{log_path.read_text(errors='replace')[-2000:]}"
                )
            outcome = pickle.loads(answer.read_bytes())
    except SplitError as exc:
        raise RunError(str(exc)) from exc
    if isinstance(outcome, BaseException):
        raise outcome
    result: RunResult = outcome
    counters = out / "netns" / "link.json"
    if link is not None and counters.exists():  # written by the wire when it stopped
        result.metrics["graph"]["split"]["link"] = json.loads(counters.read_text())
        (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    return result


def _split_child(job: Path, answer: Path) -> int:
    """In the control namespace: run the job, write the RunResult or the error."""
    args = pickle.loads(job.read_bytes())
    args["progress"] = sys.stderr if args["progress"] else None
    try:
        outcome: Any = _run_graph(**args)
    except (RunError, ValueError) as exc:
        outcome = exc
    answer.write_bytes(pickle.dumps(outcome))
    return 0


def _run_graph(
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
    on_node_exit: str = "respawn",
    on_disk_full: str = "stop",
    executor: str | None = None,
    sensor_qos: str = "reliable",
    foxglove_port: int | None = None,
    lifecycle_from: str = "any",
    on_lifecycle_departure: str = "restore",
    secure: Path | None = None,
    sides: dict[str, Side] | None = None,
) -> RunResult:
    """run_graph's run on one host, or (sides) on the control side of the split."""
    out = out_dir or default_out_dir(scn, mode)
    security = secure_graph(secure) if secure is not None else {}  # before anything starts
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    lockstep = mode == "lockstep"
    ns = namespace if namespace.startswith("/") else "/" + namespace
    overrides = dict(param_overrides or {})
    recorder_overrides = overrides.pop("recorder", {})
    if sensor_qos != "reliable":  # ROS's qos_overrides parameters of both ends (dp_hil.ros.node)
        for node, end in (("plant", "publisher"), ("observer", "subscription")):
            overrides[node] = {**sensor_qos_overrides(ns, end), **overrides.get(node, {})}
    params = scn.graph_parameters(mode, overrides)
    run_info = {"scenario": scn.name, "mode": mode, "namespace": ns, "parameters": params}
    need = expected_counts(scn.steps, params)
    names = list(NODE_MODULES)
    node_params: dict[str, dict[str, Any]] = dict(params)
    if record:
        recorded = [absolute(t.name, ns) for t in existing(params)]
        node_params["recorder"] = {
            "output": str(out / "bag"),
            "topics": recorded,
            "flush_period_s": 0.5,
            "run_info": params_yaml(run_info),
            "log_time": "stamp" if lockstep else "receive",  # lockstep: the bag on sim time
            **recorder_overrides,
        }
        names.insert(0, "recorder")  # configured first, so nothing is published before it listens
    viewers = []  # not managed: serving from its start, stopped with the graph
    if foxglove_port is not None:
        node_params["foxglove"] = {"port": foxglove_port}
        viewers.append("foxglove")
    params_file = out / "params.yaml"
    if lifecycle_from != "any":
        for values in node_params.values():
            values[LIFECYCLE_FROM] = lifecycle_from
    params_file.write_text(params_yaml(params_file_data(node_params, ns, sample_clock=lockstep)))
    env = ros_environment(domain_id, rt_priority if not lockstep else 0, executor)
    env.update(security)
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", PROFILE_ENV, *SECURITY_KEYS):
        if key in env:  # the launcher's own node too
            os.environ[key] = env[key]
    domain = int(env.get("ROS_DOMAIN_ID", "0"))
    # the recorder is not in the loop: normal priority, so it never competes with it
    # (a niceness of 10 for it made lockstep slower here: RTF 2.05-2.36 against 2.64-2.82)
    recorder_env = {**env, RT_PRIORITY_ENV: "0"}

    envs = {
        n: recorder_env if n in ("recorder", *viewers) else env
        for n in [*names, *RESPAWNABLE, *viewers]
    }
    if sides is not None:  # this process is in the control namespace already (_run_split)
        for n in envs:
            side = sides[host_of(n)]
            envs[n] = {
                **envs[n],
                PROFILE_ENV: str(side.profile),
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
            }

    def netns_of(name: str) -> str | None:
        return None if sides is None else sides[host_of(name)].netns

    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    procs: dict[str, NodeProcess] = {}
    codes: dict[str, int] = {}
    monitor: RunMonitor | None = None
    supervisor: LifecycleSupervisor | None = None
    spinner = SingleThreadedExecutor(context=context)  # the launcher's own node
    try:
        with StopFlag() as stop:
            # live samples only when no bag keeps them (or one closed early needs them)
            live = not record or on_disk_full == "continue"
            monitor = RunMonitor(scn, params, ns, context, live)
            monitor_since = time.monotonic()  # in discovery from now on
            spinner.add_node(monitor)
            procs = {
                n: start_node(n, ns, params_file, envs[n], log_dir, netns=netns_of(n))
                for n in [*viewers, *names]
            }

            running = False  # brought up: from now on a control-side exit follows on_node_exit
            respawns: dict[str, int] = {}
            pending: list[str] = []  # exited, to respawn
            gone: set[str] = set()  # exited, the run continues without them
            bag_closed: list[str] = []  # why the recorder closed the bag early

            def watch_recorder() -> None:
                assert monitor is not None
                reason = monitor.report("recorder").values.get("bag_closed_early")
                if reason is None or bag_closed:
                    return
                bag_closed.append(reason)
                t = monitor.sim_time()
                monitor.event("error", f"recorder: bag closed early at t = {t:.2f} s: {reason}")
                if on_disk_full == "stop":
                    raise RunError(
                        f"the bag was closed early at t = {t:.2f} s: {reason}. The run is "
                        f"stopped (--on-disk-full stop); the bag {out / 'bag'} is valid up to "
                        "then "
                        "(`dp-hil analyze` reads it)"
                    )
                print(
                    f"[launcher] bag closed early at t = {t:.2f} s ({reason}); the run goes on "
                    "unrecorded (--on-disk-full continue)",
                    file=sys.stderr,
                )

            def spin() -> None:
                spinner.spin_once(timeout_sec=0.02)
                if stop.requested:
                    raise RunError("interrupted")
                if record:
                    watch_recorder()
                assert monitor is not None
                implausible = monitor.plant.values.get("implausible")
                if implausible:
                    monitor.event("error", f"plant: implausible vessel state {implausible}")
                    raise RunError(
                        f"the vessel left any plausible state {implausible}: the plant stopped "
                        "and the run failed (plausible.* bounds; its log "
                        f"{log_dir / 'plant.log'})"
                    )
                for p in list(procs.values()):
                    code = p.popen.poll()
                    if code is None:
                        continue
                    handled = (
                        running
                        and on_node_exit != "abort"
                        and p.name in RESPAWNABLE
                        and code != EXIT_BAD_PARAMETER
                        and respawns.get(p.name, 0) < MAX_RESPAWNS
                    )
                    if not handled:
                        raise RunError(
                            f"node {p.name} exited with code {code} during the run; "
                            f"its log {p.log_path}:\n{p.tail()}"
                        )
                    del procs[p.name]
                    p.log.close()
                    assert monitor is not None
                    monitor.event(
                        "error", f"{p.name} exited with code {code}", node=p.name, code=code
                    )
                    print(f"[launcher] {p.name} exited with code {code}", file=sys.stderr)
                    if on_node_exit == "respawn":
                        pending.append(p.name)
                    else:
                        gone.add(p.name)

            def revive() -> None:
                """Start, configure and activate what exited (on_node_exit respawn); bring
                back what left active without the launcher asking."""
                assert supervisor is not None
                supervisor.supervise(connect_timeout_s)
                while pending:
                    name = pending.pop(0)
                    respawns[name] = respawns.get(name, 0) + 1
                    procs[name] = start_node(
                        name,
                        ns,
                        params_file,
                        envs[name],
                        log_dir,
                        f"{name}.{respawns[name]}",
                        netns_of(name),
                    )
                    until = time.monotonic() + connect_timeout_s
                    try:
                        graph.wait_fresh(name, until)
                        if not graph.transition(name, "configure", until):
                            raise LifecycleError(f"{ns}/{name} refused to configure")
                        graph.transition_until(name, "activate", until)
                    except LifecycleError as exc:
                        raise RunError(f"respawning {name}: {exc}") from exc
                    assert monitor is not None
                    monitor.event(
                        "ok", f"{name} respawned and active", node=name, respawn=respawns[name]
                    )
                    print(f"[launcher] {name} respawned ({respawns[name]})", file=sys.stderr)

            def wait(
                what: str, done: Callable[[], bool], until: float, detail: Callable[[], str]
            ) -> None:
                while not done():
                    if time.monotonic() > until:
                        raise RunError(f"{what}: {detail()}")
                    spin()

            graph = ManagedGraph(monitor, names, spin)

            def lost(name: str) -> None:  # finalized: its process ends; the exit policy acts
                proc = procs.get(name)
                if proc is not None and proc.popen.poll() is None:
                    os.killpg(proc.popen.pid, signal.SIGTERM)

            def lifecycle_event(level: str, message: str, values: dict[str, Any]) -> None:
                assert monitor is not None
                monitor.event(level, message, **values)
                print(f"[launcher] {message}", file=sys.stderr)

            supervisor = LifecycleSupervisor(
                monitor,
                graph,
                lifecycle_event,
                explained=lambda name: (
                    monitor is not None and monitor.report(name).values.get("finished") == "True"
                ),
                lost=lost,
                on_departure=OnDeparture(on_lifecycle_departure),
            )
            deadline = time.monotonic() + connect_timeout_s
            try:
                graph.wait_for_services(deadline)
                graph.refuse_duplicates(domain, DUPLICATE_SETTLE_S, monitor_since)
                graph.configure_all(deadline)
                monitor.publish_setpoint()

                def monitor_matched() -> None:
                    wait(
                        f"launcher not matched after {connect_timeout_s:.0f} s",
                        lambda: not monitor.unmatched(),
                        deadline,
                        lambda: "no publisher matched on " + ", ".join(monitor.unmatched()),
                    )

                graph.activate_all(deadline, before_plant=monitor_matched)
            except LifecycleError as exc:
                failed = next((p for n, p in procs.items() if n in str(exc)), None)
                tail = f"; its log {failed.log_path}:\n{failed.tail()}" if failed else ""
                raise RunError(f"graph did not come up: {exc}{tail}") from exc
            running = True
            run_start = time.monotonic()
            run_end = _wait_for_end(
                monitor, scn, need, spin, revive, progress, lockstep, run_start, stall_timeout_s
            )
            run_wall = run_end - run_start
            # the plant deactivates itself after its last step; then the control side goes to
            # its safe state too, and each node's deactivation publishes its final report
            try:
                until = time.monotonic() + 5.0
                while graph.state("plant", until) != INACTIVE:
                    if time.monotonic() > until:
                        raise RunError("the plant did not deactivate after its last step")
                    spin()
                received = {n: monitor.report(n).received for n in NODE_MODULES if n not in gone}
                for name in (n for n in ("observer", "controller", "allocator") if n not in gone):
                    if not graph.transition(name, "deactivate", until):
                        raise RunError(f"{ns}/{name} refused to deactivate at the end of the run")
                wait(
                    "final reports",
                    lambda: all(monitor.report(n).received > c for n, c in received.items()),
                    time.monotonic() + 2.0,
                    lambda: "a node did not report after its deactivation",
                )
            except LifecycleError as exc:
                raise RunError(f"end of run: {exc}") from exc
            # the recorder first: it drains what the still-running publishers hold, then closes
            recorder = procs.pop("recorder", None)
            if recorder is not None:
                codes.update(stop_nodes([recorder], RECORDER_STOP_TIMEOUT_S))
            codes.update(stop_nodes(list(procs.values())))
            procs = {}
    finally:
        if procs:
            codes.update(stop_nodes(list(procs.values())))
        if monitor is not None:  # gone from the graph now, not when collected
            spinner.shutdown()
            monitor.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.try_shutdown(context=context)
    split_info: dict[str, Any] | None = None
    if sides is not None:  # before the namespaces go: what crossed the link
        split_info = {
            side.name: {
                "netns": side.netns,
                "address": side.address,
                "nodes": [n for n in names if host_of(n) == side.name],
                **side.link_counters(),
            }
            for side in sides.values()
        }
    failed_codes = {name: code for name, code in codes.items() if code != 0}
    if failed_codes:
        raise RunError(f"nodes did not exit cleanly: {failed_codes} (logs in {log_dir})")
    recording: dict[str, Any] = {"bag": str(out / "bag") if record else None}
    samples = monitor.raw
    if record:
        in_bag = metadata_counts(out / "bag")
        if monitor.live:  # the bag holds at least what the launcher saw (like with like)
            least = {t: len(monitor.raw[t]) for t in need}
        else:  # every sample the plant published; in lockstep every answer too
            least = {t: c for t, c in need.items() if lockstep or BY_NAME[t].publisher == "plant"}
        if sensor_qos == "best_effort":  # what a best-effort path lost is lost: said, not an error
            recording["lost_best_effort"] = {
                t: least.pop(t) - in_bag.get(absolute(t, ns), 0) for t in SENSOR_PATH if t in least
            }
        short = {
            t: f"{in_bag.get(absolute(t, ns), 0)}/{c}"
            for t, c in least.items()
            if in_bag.get(absolute(t, ns), 0) < c
        }
        if bag_closed:  # on_disk_full continue: short by design, said so
            recording.update(closed_early=bag_closed[0], short=short)
        elif short:
            raise RunError(f"the bag {out / 'bag'} lacks messages: {short}")
        if not monitor.live:
            samples, arrived = chain_samples(out / "bag", ns, need)
            for event in monitor.events:  # the plant's samples received before the event
                event["sample"] = bisect.bisect_right(arrived, event["wall_time_ns"])
    traj = trajectory_from_samples(samples, scn.plant.config.thruster_names, scn.plant.config.B)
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
        "messages": {topic: len(records) for topic, records in samples.items()},
        "omega_hat_max_abs": monitor.report("controller").number("omega_hat_max_abs"),
        "watchdog_events": monitor.plant.integer("watchdog_events"),
        "node_events": monitor.events,
        "lifecycle_departures": supervisor.departures if supervisor is not None else [],
        "recording": recording,
        "split": split_info,
    }
    traj.save_npz(str(out / "trajectory.npz"))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return RunResult(traj, metrics, codes, metrics["graph"]["messages"], run_wall, out)


def sensor_qos_overrides(namespace: str, end: str) -> dict[str, str]:
    """qos_overrides parameters that make one end of the sensor path best effort, volatile."""
    values = {}
    for topic in SENSOR_PATH:
        base = f"qos_overrides.{absolute(topic, namespace)}.{end}"
        values[f"{base}.reliability"] = "best_effort"
        values[f"{base}.durability"] = "volatile"
    return values


def chain_samples(
    bag: Path, namespace: str, need: dict[str, int]
) -> tuple[dict[str, list[bytes]], list[int]]:
    """The raw CDR records of each chain topic in the bag, in the order recorded, and the
    wall-clock send times [ns, sorted] of the plant's samples (truth/pose; the publish time,
    which stays on the wall clock when the bag logs on sim time)."""
    contents = read_bag(bag)
    by_name = {absolute(t, namespace): t for t in need}
    out: dict[str, list[bytes]] = {t: [] for t in need}
    received = []
    for m in contents.messages:
        topic = by_name.get(m.topic)
        if topic is not None:
            out[topic].append(m.data)
            if topic == TRUTH_POSE:
                received.append(m.publish_time)
    return out, sorted(received)


# after the plant's last sample, how long [s] the launcher waits for the rest of the chain
END_GRACE_S = 1.0


def _wait_for_end(
    monitor: RunMonitor,
    scn: Scenario,
    need: dict[str, int],
    spin: Callable[[], None],
    revive: Callable[[], None],
    progress: TextIO | None,
    lockstep: bool,
    run_start: float,
    stall_timeout_s: float,
) -> float:
    """Spin until the run is complete; returns when (monotonic) the plant's last sample was
    seen. Complete: live, every chain topic holds the whole run (states 0..N, controls
    0..N-1); else the plant reports that its last sample was answered. In both cases at most
    END_GRACE_S after the last sample: in realtime a command that missed its deadline never
    comes, and the run is complete without it."""
    last_count, last_change, last_print = -1, time.monotonic(), 0.0
    plant_done_at: float | None = None

    def complete() -> bool:
        if monitor.live:
            return all(len(monitor.raw[t]) >= count for t, count in need.items())
        return monitor.plant.values.get("last_sample_answered") == "True"

    while not complete():
        spin()
        revive()
        now = time.monotonic()
        if TRUTH_POSE in need and monitor.samples() >= need[TRUTH_POSE]:
            plant_done_at = now if plant_done_at is None else plant_done_at
            if now - plant_done_at > END_GRACE_S:
                return plant_done_at
        count = len(monitor.raw[POSE]) if monitor.live else monitor.samples()
        if count != last_count:
            last_count, last_change = count, now
        elif now - last_change > stall_timeout_s:
            short = (
                {
                    t: f"{len(monitor.raw[t])}/{c}"
                    for t, c in need.items()
                    if len(monitor.raw[t]) < c
                }
                if monitor.live
                else {TRUTH_POSE: f"{monitor.samples()}/{need.get(TRUTH_POSE)}"}
            )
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
    return plant_done_at if plant_done_at is not None else time.monotonic()


if __name__ == "__main__":  # the split run's control side (_run_split)
    # through the module's own name, so that what it pickles is importable by the parent
    from dp_hil.graph import launcher

    raise SystemExit(launcher._split_child(Path(sys.argv[1]), Path(sys.argv[2])))
