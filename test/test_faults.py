"""The fault table: faults injected into the real running graph (realtime, 20 Hz, the paper's
vessel and disturbance, station keeping at the setpoint), each measured from what the graph
published: when it was detected (the first ERROR/WARN line a node logs on /rosout about it),
the reaction, when control was back, and what was lost. The table is printed at the end of the
test run (and written to runs/fault_table.md).

Faults: kill -9 of the observer, the controller and the allocator (respawned by the launcher),
SIGSTOP/SIGCONT of the controller for 2 s, a stranger commanding the thrusters, the plant's
injected sensor faults (NaN, absurd, zero quaternion, stale and future stamps), NaN and absurd
setpoints. kill -9 of the plant and of the recorder, and a full disk, end a run: their own tests
(here, test_disk_full.py) add their rows.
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
from dp_hil.ros.qos import CHAIN_QOS, SETPOINT_QOS
from dp_hil.scenario.scenario import (
    load_scenario,
    merged,
    read_scenario_data,
    scenario_from_dict,
)
from test.ros_helpers import private_context
from test.test_disk_full import fill

pytestmark = pytest.mark.graph
PAPER = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "paper.yaml"
NS = "/faults"
RATE_HZ = 20.0
PERIOD = 1.0 / RATE_HZ
# Station keeping at the paper's setpoint under its disturbance d = [1, 1, 0.1] N: with zero
# thrust the vessel drifts at about |d| / m = 0.05 m/s^2, so a 5 s outage moves it ~0.6 m.
BOUND_M = 2.0
SETTLED = 10  # samples in a row with the allocator's command: control is back
TABLE: list[str] = []  # the table's lines, filled by the tests
NOTES: list[str] = []  # lines under it
TABLE_HEADER = (
    "| fault | detection | reaction | control back after | lost |",
    "|---|---|---|---|---|",
)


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
    at: float = 0.0  # wall time of the injection (monotonic)
    cleared_at: float = 0.0


@dataclass
class Lab:
    """What the test process sees of the running graph."""

    node: Node
    stamps: list[tuple[int, float]] = field(default_factory=list)  # truth/pose (stamp, t)
    commands: dict[int, list[np.ndarray]] = field(default_factory=dict)  # stamp -> efforts
    applied: dict[int, np.ndarray] = field(default_factory=dict)  # thrust/applied stamp -> tau
    B: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    logs: list[tuple[float, str, str]] = field(default_factory=list)  # (t, node, message)
    poses: list[np.ndarray] = field(default_factory=list)
    outputs_finite: bool = True
    evil: Any = None

    def t0(self) -> float | None:
        return self.stamps[0][1] if self.stamps else None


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
        client = AsyncParameterClient(lab.node, f"{NS}/plant")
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


def _bad_setpoints(lab: Lab) -> None:
    pub = lab.node.create_publisher(PoseStamped, f"{NS}/setpoint", SETPOINT_QOS)
    for value in ([math.nan, 10.0, 0.0], [1e6, 10.0, 0.0], [10.0, math.inf, 0.0]):
        pub.publish(pose_msg(value, 0))
        time.sleep(0.1)
    lab.node.destroy_publisher(pub)


FAULTS = (
    Fault("kill -9 observer", 4.0, _signal("dp_observer.observer_node", signal.SIGKILL), None,
          0.0, ("watchdog: no valid",), "zero thrust (watchdog); launcher respawns it"),
    Fault("kill -9 controller", 14.0, _signal("dp_control.controller_node", signal.SIGKILL), None,
          0.0, ("watchdog: no valid",), "zero thrust (watchdog); launcher respawns it"),
    Fault("kill -9 allocator", 24.0, _signal("dp_allocation.allocator_node", signal.SIGKILL),
          None, 0.0, ("watchdog: no valid",), "zero thrust (watchdog); launcher respawns it"),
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
)  # fmt: skip
DURATION_S = 68.0


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory, domain_id: int) -> Iterator[Any]:
    """One realtime run with every fault of FAULTS injected at its time; yields the run's
    result, the test process's view of it, and the faults with their wall times."""
    data = merged(read_scenario_data(PAPER), {"initial": {"x": 10.0, "y": 10.0, "psi_deg": 0.0}})
    scn = scenario_from_dict(data, "paper_station_keeping").with_timing(DURATION_S, RATE_HZ)
    out = tmp_path_factory.mktemp("faults")
    box: dict[str, Any] = {}
    done = threading.Event()

    with private_context(domain_id) as ctx:
        node = Node("fault_probe", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        lab = Lab(node)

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
            if msg.name.startswith(NS.strip("/") + ".") and msg.level >= Log.WARN:
                lab.logs.append((time.monotonic(), msg.name, msg.msg))

        node.create_subscription(PoseStamped, f"{NS}/truth/pose", on_truth, CHAIN_QOS)
        node.create_subscription(JointState, f"{NS}/thrust/command", on_command, CHAIN_QOS)
        node.create_subscription(WrenchStamped, f"{NS}/thrust/applied", on_applied, CHAIN_QOS)
        lab.B = np.asarray(scn.plant.config.B)
        for topic, kind in (("state/pose", PoseStamped), ("control/wrench", WrenchStamped)):
            node.create_subscription(kind, f"{NS}/{topic}", on_output, CHAIN_QOS)
        rosout = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Log, "/rosout", on_log, rosout)

        def inject() -> None:
            """Spin the probe and inject each fault at its time (the launcher, which must
            own the main thread for its signal handlers, runs the graph meanwhile)."""
            pending = list(FAULTS)
            clearing: list[Fault] = []
            while not done.is_set():
                executor.spin_once(timeout_sec=0.01)
                t0 = lab.t0()
                if t0 is None:
                    continue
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
            box["result"] = run_graph(scn, "realtime", out, domain_id, NS, progress=None)
        except RunError as exc:
            box["error"] = exc
        finally:
            done.set()
            thread.join(10.0)
        for fault in FAULTS:
            fault.cleared_at = fault.cleared_at or fault.at
        yield box, lab
        executor.shutdown()
        node.destroy_node()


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
    elif not fault.interrupts:
        back = 0.0
    back = None if back is None else max(0.0, back)
    fmt = lambda x: "-" if x is None else f"{x:.2f} s"  # noqa: E731
    row = (
        f"| {fault.name} | {fmt(detected)} | {fault.reaction} | {fmt(back)} | "
        f"{len(window)} samples without a command |"
    )
    return row, detected, back, len(window)


def test_every_fault_is_detected_reacted_to_and_recovered_from(campaign: Any) -> None:
    box, lab = campaign
    assert "error" not in box, box.get("error")
    result: RunResult = box["result"]
    events = result.metrics["graph"]["node_events"]
    respawned = {e["node"] for e in events if "respawned" in e["message"]}
    assert respawned == {"observer", "controller", "allocator"}, events
    rows = []
    for fault, following in zip(FAULTS, [*FAULTS[1:], None], strict=True):
        until = following.at if following is not None else math.inf
        row, detected, back, lost = _row(fault, lab, until)
        rows.append(row)
        assert detected is not None and detected < 3.0, (fault.name, lab.logs[-20:])
        assert back is not None and back < 10.0, (fault.name, row)
        if not fault.interrupts:
            assert lost <= 2, row  # the loop went on (dead reckoning, or nothing to do)
    TABLE[:0] = [*TABLE_HEADER, *rows]  # before the rows of the tests that end a run
    _write_table()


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
    NOTES.append(
        f"Vessel: at most {error.max():.3f} m from its setpoint (bound {BOUND_M:g} m), "
        f"{error[-1]:.4f} m at the end; every output finite; every node exited 0."
    )
    _write_table()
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
    TABLE.append(
        f"| kill -9 {victim} | {ended - killed[0]:.2f} s to the run's end | the run stops: "
        f"every process stopped, an error naming it | - (not respawned) | bag {state} up to "
        f"the kill: {poses} samples |"
    )
    _write_table()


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
    TABLE.append(
        f"| full disk under the recorder (--on-disk-full {policy}) | {detected:.2f} s "
        f"| {reaction} | - | recorded up to the fill: {poses} of {scn.steps + 1} "
        "samples, none missing before it |"
    )
    _write_table()


def _write_table() -> None:
    Path("runs").mkdir(exist_ok=True)
    Path("runs/fault_table.md").write_text("\n".join([*TABLE, "", *NOTES]) + "\n")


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
    CONFIG_TABLE.append(f"| `dp-hil {command}`: {case} | exit 2 | {message} |")


CONFIG_TABLE: list[str] = []
