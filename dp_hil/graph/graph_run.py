"""One run of the node graph, in phases: prepare (parameters, params file, environments), start
(the launcher's node, the processes), bring up (lifecycle), supervise (until the run is over:
exits, the recorder, the vessel's plausibility, lifecycle departures, progress), shut down
(deactivate, stop the recorder first, then the rest) and collect (exit codes, the bag, the
trajectory, the metrics). What to do about an exit or a full disk is decided by
dp_hil.graph.policies; this class only acts.
"""

from __future__ import annotations

import bisect
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from dp_common.choices import LifecycleFrom
from dp_hil.bag.bagfile import metadata_counts, read_bag
from dp_hil.bag.samples import trajectory_from_samples
from dp_hil.graph.keystore import create, middleware_problem, secure_environment
from dp_hil.graph.lifecycle import INACTIVE, LifecycleError, LifecycleSupervisor, ManagedGraph
from dp_hil.graph.monitor import RunMonitor
from dp_hil.graph.netns import Side
from dp_hil.graph.options import RunOptions
from dp_hil.graph.policies import (
    Exit,
    OnDiskFull,
    SensorInput,
    SensorQos,
    on_bag_closed,
    on_exit,
)
from dp_hil.graph.processes import (
    PROFILE_ENV,
    NodeProcess,
    free_udp_port,
    ros_environment,
    start_node,
    stop_nodes,
)
from dp_hil.provenance import RUN_INFO, collect
from dp_hil.ros.node import LIFECYCLE_FROM
from dp_hil.ros.process import EXECUTOR_ENV, RT_PRIORITY_ENV, StopFlag
from dp_hil.ros.roster import CONTROL_SIDE, LOOP, RESPAWNABLE, host_of
from dp_hil.ros.topics import (
    BY_NAME,
    GNSS_FIX,
    IMU,
    NMEA_SENTENCES,
    POSE,
    SENSOR_PATH,
    TRUTH_POSE,
    absolute,
    existing,
    expected_counts,
)
from dp_hil.scenario.params_file import params_file_data, params_yaml
from dp_hil.scenario.scenario import Scenario
from dp_hil.sim.metrics import compute_metrics
from dp_hil.sim.trajectory import Trajectory
from dp_plant.supervision import CENTISECOND_NS

# discovery time given to an already running graph before ours is checked against it
DUPLICATE_SETTLE_S = 0.25
RECORDER_STOP_TIMEOUT_S = 60.0
# after the plant's last sample, how long [s] the launcher waits for the rest of the chain
END_GRACE_S = 1.0
SECURITY_KEYS = tuple(secure_environment(Path(".")))


class RunError(RuntimeError):
    """The run could not complete; the message says which node or connection failed."""


# optional nodes beside the graph, unmanaged
VIEWERS = ("foxglove", "consequence", "nmea", "sensor_input", "commands_udp")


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


class GraphRun:
    """One run of scn through the graph with `options`; `run()` goes through the phases.
    sides: the two hosts of a split run (this process is in the control namespace already)."""

    def __init__(
        self,
        scn: Scenario,
        options: RunOptions,
        progress: TextIO | None = sys.stderr,
        sides: dict[str, Side] | None = None,
    ) -> None:
        self.scn, self.options, self.progress, self.sides = scn, options, progress, sides
        self.out = options.out_dir or default_out_dir(scn, str(options.mode))
        self.log_dir = self.out / "logs"
        self.ns = options.namespace
        self.procs: dict[str, NodeProcess] = {}
        self.codes: dict[str, int] = {}
        self.tails: dict[str, str] = {}  # the last lines of a node's log that exited badly
        self.respawns: dict[str, int] = {}
        self.pending: list[str] = []  # exited, to respawn
        self.gone: set[str] = set()  # exited, the run continues without them
        self.bag_closed: list[str] = []  # why the recorder closed the bag early
        self.running = False  # brought up: a control-side exit follows the policy from now on
        self.run_wall = 0.0
        self.monitor: RunMonitor | None = None
        self.supervisor: LifecycleSupervisor | None = None
        self.split_info: dict[str, Any] | None = None

    def run(self) -> RunResult:
        self.prepare()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain, signal_handler_options=_NO)
        self.spinner = SingleThreadedExecutor(context=self.context)  # the launcher's own node
        try:
            with StopFlag() as self.stop:
                self.start()
                self.bring_up()
                self.supervise()
                self.shut_down()
        finally:
            self.stop_everything()
        return self.collect()

    # --- prepare ------------------------------------------------------------------------
    def prepare(self) -> None:
        """Security first (before anything is written), then the nodes' parameters, the
        params file and every process's environment."""
        o = self.options
        security = secure_graph(o.secure) if o.secure is not None else {}
        self.log_dir.mkdir(parents=True, exist_ok=True)
        overrides = {n: o.overrides_for(n) for n in o.param_overrides}
        recorder_overrides = overrides.pop("recorder", {})
        # the optional nodes' own parameters (not the scenario's): applied as they are added
        self.viewer_overrides = {n: overrides.pop(n) for n in VIEWERS if n in overrides}
        if o.sensor_input != SensorInput.NATIVE:  # the observer reads the input node's samples
            observer = overrides.get("observer", {})
            overrides["observer"] = {"sensor_source": "sensor_input", **observer}
        if o.commands_udp:  # the allocator a DP computer that speaks no ROS, the plant its peer
            self.command_port = free_udp_port()
            timing = {"command_timing": "latest"} if not o.lockstep else {}
            for node, values in (
                ("allocator", {"command_udp": f"127.0.0.1:{self.command_port}"}),
                ("plant", {"command_source": "commands_udp", **timing}),
            ):
                overrides[node] = {**values, **overrides.get(node, {})}
        if o.sensor_qos != SensorQos.RELIABLE:  # ROS's qos_overrides of both ends
            for node, end in (("plant", "publisher"), ("observer", "subscription")):
                qos = sensor_qos_overrides(self.ns, end)
                overrides[node] = {**qos, **overrides.get(node, {})}
        self.params = self.scn.graph_parameters(str(o.mode), overrides)
        reads_input = self.params["observer"].get("sensor_source") == "sensor_input"
        if reads_input and o.sensor_input == SensorInput.NATIVE:
            raise RunError(
                "the observer reads input/pose (sensor_source sensor_input) but no sensor input "
                "node would publish it: choose the equipment with --sensor-input nmea|navsat"
            )
        self.need = expected_counts(self.scn.steps, self.params)
        self.names = list(LOOP)
        self.viewers: list[str] = []  # not managed: serving from its start, stopped with it
        executor = str(o.executor) if o.executor is not None else None
        self.run_info = {  # what the run was, and where it came from: in the bag and beside it
            "scenario": self.scn.name,
            "mode": str(o.mode),
            "namespace": self.ns,
            "parameters": self.params,
            "provenance": collect(str(o.mode), executor or os.environ.get(EXECUTOR_ENV, "events")),
        }
        (self.out / RUN_INFO).write_text(params_yaml(self.run_info))
        node_params = self._node_params(recorder_overrides)
        self.params_file = self.out / "params.yaml"
        data = params_file_data(node_params, self.ns, sample_clock=o.lockstep)
        self.params_file.write_text(params_yaml(data))
        self._environments(security)

    def _node_params(self, recorder: dict[str, Any]) -> dict[str, dict[str, Any]]:
        o = self.options
        node_params: dict[str, dict[str, Any]] = dict(self.params)
        if o.record:
            node_params["recorder"] = {
                "output": str(self.out / "bag"),
                "topics": [absolute(t.name, self.ns) for t in existing(self.params)],
                "flush_period_s": 0.5,
                "run_info": params_yaml(self.run_info),
                "log_time": "stamp" if o.lockstep else "receive",  # lockstep: sim time
                **recorder,
            }
            self.names.insert(0, "recorder")  # configured first: nothing published unheard
        if o.foxglove_port is not None:
            thrusters = {
                k: v for k, v in self.params["plant"].items() if k.startswith("thrusters.")
            }
            node_params["foxglove"] = {"port": o.foxglove_port, **thrusters}
            self.viewers.append("foxglove")
        if o.consequence_hz is not None:  # the control side's own view of its thrusters
            source = self.params.get("allocator", {})
            if "thrusters.names" not in source:
                source = self.params["plant"]
            thrusters = {k: v for k, v in source.items() if k.startswith("thrusters.")}
            node_params["consequence"] = {"rate_hz": o.consequence_hz, **thrusters}
            self.viewers.append("consequence")
        self._equipment(node_params)
        if o.commands_udp:  # the vessel's side of the command datagram
            plant = self.params["plant"]
            node_params["commands_udp"] = {
                "port": self.command_port, "thrusters.names": plant["thrusters.names"],
                "lockstep": o.lockstep,
            }  # fmt: skip
            self.viewers.append("commands_udp")
        for name in self.viewers:
            node_params[name].update(self.viewer_overrides.get(name, {}))
        if o.lifecycle_from != LifecycleFrom.ANY:
            for values in node_params.values():
                values[LIFECYCLE_FROM] = str(o.lifecycle_from)
        return node_params

    def _equipment(self, node_params: dict[str, dict[str, Any]]) -> None:
        """The NMEA output (the vessel's sensors as its equipment sends them) and, with
        sensor_input, the control side's input node reading them back (the loop through them:
        at every sample, on whole centiseconds, from one epoch)."""
        o, plant = self.options, self.params["plant"]
        through = o.sensor_input != SensorInput.NATIVE
        nmea = o.nmea or (("127.0.0.1", free_udp_port()) if through else None)
        if nmea is None:
            return
        rate = float(plant["rate_hz"])
        ideal = plant.get("sensors.ideal", True) or not plant.get("sensors.rate_hz")
        sensors = rate if ideal else float(plant["sensors.rate_hz"])  # ideal: every sample
        epoch = {"epoch": f"{datetime.now(UTC):%Y-%m-%dT%H:%M:%S}Z"} if o.lockstep else {}
        navsat = o.sensor_input == SensorInput.NAVSAT
        node_params["nmea"] = {
            "host": nmea[0], "port": nmea[1], "rate_hz": rate, "sensors.rate_hz": sensors,
            "navsat": navsat, **epoch,
        }  # fmt: skip
        self.viewers.append("nmea")
        recorded = [NMEA_SENTENCES, *((GNSS_FIX, IMU) if navsat else ())]
        if "recorder" in node_params:  # the sentences as sent (and the drivers') into the bag
            node_params["recorder"]["topics"] += [absolute(t, self.ns) for t in recorded]
        if not through:
            return
        if round(1e9 / rate) % CENTISECOND_NS:
            raise RunError(
                f"--sensor-input {o.sensor_input}: the loop's period must be whole centiseconds "
                f"(NMEA's time resolution: 100, 50, 25, 20 or 10 Hz), got rate_hz {rate:g}"
            )
        node_params["sensor_input"] = {
            "source": str(o.sensor_input), "host": nmea[0], "port": nmea[1], **epoch,
            "rate_hz": rate, "sensors.rate_hz": sensors,
        }  # fmt: skip
        self.viewers.append("sensor_input")

    def _environments(self, security: dict[str, str]) -> None:
        o = self.options
        env = ros_environment(o.domain_id, o.rt_priority if not o.lockstep else 0, o.executor)
        env.update(security)
        for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", PROFILE_ENV, *SECURITY_KEYS):
            if key in env:  # the launcher's own node too
                os.environ[key] = env[key]
        self.domain = int(env.get("ROS_DOMAIN_ID", "0"))
        # the recorder is not in the loop: normal priority, never competing with it
        quiet = {**env, RT_PRIORITY_ENV: "0"}
        self.envs = {
            n: quiet if n in ("recorder", *self.viewers) else env
            for n in [*self.names, *RESPAWNABLE, *self.viewers]
        }
        if self.sides is not None:  # each host's own Fast DDS profile
            for n in self.envs:
                side = self.sides[host_of(n)]
                self.envs[n] = {
                    **self.envs[n],
                    PROFILE_ENV: str(side.profile),
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
                }

    def netns_of(self, name: str) -> str | None:
        return None if self.sides is None else self.sides[host_of(name)].netns

    # --- start and bring up -------------------------------------------------------------
    def start(self) -> None:
        # live samples only when no bag keeps them (or one closed early needs them)
        o = self.options
        live = not o.record or o.on_disk_full == OnDiskFull.CONTINUE
        self.monitor = RunMonitor(self.scn, self.params, self.ns, self.context, live)
        self.monitor_since = time.monotonic()  # in discovery from now on
        self.spinner.add_node(self.monitor)
        self.procs = {
            n: self._start(n) for n in [*self.viewers, *self.names]
        }  # fmt: skip
        self.graph = ManagedGraph(self.monitor, self.names, self.spin)
        self.supervisor = LifecycleSupervisor(
            self.monitor,
            self.graph,
            self._lifecycle_event,
            explained=lambda name: self.mon.report(name).values.get("finished") == "True",
            lost=self._lost,
            on_departure=o.on_lifecycle_departure,
        )

    def _start(self, name: str, log_name: str | None = None) -> NodeProcess:
        return start_node(
            name, self.ns, self.params_file, self.envs[name], self.log_dir, log_name,
            self.netns_of(name),
        )  # fmt: skip

    @property
    def mon(self) -> RunMonitor:
        assert self.monitor is not None
        return self.monitor

    def bring_up(self) -> None:
        deadline = time.monotonic() + self.options.connect_timeout_s
        try:
            self.graph.wait_for_services(deadline)
            self.graph.refuse_duplicates(self.domain, DUPLICATE_SETTLE_S, self.monitor_since)
            self.graph.configure_all(deadline)
            self.mon.publish_setpoint()
            self.graph.activate_all(deadline, before_plant=lambda: self._matched(deadline))
        except LifecycleError as exc:
            failed = next((p for n, p in self.procs.items() if n in str(exc)), None)
            tail = f"; its log {failed.log_path}:\n{failed.tail()}" if failed else ""
            raise RunError(f"graph did not come up: {exc}{tail}") from exc
        self.running = True

    def _matched(self, deadline: float) -> None:
        """The launcher's own readers matched before the plant starts (live runs)."""
        timeout = self.options.connect_timeout_s
        self.wait(
            f"launcher not matched after {timeout:.0f} s",
            lambda: not self.mon.unmatched(),
            deadline,
            lambda: "no publisher matched on " + ", ".join(self.mon.unmatched()),
        )

    def wait(
        self, what: str, done: Callable[[], bool], until: float, detail: Callable[[], str]
    ) -> None:
        while not done():
            if time.monotonic() > until:
                raise RunError(f"{what}: {detail()}")
            self.spin()

    # --- supervise ----------------------------------------------------------------------
    def spin(self) -> None:
        """One turn of the launcher's loop: its node, the recorder, the vessel, the exits."""
        self.spinner.spin_once(timeout_sec=0.02)
        self.mon.take()
        if self.stop.requested:
            raise RunError("interrupted")
        if self.options.record:
            self._watch_recorder()
        implausible = self.mon.plant.implausible
        if implausible:
            self.mon.event("error", f"plant: implausible vessel state {implausible}")
            raise RunError(
                f"the vessel left any plausible state {implausible}: the plant stopped and the "
                f"run failed (plausible.* bounds; its log {self.log_dir / 'plant.log'})"
            )
        for proc in list(self.procs.values()):
            code = proc.popen.poll()
            if code is not None:
                self._exited(proc, code)

    def _exited(self, proc: NodeProcess, code: int) -> None:
        decision = on_exit(
            self.options.on_node_exit, proc.name, code, self.respawns.get(proc.name, 0),
            self.running,
        )  # fmt: skip
        if decision == Exit.ABORT:
            raise RunError(
                f"node {proc.name} exited with code {code} during the run; its log "
                f"{proc.log_path}:\n{proc.tail()}"
            )
        del self.procs[proc.name]
        proc.log.close()
        self.mon.event("error", f"{proc.name} exited with code {code}", node=proc.name, code=code)
        print(f"[launcher] {proc.name} exited with code {code}", file=sys.stderr)
        if decision == Exit.RESPAWN:
            self.pending.append(proc.name)
        else:
            self.gone.add(proc.name)

    def _watch_recorder(self) -> None:
        reason = self.mon.report("recorder").values.get("bag_closed_early")
        if reason is None or self.bag_closed:
            return
        self.bag_closed.append(reason)
        t = self.mon.sim_time()
        self.mon.event("error", f"recorder: bag closed early at t = {t:.2f} s: {reason}")
        if on_bag_closed(self.options.on_disk_full) == Exit.ABORT:
            raise RunError(
                f"the bag was closed early at t = {t:.2f} s: {reason}. The run is stopped "
                f"(--on-disk-full stop); the bag {self.out / 'bag'} is valid up to then "
                "(`dp-hil analyze` reads it)"
            )
        print(
            f"[launcher] bag closed early at t = {t:.2f} s ({reason}); the run goes on "
            "unrecorded (--on-disk-full continue)",
            file=sys.stderr,
        )

    def revive(self) -> None:
        """Bring back what left active without the launcher asking; start, configure and
        activate what exited (on_node_exit respawn)."""
        assert self.supervisor is not None
        timeout = self.options.connect_timeout_s
        self.supervisor.supervise(timeout)
        while self.pending:
            name = self.pending.pop(0)
            self.respawns[name] = self.respawns.get(name, 0) + 1
            started = time.monotonic()
            self.procs[name] = self._start(name, f"{name}.{self.respawns[name]}")
            until = started + timeout
            try:
                self.graph.wait_fresh(name, until)
                if not self.graph.transition(name, "configure", until):
                    raise LifecycleError(f"{self.ns}/{name} refused to configure")
                self.graph.transition_until(name, "activate", until)
            except LifecycleError as exc:
                raise RunError(f"respawning {name}: {exc}") from exc
            took = time.monotonic() - started  # the process's start, discovery, transitions
            self.mon.event(
                "ok",
                f"{name} respawned and active",
                node=name,
                respawn=self.respawns[name],
                took_s=round(took, 3),
            )
            print(
                f"[launcher] {name} respawned ({self.respawns[name]}), active in {took:.2f} s",
                file=sys.stderr,
            )

    def _lifecycle_event(self, level: str, message: str, values: dict[str, Any]) -> None:
        self.mon.event(level, message, **values)
        print(f"[launcher] {message}", file=sys.stderr)

    def _lost(self, name: str) -> None:
        """Finalized: its process ends; the exit policy acts on that."""
        proc = self.procs.get(name)
        if proc is not None and proc.popen.poll() is None:
            os.killpg(proc.popen.pid, signal.SIGTERM)

    def supervise(self) -> None:
        """Spin until the run is complete; the wall time from its start to the plant's last
        sample. Complete: live, every chain topic holds the whole run (states 0..N, controls
        0..N-1); else the plant reports that its last sample was answered. In both cases at
        most END_GRACE_S after the last sample: in realtime a command that missed its deadline
        never comes, and the run is complete without it."""
        start = time.monotonic()
        self._last_count, self._last_change, self._last_print = -1, start, 0.0
        plant_done_at: float | None = None
        while not self._complete():
            self.spin()
            self.revive()
            now = time.monotonic()
            if TRUTH_POSE in self.need and self.mon.samples() >= self.need[TRUTH_POSE]:
                plant_done_at = now if plant_done_at is None else plant_done_at
                if now - plant_done_at > END_GRACE_S:
                    break
            self._check_stall(now)
            self._print_progress(now, start)
        self.run_wall = (plant_done_at if plant_done_at is not None else time.monotonic()) - start

    def _complete(self) -> bool:
        if self.mon.live:
            return all(len(self.mon.raw[t]) >= count for t, count in self.need.items())
        return self.mon.plant.last_sample_answered

    def _count(self) -> int:
        return len(self.mon.raw[POSE]) if self.mon.live else self.mon.samples()

    def _check_stall(self, now: float) -> None:
        count, timeout = self._count(), self.options.stall_timeout_s
        if count != self._last_count:
            self._last_count, self._last_change = count, now
            return
        if now - self._last_change <= timeout:
            return
        need, mon = self.need, self.mon
        short = (
            {t: f"{len(mon.raw[t])}/{c}" for t, c in need.items() if len(mon.raw[t]) < c}
            if mon.live
            else {TRUTH_POSE: f"{mon.samples()}/{need.get(TRUTH_POSE)}"}
        )
        raise RunError(
            f"run stalled for {timeout:.0f} s at sample {count - 1}: {short}; plant says "
            f"{mon.report('plant').values or 'nothing'}"
        )

    def _print_progress(self, now: float, start: float) -> None:
        count = self._count()
        if self.progress is None or now - self._last_print < 1.0 or count <= 0:
            return
        self._last_print = now
        eta = self.mon.latest_pose()
        if eta is None:
            return
        sim_t = (count - 1) * self.scn.dt
        pos = float(np.hypot(*(eta[:2] - self.scn.eta_d[:2])))
        rtf = sim_t / max(now - start, 1e-9)
        print(
            f"[{self.options.mode}] t = {sim_t:6.2f} / {self.scn.duration_s:.1f} s   "
            f"|e| = {pos:7.4f} m   RTF {rtf:5.2f}",
            file=self.progress,
            flush=True,
        )

    # --- shut down ----------------------------------------------------------------------
    def shut_down(self) -> None:
        """The plant deactivated itself after its last step; the control side goes to its safe
        state too (each deactivation publishes its final report); then the recorder stops
        first (it drains what the still-running publishers hold), then the rest."""
        try:
            until = time.monotonic() + 5.0
            while self.graph.state("plant", until) != INACTIVE:
                if time.monotonic() > until:
                    raise RunError("the plant did not deactivate after its last step")
                self.spin()
            loop = [n for n in LOOP if n not in self.gone]
            received = {n: self.mon.report(n).received for n in loop}
            for name in (n for n in CONTROL_SIDE if n not in self.gone):
                if not self.graph.transition(name, "deactivate", until):
                    raise RunError(f"{self.ns}/{name} refused to deactivate at the end of the run")
            self.wait(
                "final reports",
                lambda: all(self._reported_inactive(n, c) for n, c in received.items()),
                time.monotonic() + 2.0,
                lambda: "a node did not report after its deactivation",
            )
        except LifecycleError as exc:
            raise RunError(f"end of run: {exc}") from exc
        procs = dict(self.procs)
        recorder = self.procs.pop("recorder", None)
        if recorder is not None:
            self.codes.update(stop_nodes([recorder], RECORDER_STOP_TIMEOUT_S))
        self.codes.update(stop_nodes(list(self.procs.values())))
        self.procs = {}
        for name, proc in procs.items():  # what a node said before it failed, for the error
            if self.codes.get(name):
                self.tails[name] = proc.tail()

    def _reported_inactive(self, name: str, before: int) -> bool:
        """Is the report a node sent on its deactivation in (`before`: its reports counted when
        the launcher asked for it)? That report says "deactivating" (sent from within the
        transition), a later one "inactive". The plant deactivated itself after its last step,
        maybe before the count: its report says finished too (waiting for one more report
        would wait for its next periodic one, up to a second)."""
        report = self.mon.report(name)
        if report.values.get("lifecycle") not in ("deactivating", "inactive"):
            return False
        return report.received > before or report.values.get("finished") == "True"

    def stop_everything(self) -> None:
        """Whatever happened: no process left, the launcher's node gone from the graph."""
        if self.procs:
            self.codes.update(stop_nodes(list(self.procs.values())))
            self.procs = {}
        if self.monitor is not None:
            self.monitor.take()  # what came after the last turn of the loop
            self.spinner.shutdown()
            self.monitor.destroy_node()
        rclpy.try_shutdown(context=self.context)
        if self.sides is not None:  # before the namespaces go: what crossed the link
            self.split_info = {
                side.name: {
                    "netns": side.netns,
                    "address": side.address,
                    "nodes": [n for n in self.names if host_of(n) == side.name],
                    **side.link_counters(),
                }
                for side in self.sides.values()
            }

    # --- collect ------------------------------------------------------------------------
    def collect(self) -> RunResult:
        failed = {name: code for name, code in self.codes.items() if code != 0}
        if failed:
            said = "".join(
                f"\n{name}'s log ends:\n{self.tails[name]}" for name in failed if name in self.tails
            )
            raise RunError(f"nodes did not exit cleanly: {failed} (logs in {self.log_dir}){said}")
        recording: dict[str, Any] = {"bag": str(self.out / "bag") if self.options.record else None}
        samples = self.mon.raw
        if self.options.record:
            recording.update(self._check_bag())
            if not self.mon.live:
                samples, arrived = chain_samples(self.out / "bag", self.ns, self.need)
                for event in self.mon.events:  # the plant's samples received before it
                    event["sample"] = bisect.bisect_right(arrived, event["wall_time_ns"])
        cfg = self.scn.plant.config
        traj = trajectory_from_samples(
            samples, cfg.thruster_names, cfg.B, lines=cfg.thruster_angles
        )
        metrics = compute_metrics(traj, self.scn.eta_d)
        metrics["graph"] = self.graph_metrics(traj, samples, recording)
        traj.save_npz(str(self.out / "trajectory.npz"))
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        messages = metrics["graph"]["messages"]
        return RunResult(traj, metrics, self.codes, messages, self.run_wall, self.out)

    def _check_bag(self) -> dict[str, Any]:
        """The bag holds at least what the launcher saw (live) or what the plant published
        (and in lockstep every answer); what a best-effort path lost is said, not an error."""
        in_bag = metadata_counts(self.out / "bag")
        need = self.need
        if self.mon.live:
            least = {t: len(self.mon.raw[t]) for t in need}
        else:
            lockstep = self.options.lockstep
            least = {t: c for t, c in need.items() if lockstep or BY_NAME[t].publisher == "plant"}
        out: dict[str, Any] = {}
        if self.options.sensor_qos == SensorQos.BEST_EFFORT:
            out["lost_best_effort"] = {
                t: least.pop(t) - in_bag.get(absolute(t, self.ns), 0)
                for t in SENSOR_PATH
                if t in least
            }
        short = {
            t: f"{in_bag.get(absolute(t, self.ns), 0)}/{c}"
            for t, c in least.items()
            if in_bag.get(absolute(t, self.ns), 0) < c
        }
        if self.bag_closed:  # on_disk_full continue: short by design, said so
            out.update(closed_early=self.bag_closed[0], short=short)
        elif short:
            raise RunError(f"the bag {self.out / 'bag'} lacks messages: {short}")
        return out

    def graph_metrics(
        self, traj: Trajectory, samples: dict[str, list[bytes]], recording: dict[str, Any]
    ) -> dict[str, Any]:
        """metrics["graph"]: how the run went as a graph (timing, events, recording)."""
        plant = self.mon.plant
        sim_time = float(traj.t[-1])
        wall = self.run_wall
        return {
            "mode": str(self.options.mode),
            "wall_time_s": wall,
            "real_time_factor": sim_time / wall if wall > 0 else math.inf,
            "deadline_misses": plant.deadline_misses,
            "late_commands": plant.late_commands,
            "lockstep_timeouts": plant.lockstep_timeouts,
            "samples": plant.samples,
            "late_latencies": plant.late_latencies,
            "too_late_latencies": plant.too_late_latencies,
            **{k: plant.latency_ms.get(k) for k in LATENCY_FIGURES},
            "messages": {topic: len(records) for topic, records in samples.items()},
            "omega_hat_max_abs": _number(self.mon.report("controller").values, "omega_hat_max_abs"),
            "watchdog_events": plant.watchdog_events,
            "node_events": self.mon.events,
            "lifecycle_departures": self.supervisor.departures if self.supervisor else [],
            "recording": recording,
            "split": self.split_info,
        }


LATENCY_FIGURES = ("latency_p50_ms", "latency_p99_ms", "latency_max_ms")
_NO = SignalHandlerOptions.NO


def _number(values: dict[str, str], key: str) -> float | None:
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None
