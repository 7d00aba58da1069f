"""The fault table: faults injected into the real running graph (realtime, 20 Hz, the paper's
vessel and disturbance, station keeping at the setpoint), each measured from what the graph
published: when it was detected (the first ERROR/WARN line a node logs on /rosout about it),
the reaction, when control was back, and what was lost. The table is printed at the end of the
test run (and written to runs/fault_table.md).

Faults: kill -9 of the observer, the controller and the allocator (respawned by the launcher),
SIGSTOP/SIGCONT of the controller for 2 s, a stranger commanding the thrusters, the plant's
injected sensor faults (NaN, absurd, zero quaternion, stale and future stamps), NaN and absurd
setpoints; what is not a topic (issue 22): a stranger's lifecycle requests (a deactivate of the
controller, an invalid configure of the plant), a hit-and-run stranger on thrust/command, run-time
parameters beyond the physics (a gain the rate cannot carry, use_sim_time, an absurd
disturbance, an unknown fault name). A second run (the launcher only reporting lifecycle
departures) pauses the plant 10 s and steps every node's wall clock +10 s and back. kill -9 of
the plant and of the recorder, a full disk and an implausible vessel end a run: their own tests
add their rows.
"""

from __future__ import annotations

import math
import os
import re
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from dp_hil.bag.bagfile import metadata_counts, read_bag
from dp_hil.graph.launcher import RunError, RunResult, run_graph
from dp_hil.ros.conversions import (
    eta_from_pose,
    joint_state_msg,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
)
from dp_hil.ros.qos import CHAIN_QOS, LIVELINESS_LEASE_S, SETPOINT_QOS
from dp_hil.scenario.scenario import (
    load_scenario,
    merged,
    read_scenario_data,
    scenario_from_dict,
)
from test import fault_table
from test.disk import fill
from test.paths import SCENARIOS
from test.ros_helpers import private_context

pytestmark = pytest.mark.graph
PAPER = SCENARIOS / "paper.yaml"
NS = "/faults"
RATE_HZ = 20.0
PERIOD = 1.0 / RATE_HZ
# Station keeping at the paper's setpoint under its disturbance d = [1, 1, 0.1] N: with zero
# thrust the vessel drifts at about |d| / m = 0.05 m/s^2, so a 5 s outage moves it ~0.6 m.
BOUND_M = 2.0
SETTLED = 10  # samples in a row with the allocator's command: control is back
# a kill -9's control back after its respawn was active: 0.2-1.2 s here, 1.84 s once in a fresh
# clone's make test (respawn 3.22 s); the bound leaves room for that load
AFTER_RESPAWN_S = 2.5


@dataclass
class Fault:
    name: str
    start: float  # [s] after the plant's first sample
    inject: Callable[[Lab], None]
    clear: Callable[[Lab], None] | None
    duration: float  # [s] from start to clear (0: instantaneous)
    detect: tuple[str, ...]  # a log line of a node that says it (any of these substrings)
    reaction: str
    interrupts: bool = True  # the loop stops (no commands) while it lasts
    respawned: str | None = None  # the node the launcher starts again (a kill -9)
    at: float = 0.0  # wall time of the injection (monotonic)
    cleared_at: float = 0.0


@dataclass
class Lab:
    """What the test process sees of the running graph."""

    node: Node
    ns: str
    stamps: list[tuple[int, float]] = field(default_factory=list)  # truth/pose (stamp, t)
    commands: dict[int, list[np.ndarray]] = field(default_factory=dict)  # stamp -> efforts
    applied: dict[int, np.ndarray] = field(default_factory=dict)  # thrust/applied stamp -> tau
    B: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    logs: list[tuple[float, str, str]] = field(default_factory=list)  # (t, node, message)
    poses: list[np.ndarray] = field(default_factory=list)
    outputs_finite: bool = True
    evil: Any = None
    answers: list[tuple[str, Any]] = field(default_factory=list)  # (what, future) of requests
    clients: dict[tuple[str, str], Any] = field(default_factory=dict)  # (kind, node) -> client
    timers: list[Any] = field(default_factory=list)
    cleanup: list[Callable[[], Any]] = field(default_factory=list)

    def t0(self) -> float | None:
        return self.stamps[0][1] if self.stamps else None

    def client(self, kind: str, path: str) -> Any:
        """A lifecycle or parameter client of the node at path, made once: made long before
        its first request, it is matched both ways (rmw drops the answer to a client whose
        reader the service has not matched yet)."""
        key = (kind, path)
        if key not in self.clients:
            if kind == "lifecycle":
                self.clients[key] = self.node.create_client(ChangeState, f"{path}/change_state")
            else:
                self.clients[key] = AsyncParameterClient(self.node, path)
        return self.clients[key]

    def prepare(self, ns: str) -> None:
        for node in ("plant", "observer", "controller", "allocator"):
            self.client("lifecycle", f"{ns}/{node}")
            self.client("parameters", f"{ns}/{node}")


def _pids(module: str, ns: str = NS) -> list[int]:
    """The processes running `python -m module` in namespace ns."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if module.encode() in cmd and f"__ns:={ns}".encode() in cmd:
            out.append(int(pid))
    return out


def _signal(module: str, sig: int) -> Callable[[Lab], None]:
    def send(lab: Lab) -> None:
        for pid in _pids(module):
            os.kill(pid, sig)

    return send


def _sensor_fault(kind: str) -> Callable[[Lab], None]:
    def set_fault(lab: Lab) -> None:
        client = lab.client("parameters", f"{lab.ns}/plant")
        client.wait_for_services(5.0)
        client.set_parameters([Parameter("inject_sensor_fault", value=kind)])

    return set_fault


def _stranger_on(lab: Lab) -> None:
    pub = lab.node.create_publisher(JointState, f"{NS}/thrust/command", CHAIN_QOS)
    lab.evil = pub
    names = ["stern_port", "stern_starboard", "bow"]

    def blast() -> None:
        if lab.evil is pub:
            for stamp, _ in lab.stamps[-1:]:
                pub.publish(joint_state_msg(names, [9.0, 9.0, 9.0], stamp))

    lab.node.create_timer(PERIOD / 2, blast)


def _stranger_off(lab: Lab) -> None:
    pub, lab.evil = lab.evil, None
    lab.node.destroy_publisher(pub)


def _hit_and_run_on(lab: Lab) -> None:
    """A stranger that creates a thrust/command publisher, sends one command and destroys it,
    again and again (issue 22, case 7)."""
    names = ["stern_port", "stern_starboard", "bow"]
    lab.evil = "hit-and-run"
    held: list[Any] = []

    def strike() -> None:
        if lab.evil != "hit-and-run":
            return
        pub = lab.node.create_publisher(JointState, f"{NS}/thrust/command", CHAIN_QOS)
        for stamp, _ in lab.stamps[-1:]:
            pub.publish(joint_state_msg(names, [9.0, 9.0, 9.0], stamp))
        held.append(pub)
        while len(held) > 1:  # the previous one goes: at most one is there at a time
            lab.node.destroy_publisher(held.pop(0))

    lab.timers.append(lab.node.create_timer(PERIOD, strike))
    lab.cleanup.append(lambda: [lab.node.destroy_publisher(p) for p in held])


def _hit_and_run_off(lab: Lab) -> None:
    lab.evil = None
    for undo in lab.cleanup:
        undo()
    lab.cleanup.clear()


def _lifecycle(node: str, transition: int) -> Callable[[Lab], None]:
    """A ChangeState request from the probe (a stranger to the graph), as `ros2 lifecycle set`
    or `ros2 service call` sends it; the answer is not waited for."""

    def request(lab: Lab) -> None:
        client = lab.client("lifecycle", f"{lab.ns}/{node}")
        client.wait_for_service(timeout_sec=5.0)
        msg = ChangeState.Request()
        msg.transition.id = transition
        lab.answers.append((f"{node} transition {transition}", client.call_async(msg)))

    return request


def _parameter(node: str, **values: Any) -> Callable[[Lab], None]:
    """`ros2 param set` on a running node, the answer kept in lab.answers."""

    def set_it(lab: Lab) -> None:
        client = lab.client("parameters", f"{lab.ns}/{node}")
        client.wait_for_services(5.0)
        params = [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
        lab.answers.append((f"{node} {values}", client.set_parameters(params)))

    return set_it


def _clock_step(offset_s: float) -> Callable[[Lab], None]:
    """Every loop node's wall clock stepped at once (clock_offset_s), as an NTP step of the
    machine would: the machine's own clock is not touched."""

    def step(lab: Lab) -> None:
        params = [Parameter("clock_offset_s", value=offset_s)]
        for node in ("plant", "observer", "controller", "allocator"):
            client = lab.client("parameters", f"{lab.ns}/{node}")
            lab.answers.append((f"{node} clock_offset_s {offset_s}", client.set_parameters(params)))

    return step


def _bad_setpoints(lab: Lab) -> None:
    pub = lab.node.create_publisher(PoseStamped, f"{NS}/setpoint", SETPOINT_QOS)
    for value in ([math.nan, 10.0, 0.0], [1e6, 10.0, 0.0], [10.0, math.inf, 0.0]):
        pub.publish(pose_msg(value, 0))
        time.sleep(0.1)
    lab.node.destroy_publisher(pub)


def _kill(node: str, module: str, start: float) -> Fault:
    """kill -9 of a control-side node, which the launcher respawns."""
    return Fault(
        f"kill -9 {node}", start, _signal(module, signal.SIGKILL), None, 0.0,
        ("watchdog: no valid",), "zero thrust (watchdog); launcher respawns it", respawned=node,
    )  # fmt: skip


FAULTS = (
    _kill("observer", "dp_observer.observer_node", 4.0),
    _kill("controller", "dp_control.controller_node", 14.0),
    _kill("allocator", "dp_allocation.allocator_node", 24.0),
    Fault("SIGSTOP controller 2 s", 34.0, _signal("dp_control.controller_node", signal.SIGSTOP),
          _signal("dp_control.controller_node", signal.SIGCONT), 2.0, ("watchdog: no valid",),
          "zero thrust (watchdog); stale inputs rejected after SIGCONT"),
    Fault("stranger on thrust/command 3 s", 40.0, _stranger_on, _stranger_off, 3.0,
          ("stranger on",), "its and all commands ignored: zero thrust (watchdog)"),
    Fault("sensors/pose NaN 2 s", 46.0, _sensor_fault("nan"), _sensor_fault("none"), 2.0,
          ("non-finite",), "samples rejected, taken as no fix: estimate held", False),
    Fault("sensors/pose absurd (1e12 m) 1 s", 50.0, _sensor_fault("absurd"),
          _sensor_fault("none"), 1.0, ("absurd position",),
          "samples rejected, taken as no fix: estimate held", False),
    Fault("sensors/pose zero quaternion 1 s", 53.0, _sensor_fault("zero_quaternion"),
          _sensor_fault("none"), 1.0, ("not a rotation",),
          "samples rejected, taken as no fix: estimate held", False),
    Fault("sensors/pose stamped 1e6 s ahead 1 s", 56.0, _sensor_fault("future_stamp"),
          _sensor_fault("none"), 1.0, ("in the future",),
          "samples rejected: no estimate, zero thrust (watchdog)"),
    Fault("sensors/pose stamped 10 s old 1 s", 59.0, _sensor_fault("stale_stamp"),
          _sensor_fault("none"), 1.0, ("stale",),
          "samples rejected: no estimate, zero thrust (watchdog)"),
    Fault("NaN / 1e6 m / inf setpoints", 62.0, _bad_setpoints, None, 0.0,
          ("rejected input", "setpoint ignored"), "refused, the old setpoint kept", False),
    Fault("a stranger's lifecycle deactivate of the controller", 65.0,
          _lifecycle("controller", Transition.TRANSITION_DEACTIVATE), None, 0.0,
          ("without the manager asking",),
          "the launcher brings it back (ERROR naming the requester /fault_probe)"),
    Fault("a stranger's invalid configure of the active plant", 69.0,
          _lifecycle("plant", Transition.TRANSITION_CONFIGURE), None, 0.0,
          ("refused lifecycle transition",), "refused (success: false); the plant goes on",
          False),
    Fault("hit-and-run stranger on thrust/command 4 s (a new publisher per command)", 71.0,
          _hit_and_run_on, _hit_and_run_off, 4.0, ("stranger on",),
          "never applied; the one-source rule holds zero thrust while it comes and goes: a "
          "denial only DDS-Security stops (--secure)"),
    Fault("gains.K1 = 1e4 at run time", 80.0,
          _parameter("controller", gains__K1=[1e4, 1e4, 1e4]), None, 0.0,
          ("refused parameter change gains.K1",),
          "refused: the sampled loop at 20 Hz would be unstable", False),
    Fault("use_sim_time = true on the active controller", 81.0,
          _parameter("controller", use_sim_time=True), None, 0.0,
          ("use_sim_time cannot change while the node is active",), "refused", False),
    Fault("disturbance.d = 1e300 on the plant", 82.0,
          _parameter("plant", disturbance__d=[1e300, 1.0, 0.1]), None, 0.0,
          ("not a sea",), "refused: beyond 1 g of the hull", False),
    Fault("inject_sensor_fault = bogus", 83.0, _parameter("plant", inject_sensor_fault="bogus"),
          None, 0.0, ("must be one of",), "refused: not a fault the plant knows", False),
)  # fmt: skip
DURATION_S = 86.0
# the second run: the plant paused 10 s by hand (the launcher only reports it), then every
# node's wall clock stepped +10 s and back (-10 s)
TIME_NS = "/faults_time"
TIME_FAULTS = (
    Fault("plant deactivated 10 s by hand, then activated", 4.0,
          _lifecycle("plant", Transition.TRANSITION_DEACTIVATE),
          _lifecycle("plant", Transition.TRANSITION_ACTIVATE), 10.0,
          ("without the manager asking",),
          "zero thrust over the pause; stamps continue on the wall clock at once; the control "
          "side restarts its estimators over the gap"),
    Fault("wall clock +10 s on every node", 22.0, _clock_step(10.0), None, 0.0,
          ("wall clock steps by +10",), "stamps re-anchored by the plant; inputs judged "
          "against the steady clock meanwhile", False),
    Fault("wall clock -10 s on every node (back)", 30.0, _clock_step(0.0), None, 0.0,
          ("wall clock steps by -10",), "stamps re-anchored; the control side starts a new "
          "timeline", False),
)  # fmt: skip
TIME_DURATION_S = 38.0


def _run_with_faults(
    faults: tuple[Fault, ...],
    duration_s: float,
    ns: str,
    out: Path,
    domain_id: int,
    probe: str = "fault_probe",
    **run: Any,
) -> Iterator[tuple[dict[str, Any], Lab]]:
    """One realtime run of the paper's station keeping with every fault injected at its time;
    yields (the run's result or error, the test process's view of it). Each fault's clear
    comes `duration` after its injection."""
    data = merged(read_scenario_data(PAPER), {"initial": {"x": 10.0, "y": 10.0, "psi_deg": 0.0}})
    scn = scenario_from_dict(data, "paper_station_keeping").with_timing(duration_s, RATE_HZ)
    box: dict[str, Any] = {}
    done = threading.Event()

    with private_context(domain_id) as ctx:
        node = Node(probe, context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        lab = Lab(node, ns)

        def on_truth(msg: PoseStamped) -> None:
            lab.stamps.append((stamp_ns(msg), time.monotonic()))
            lab.poses.append(eta_from_pose(msg))

        def on_command(msg: JointState) -> None:
            lab.commands.setdefault(stamp_ns(msg), []).append(np.asarray(msg.effort))
            lab.outputs_finite &= all(math.isfinite(v) for v in msg.effort)

        def on_applied(msg: WrenchStamped) -> None:
            lab.applied[stamp_ns(msg)] = tau_from_wrench(msg)

        def on_output(msg: Any) -> None:
            lab.outputs_finite &= all(math.isfinite(v) for v in _numbers(msg))

        def on_log(msg: Log) -> None:
            if msg.name.startswith(ns.strip("/") + ".") and msg.level >= Log.WARN:
                lab.logs.append((time.monotonic(), msg.name, msg.msg))

        node.create_subscription(PoseStamped, f"{ns}/truth/pose", on_truth, CHAIN_QOS)
        node.create_subscription(JointState, f"{ns}/thrust/command", on_command, CHAIN_QOS)
        node.create_subscription(WrenchStamped, f"{ns}/thrust/applied", on_applied, CHAIN_QOS)
        lab.B = np.asarray(scn.plant.config.B)
        for topic, kind in (("state/pose", PoseStamped), ("control/wrench", WrenchStamped)):
            node.create_subscription(kind, f"{ns}/{topic}", on_output, CHAIN_QOS)
        rosout = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Log, "/rosout", on_log, rosout)

        def inject() -> None:
            """Spin the probe and inject each fault at its time (the launcher, which must
            own the main thread for its signal handlers, runs the graph meanwhile)."""
            pending = list(faults)
            clearing: list[Fault] = []
            while not done.is_set():
                executor.spin_once(timeout_sec=0.01)
                t0 = lab.t0()
                if t0 is None:
                    continue
                if not lab.clients:
                    lab.prepare(ns)
                now = time.monotonic() - t0
                for fault in [f for f in pending if now >= f.start]:
                    pending.remove(fault)
                    fault.at = time.monotonic()
                    fault.inject(lab)
                    if fault.clear is not None:
                        clearing.append(fault)
                for fault in [f for f in clearing if time.monotonic() >= f.at + f.duration]:
                    clearing.remove(fault)
                    assert fault.clear is not None
                    fault.clear(lab)
                    fault.cleared_at = time.monotonic()

        thread = threading.Thread(target=inject, daemon=True)
        thread.start()
        try:
            box["result"] = run_graph(scn, "realtime", out, domain_id, ns, progress=None, **run)
        except RunError as exc:
            box["error"] = exc
        finally:
            done.set()
            thread.join(10.0)
        for fault in faults:
            fault.cleared_at = fault.cleared_at or fault.at
        yield box, lab
        executor.shutdown()
        node.destroy_node()


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory, domain_id: int) -> Iterator[Any]:
    """One realtime run with every fault of FAULTS injected at its time."""
    out = tmp_path_factory.mktemp("faults")
    yield from _run_with_faults(FAULTS, DURATION_S, NS, out, domain_id)


@pytest.fixture(scope="module")
def time_campaign(tmp_path_factory: pytest.TempPathFactory, domain_id: int) -> Iterator[Any]:
    """The run of TIME_FAULTS: the launcher reports lifecycle departures but leaves the plant
    where it was sent (an operator's pause)."""
    out = tmp_path_factory.mktemp("faults_time")
    yield from _run_with_faults(
        TIME_FAULTS,
        TIME_DURATION_S,
        TIME_NS,
        out,
        domain_id,
        probe="time_probe",
        on_lifecycle_departure="report",
    )


def _numbers(msg: Any) -> Iterator[float]:
    if isinstance(msg, PoseStamped):
        p, q = msg.pose.position, msg.pose.orientation
        yield from (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    else:
        f, t = msg.wrench.force, msg.wrench.torque
        yield from (f.x, f.y, f.z, t.x, t.y, t.z)


def _applied_a_command(lab: Lab, stamp: int) -> bool:
    tau = lab.applied[stamp]
    return any(
        np.allclose(lab.B @ u, tau, rtol=0, atol=1e-9)
        for u in lab.commands.get(stamp, [])
        if not np.allclose(u, 9.0)  # the stranger's
    )


def _row(fault: Fault, lab: Lab, until: float) -> tuple[str, float | None, float | None, int]:
    """(table row, detection [s], control back after [s], samples lost) of one fault; until:
    when the next fault came (monotonic)."""
    says = [t - fault.at for t, _, m in lab.logs if any(d in m for d in fault.detect) and t < until]
    detected = next((dt for dt in says if dt >= 0.0), None)
    # samples stamped after the injection: lost are those over which the plant applied no
    # command of the allocator (it held one, applied zero, or ignored a stranger's)
    after = [(s, t) for s, t in lab.stamps if t >= fault.at and s in lab.applied]
    lost = [(s, t) for s, t in after if not _applied_a_command(lab, s)]
    window = [s for s, t in lost if t < until]
    back = None
    if window:
        # control is back at the first sample after the outage from which SETTLED samples in
        # a row had the allocator's command (a single later miss is not the fault's)
        lost_set = set(window)
        first_lost = min(t for s, t in lost if s in lost_set)
        for i, (_, t) in enumerate(after):
            run = after[i : i + SETTLED]
            if t > first_lost and len(run) == SETTLED and not lost_set & {r for r, _ in run}:
                back = t - fault.cleared_at
                break
    else:  # no sample went without the allocator's command: control never left
        back = 0.0
    back = None if back is None else max(0.0, back)
    fmt = lambda x: "-" if x is None else f"{x:.2f} s"  # noqa: E731
    # how far the vessel got from its station while the fault lasted and until the next one
    # (unfaulted, the paper's station keeping holds it within ~0.03 m)
    off = [
        float(np.hypot(eta[0] - 10.0, eta[1] - 10.0))
        for (_, t), eta in zip(lab.stamps, lab.poses, strict=True)
        if fault.at <= t < until
    ]
    row = (
        f"| {fault.name} | {fmt(detected)} | {fault.reaction} | {fmt(back)} | "
        f"{len(window)} samples without a command | {max(off, default=0.0):.3f} m |"
    )
    return row, detected, back, len(window)


def _rows(
    faults: tuple[Fault, ...], lab: Lab, respawns: dict[str, float] | None = None
) -> list[str]:
    """Each fault's table row, asserting it was detected within 3 s and control was back
    within 10 s (and, for a fault that does not interrupt the loop, that it lost <= 2).
    respawns: how long the launcher took to have each killed node active again (its process
    start, discovery and transitions, which a machine's load can stretch); a kill -9's control
    is back within AFTER_RESPAWN_S of that, or of its dead predecessor's lost liveliness (the
    one-source rule does not wait for the predecessor's 4 s lease in discovery)."""
    rows = []
    for fault, following in zip(faults, [*faults[1:], None], strict=True):
        until = following.at if following is not None else math.inf
        row, detected, back, lost = _row(fault, lab, until)
        rows.append(row)
        assert detected is not None and detected < 3.0, (fault.name, lab.logs[-20:])
        if respawns is not None and fault.respawned is not None:
            took = respawns[fault.respawned]
            due = max(took, 2 * LIVELINESS_LEASE_S) + AFTER_RESPAWN_S
            assert back is not None and back < due, (fault.name, row, f"respawn {took:.2f} s")
        else:
            assert back is not None and back < 10.0, (fault.name, row)
        if not fault.interrupts:
            assert lost <= 2, row  # the loop went on (dead reckoning, or nothing to do)
    return rows


def _answers(lab: Lab) -> list[Any]:
    """The results of the requests made to the graph, in order (ChangeState: success;
    set_parameters: the result of the one parameter set)."""
    out = []
    for what, future in lab.answers:
        assert future.done(), f"never answered: {what}"
        result = future.result()
        out.append(result.success if hasattr(result, "success") else result.results[0])
    return out


def test_every_fault_is_detected_reacted_to_and_recovered_from(campaign: Any) -> None:
    box, lab = campaign
    assert "error" not in box, box.get("error")
    result: RunResult = box["result"]
    events = result.metrics["graph"]["node_events"]
    respawned = {e["node"] for e in events if "respawned" in e["message"]}
    assert respawned == {"observer", "controller", "allocator"}, events
    (departure,) = result.metrics["graph"]["lifecycle_departures"]
    assert departure["node"] == "controller" and departure["state"] == "inactive"
    assert departure["requested_by"] == ["/fault_probe"] and departure["back_after_s"] < 1.0
    deactivated, configured, *refused = _answers(lab)
    assert deactivated is True and configured is False  # done (then undone); refused
    assert [r.successful for r in refused] == [False] * 4, [r.reason for r in refused]
    took = {e["node"]: e["took_s"] for e in events if "respawned" in e["message"]}
    fault_table.SECTIONS["faults"][:] = _rows(FAULTS, lab, took)
    fault_table.write()


def test_a_pause_of_any_length_and_clock_steps_either_way_do_not_wedge_the_loop(
    time_campaign: Any,
) -> None:
    """Issue 22, case 8: the plant deactivated 10 s by hand, then activated: the loop is back
    within a few periods (the stamps continue on the wall clock); every node's wall clock
    stepped +10 s, then -10 s: the loop goes on (at most 2 samples lost)."""
    box, lab = time_campaign
    assert "error" not in box, box.get("error")
    result: RunResult = box["result"]
    assert result.exit_codes == dict.fromkeys(result.exit_codes, 0)
    assert all(_answers(lab)), "a pause or a clock step was refused"
    rows = _rows(TIME_FAULTS, lab)
    pause = TIME_FAULTS[0]
    _, _, back, _ = _row(pause, lab, TIME_FAULTS[1].at)
    assert back is not None and back < 5 * PERIOD, rows[0]  # a few periods after activation
    departures = result.metrics["graph"]["lifecycle_departures"]
    assert {d["state"] for d in departures if d["node"] == "plant"} == {"inactive", "active"}
    assert lab.outputs_finite
    fault_table.SECTIONS["time"][:] = rows
    fault_table.write()


def test_no_node_died_nan_never_left_a_node_and_the_vessel_stayed_within_the_bound(
    campaign: Any,
) -> None:
    box, lab = campaign
    assert "error" not in box, box.get("error")
    result: RunResult = box["result"]
    assert result.exit_codes == dict.fromkeys(result.exit_codes, 0)
    assert lab.outputs_finite  # no NaN on state/pose, control/wrench, thrust/command
    eta = np.asarray(lab.poses)
    error = np.hypot(eta[:, 0] - 10.0, eta[:, 1] - 10.0)
    assert error.max() < BOUND_M, error.max()
    assert error[-20:].max() < 0.2  # back on station at the end
    fault_table.NOTES.append(
        f"Vessel: at most {error.max():.3f} m from its setpoint (bound {BOUND_M:g} m), "
        f"{error[-1]:.4f} m at the end; every output finite; every node exited 0."
    )
    fault_table.write()
    truth = result.trajectory
    assert np.all(np.isfinite(truth.eta)) and np.all(np.isfinite(truth.u_applied))


@pytest.mark.parametrize("victim", ["plant", "recorder"])
def test_kill_9_of_the_plant_or_the_recorder_ends_the_run_and_leaves_a_valid_bag(
    tmp_path: Path, domain_id: int, victim: str
) -> None:
    """Not respawned (the vessel's state, the bag's file): the launcher stops the run at once
    with an error naming the node, stops every other process; the bag holds the run up to then
    (plant: closed by the recorder; recorder: readable as it is, `bag repair` completes it)."""
    from dp_hil.bag.bagfile import repair

    scn = scenario_from_dict(read_scenario_data(PAPER), "paper").with_timing(20.0, RATE_HZ)
    ns = f"/kill_{victim}"
    module = {"plant": "dp_plant.plant_node", "recorder": "dp_hil.bag.recorder_node"}[victim]
    killed: list[float] = []

    def kill_after_3_s() -> None:
        deadline = time.monotonic() + 60.0
        mcap = tmp_path / "bag" / "bag_0.mcap"
        while time.monotonic() < deadline:
            if mcap.exists() and mcap.stat().st_size > 30_000:  # ~3 s of the run
                for pid in _pids(module, ns):
                    os.kill(pid, signal.SIGKILL)
                killed.append(time.monotonic())
                return
            time.sleep(0.05)

    thread = threading.Thread(target=kill_after_3_s, daemon=True)
    thread.start()
    start = time.monotonic()
    with pytest.raises(RunError, match=rf"node {victim} exited with code -9") as err:
        run_graph(scn, "realtime", tmp_path, domain_id, ns, progress=None)
    ended = time.monotonic()
    thread.join(5.0)
    assert killed and ended - killed[0] < 15.0, (ended - start, err.value)
    path = next((tmp_path / "bag").glob("*.mcap"))
    bag = read_bag(path)
    poses = len(bag.by_topic(f"{ns}/truth/pose"))
    assert 20 <= poses < scn.steps
    if victim == "recorder":
        assert not bag.complete
        kept, _ = repair(tmp_path / "bag")
        assert kept == len(bag.messages) and read_bag(path).complete
    else:
        assert bag.complete  # the recorder closed it when the run was stopped
    state = "complete" if bag.complete else "readable, repaired"
    fault_table.SECTIONS["ends"].append(
        f"| kill -9 {victim} | {ended - killed[0]:.2f} s to the run's end | the run stops: "
        f"every process stopped, an error naming it | - (not respawned) | bag {state} up to "
        f"the kill: {poses} samples | - |"
    )
    fault_table.write()


def test_a_vessel_that_leaves_every_plausible_state_fails_the_run_naming_why(
    tmp_path: Path, domain_id: int
) -> None:
    """Issue 22, case 6 / deliverable 4: the plant stops (zero thrust) and the run fails with
    the reason, every process stopped; here the bound is 1 m and the setpoint 7 m away."""
    data = merged(read_scenario_data(PAPER), {"plausible": {"max_distance_m": 1.0}})
    scn = scenario_from_dict(data, "paper").with_timing(10.0, RATE_HZ)
    ns = "/implausible"
    started = time.monotonic()
    with pytest.raises(RunError, match=r"left any plausible state at t = .* from its start") as err:
        run_graph(scn, "lockstep", tmp_path, domain_id, ns, progress=None)
    assert not _pids("dp_plant.plant_node", ns)  # every process stopped
    log = (tmp_path / "logs" / "plant.log").read_text()
    assert "[FATAL]" in log and "the run fails" in log
    bag = read_bag(next((tmp_path / "bag").glob("*.mcap")))
    assert bag.complete
    reason = str(err.value).split(":")[1].strip().split(";")[0]
    fault_table.SECTIONS["ends"].append(
        f"| the vessel beyond plausible.max_distance_m (1 m; lockstep) | "
        f"{time.monotonic() - started:.2f} s to the run's end | the plant stops (zero thrust, "
        f"FATAL), the run fails: `{reason}` | - | bag complete up to then | - |"
    )
    fault_table.write()


@pytest.mark.parametrize("policy", ["stop", "continue"])
def test_a_full_disk_under_the_recorder_stops_or_continues_the_run_by_policy(
    small_disk: Path, domain_id: int, policy: str
) -> None:
    """Realtime paper run with its artefacts on a 4 MiB disk that another writer fills 2 s
    in: the recorder closes a valid bag with the run up to then; `stop` ends the run with an
    error naming the bag, `continue` finishes it unrecorded, metrics from the live samples."""
    scn = load_scenario(PAPER).with_timing(duration_s=8.0, rate_hz=20.0)
    out = small_disk / "run"
    full_at: list[float] = []  # wall time the disk was full
    filled: list[int] = []

    def filler() -> None:
        mcap = out / "bag" / "bag_0.mcap"
        deadline = time.monotonic() + 60.0
        while not (mcap.exists() and mcap.stat().st_size > 20_000):
            if time.monotonic() > deadline:
                return
            time.sleep(0.05)
        filled.append(fill(small_disk))
        full_at.append(time.time())

    thread = threading.Thread(target=filler, daemon=True)
    thread.start()
    overrides = {"recorder": {"reserve_mb": 0.5, "min_free_mb": 0.0}}
    kwargs = dict(progress=None, param_overrides=overrides, on_disk_full=policy)
    ns = f"/full_{policy}"
    if policy == "stop":
        with pytest.raises(RunError, match=r"the bag was closed early at t = .* stopped"):
            run_graph(scn, "realtime", out, domain_id, ns, **kwargs)  # type: ignore[arg-type]
        reaction = "bag closed early (valid, indexed); the run stops with an error naming it"
    else:
        reaction = "bag closed early (valid, indexed); the run goes on unrecorded"
        result = run_graph(scn, "realtime", out, domain_id, ns, **kwargs)  # type: ignore[arg-type]
        recording = result.metrics["graph"]["recording"]
        assert "No space left on device" in recording["closed_early"]
        assert recording["short"]  # the bag lacks the rest, said so
        assert result.trajectory.t[-1] == pytest.approx(scn.duration_s - scn.dt, abs=0.2)
    thread.join(10.0)
    assert filled and filled[0] > 0
    bag = read_bag(next((out / "bag").glob("*.mcap")))
    assert bag.complete  # closed with its summary, not just a readable prefix
    counts = metadata_counts(out / "bag")
    poses = counts[f"{ns}/truth/pose"]
    truth = bag.by_topic(f"{ns}/truth/pose")
    stamps = sorted(stamp_ns(deserialize_message(m.data, PoseStamped)) for m in truth)
    assert set(np.diff(stamps)) == {round(scn.dt * 1e9)}  # none missing before the fill
    assert 20 <= poses < scn.steps  # the run up to the fill, not all of it
    with AnyReader([out / "bag"]) as reader:
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    log = (out / "logs" / "recorder.log").read_text()
    said = re.search(r"\[ERROR\] \[(\d+\.\d+)\] \[[\w.]+\]: bag closed early", log)
    assert said is not None, log[-2000:]
    detected = float(said.group(1)) - full_at[0]
    fault_table.SECTIONS["ends"].append(
        f"| full disk under the recorder (--on-disk-full {policy}) | {detected:.2f} s "
        f"| {reaction} | - | recorded up to the fill: {poses} of {scn.steps + 1} "
        "samples, none missing before it | - |"
    )
    fault_table.write()


SCN = "name: x\nduration_s: 1\n"
CAMPAIGN = "name: c\nduration_s: 5\n"
CONFIG_CASES = [
    ("simulate", "empty scenario file", "", "the scenario file is empty"),
    ("run", "YAML syntax error", SCN + "rate_hz: [1, 2\n", "line 4: expected"),
    ("simulate", "a string for a number", "name: x\nduration_s: ten\n", "expected a number"),
    ("run", "a bool for a number", SCN + "rate_hz: true\n", "rate_hz: expected a number"),
    ("simulate", "a string for a bool", SCN + "fuzzy: {enabled: 'false'}\n", "true or false"),
    ("run", "out of range", SCN + "rate_hz: 5000\n", "rate_hz must be in [1, 1000]"),
    ("simulate", "unknown key", SCN + "ratehz: 50\n", "ratehz: unknown key"),
    ("run", "a runtime-only key", SCN + "plant: {inject_sensor_fault: nan}\n", "running graph"),
    ("campaign", "campaign: unknown key", CAMPAIGN + "axez: {seed: [1]}\n", "axez: unknown key"),
    (
        "campaign",
        "campaign: seeds not integers",
        CAMPAIGN + "axes:\n  scenario: {a: PAPER}\n  seed: [1.5]\n",
        "seeds are integers",
    ),
]


@pytest.mark.parametrize(("command", "case", "text", "says"), CONFIG_CASES)
def test_a_malformed_file_is_one_line_exit_2_before_any_process_starts(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: str,
    case: str,
    text: str,
    says: str,
) -> None:
    from dp_hil.cli import main

    path = tmp_path / "bad.yaml"
    path.write_text(text.replace("PAPER", str(PAPER)))
    before = set(_pids("dp_plant.plant_node"))
    out = tmp_path / "out"
    code = main([command, str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and says in err[0] and str(path) in err[0], err
    assert set(_pids("dp_plant.plant_node")) == before and not (out / "logs").exists()
    message = err[0].replace(str(path), "FILE")
    fault_table.CONFIG_TABLE.append(f"| `dp-hil {command}`: {case} | exit 2 | {message} |")
