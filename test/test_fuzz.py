"""Property-based fuzzing (hypothesis) of what a node takes in: every check holds for any value
(NaN, infinities, absurd magnitudes, broken quaternions), and a controller node fed such
messages over real DDS never dies, never publishes a non-finite demand, and computes exactly
the samples whose three inputs are all valid."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from dp_allocation.allocator_node import AllocatorNode
from dp_control.controller_node import ControllerNode
from dp_hil.bag.bagfile import read_bag
from dp_hil.ros.checks import MAX_ABS, QUATERNION_TOLERANCE, problem
from dp_hil.ros.conversions import (
    eta_from_pose,
    joint_state_msg,
    pose_msg,
    sensor_pose_msg,
    sensor_twist_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.qos import CHAIN_QOS, SETPOINT_QOS
from dp_hil.scenario.scenario import load_scenario
from dp_observer.observer_node import ObserverNode
from dp_plant.plant_node import PlantNode
from test.ros_helpers import bring_up, private_context, spin_until

PAPER = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "paper.yaml"
ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)
SANE = st.floats(min_value=-1e3, max_value=1e3)
VALUES = st.one_of(SANE, ANY, st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e12]))


def _plausible(*values: float) -> bool:
    return all(math.isfinite(v) and abs(v) <= MAX_ABS for v in values)


@given(x=VALUES, y=VALUES, qz=VALUES, qw=VALUES)
def test_a_pose_passes_the_checks_exactly_when_it_is_finite_and_a_rotation(
    x: float, y: float, qz: float, qw: float
) -> None:
    msg = pose_msg([0.0, 0.0, 0.0], 0)
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
    rotation = (
        math.isfinite(qz)
        and math.isfinite(qw)
        and abs(math.hypot(qz, qw) - 1.0) <= QUATERNION_TOLERANCE
    )
    assert (problem(msg, 0, 0.0) is None) == (_plausible(x, y) and rotation)


@given(u=VALUES, v=VALUES, r=VALUES)
def test_a_twist_or_a_wrench_passes_exactly_when_it_is_finite(u: float, v: float, r: float) -> None:
    ok = _plausible(u, v, r)
    assert (problem(twist_msg([u, v, r], 0), 0, 0.0) is None) == ok
    assert (problem(wrench_msg([u, v, r], 0), 0, 0.0) is None) == ok


@pytest.fixture(scope="module")
def controller(domain_id: int) -> Iterator[tuple[Any, ...]]:
    """A controller node and a probe publishing its three inputs, one private context."""
    with private_context(domain_id) as ctx:
        executor = SingleThreadedExecutor(context=ctx)
        node = ControllerNode(
            context=ctx,
            namespace="/t_fuzz",
            parameter_overrides=[
                Parameter("input_stamp_window_s", value=0.0),
                Parameter("initial_setpoint", value=[1.0, 1.0, 0.0]),
                Parameter("fuzzy.enabled", value=True),
            ],
        )
        # named as the topic table's source of the three inputs (the one-source rule)
        probe = Node("observer", namespace="/t_fuzz", context=ctx)
        for n in (node, probe):
            executor.add_node(n)
        pubs = (
            probe.create_publisher(PoseStamped, "state/pose", CHAIN_QOS),
            probe.create_publisher(TwistStamped, "state/twist", CHAIN_QOS),
            probe.create_publisher(WrenchStamped, "disturbance/estimate", CHAIN_QOS),
        )
        out: list[Any] = []
        probe.create_subscription(WrenchStamped, "control/wrench", out.append, CHAIN_QOS)
        bring_up(executor, node)
        yield node, executor, pubs, out, [0]
        executor.shutdown()
        node.destroy_node()


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    eta=st.tuples(VALUES, VALUES, SANE),
    nu=st.tuples(VALUES, SANE, SANE),
    d=st.tuples(VALUES, SANE, SANE),
)
@example(eta=(0.1, 0.2, 0.3), nu=(0.1, 0.0, 0.0), d=(0.5, 0.0, 0.0))  # a valid sample too
@example(eta=(math.nan, 0.2, 0.3), nu=(1e300, 0.0, 0.0), d=(0.5, 0.0, 0.0))
def test_fuzzed_inputs_never_reach_the_controller_core_and_never_kill_it(
    controller: tuple[Any, ...], eta: tuple[float, ...], nu: tuple[float, ...], d: tuple[float, ...]
) -> None:
    node, executor, (pose, twist, dhat), out, counter = controller
    counter[0] += 1
    stamp = counter[0] * 10_000_000
    before, rejected = len(out), sum(node._rejected.values())
    msgs = (pose_msg(list(eta), stamp), twist_msg(list(nu), stamp), wrench_msg(list(d), stamp))
    for pub, msg in zip((pose, twist, dhat), msgs, strict=True):
        pub.publish(msg)
    valid = _plausible(*eta) and _plausible(*nu) and _plausible(*d)
    bad = sum(not _plausible(*v) for v in (eta, nu, d))
    if valid:
        assert spin_until(executor, lambda: len(out) > before, 5.0)
        assert stamp_ns(out[-1]) == stamp
        assert np.all(np.isfinite(tau_from_wrench(out[-1])))
    else:
        assert spin_until(executor, lambda: sum(node._rejected.values()) == rejected + bad, 5.0)
        spin_until(executor, lambda: len(out) > before, 0.05)
        assert len(out) == before  # nothing computed for that stamp


@dataclass(frozen=True)
class Inputs:
    """A node under fuzz: its inputs (topic, message type, builder from three values) and the
    outputs that must stay finite."""

    factory: Any
    source: str  # the node the topic table names as the inputs' publisher
    inputs: tuple[tuple[str, type, Any], ...]
    outputs: tuple[tuple[str, type], ...]
    params: tuple[tuple[str, Any], ...] = ()


def _sensor_pose(v: tuple[float, ...], stamp: int) -> Any:
    msg = sensor_pose_msg([0.0, 0.0, 0.0], [0.1, 0.1, 0.01], stamp)
    msg.pose.pose.position.x, msg.pose.pose.position.y = v[0], v[1]
    msg.pose.pose.orientation.z = v[2]  # any value: a rotation only for |z| ~ 0 with w = 1
    return msg


def _pose(v: tuple[float, ...], stamp: int) -> Any:
    msg = pose_msg([0.0, 0.0, 0.0], stamp)
    msg.pose.position.x, msg.pose.position.y, msg.pose.orientation.z = v
    return msg


def _sensor_twist(v: tuple[float, ...], stamp: int) -> Any:
    return sensor_twist_msg(list(v), [0.01, 0.01, 0.01], stamp)


def _command(v: tuple[float, ...], stamp: int) -> Any:
    return joint_state_msg(["stern_port", "stern_starboard", "bow"], list(v), stamp)


NODES = {
    "observer": Inputs(
        ObserverNode,
        "plant",
        (
            ("sensors/pose", PoseWithCovarianceStamped, _sensor_pose),
            ("sensors/twist", TwistWithCovarianceStamped, _sensor_twist),
            ("thrust/applied", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
        ),
        (
            ("state/pose", PoseStamped),
            ("state/twist", TwistStamped),
            ("disturbance/estimate", WrenchStamped),
        ),
    ),
    "allocator": Inputs(
        AllocatorNode,
        "controller",
        (("control/wrench", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),),
        (("thrust/command", JointState),),
    ),
    "plant": Inputs(
        PlantNode,
        "allocator",
        (("thrust/command", JointState, _command),),
        (
            ("thrust/applied", WrenchStamped),
            ("truth/pose", PoseStamped),
            ("sensors/pose", PoseWithCovarianceStamped),
            ("sensors/twist", TwistWithCovarianceStamped),
        ),
        (("mode", "realtime"), ("rate_hz", 50.0)),
    ),
}


def _finite(msg: Any) -> bool:
    if isinstance(msg, JointState):
        values = list(msg.effort)
    elif isinstance(msg, PoseStamped | PoseWithCovarianceStamped):
        pose = msg.pose if isinstance(msg, PoseStamped) else msg.pose.pose
        p, q = pose.position, pose.orientation
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    elif isinstance(msg, TwistStamped | TwistWithCovarianceStamped):
        twist = msg.twist if isinstance(msg, TwistStamped) else msg.twist.twist
        values = [twist.linear.x, twist.linear.y, twist.angular.z]
    else:
        f, t = msg.wrench.force, msg.wrench.torque
        values = [f.x, f.y, f.z, t.x, t.y, t.z]
    return all(math.isfinite(v) for v in values)


@pytest.fixture(scope="module", params=sorted(NODES))
def fuzzed(request: Any, domain_id: int) -> Iterator[tuple[Any, ...]]:
    """One node of the graph, its inputs published by a node named as their source (so the
    messages pass the one-source rule and meet the value checks), its outputs listened to."""
    spec = NODES[request.param]
    with private_context(domain_id) as ctx:
        executor = SingleThreadedExecutor(context=ctx)
        ns = f"/t_fz_{request.param}"
        overrides = [Parameter("input_stamp_window_s", value=0.0)]
        overrides += [Parameter(k, value=v) for k, v in spec.params]
        node = spec.factory(context=ctx, namespace=ns, parameter_overrides=overrides)
        source = Node(spec.source, namespace=ns, context=ctx)
        listener = Node("probe", namespace=ns, context=ctx)
        for n in (node, source, listener):
            executor.add_node(n)
        pubs = [
            (source.create_publisher(kind, topic, CHAIN_QOS), make)
            for topic, kind, make in spec.inputs
        ]
        outputs: list[Any] = []
        for topic, kind in spec.outputs:
            listener.create_subscription(kind, topic, outputs.append, CHAIN_QOS)
        bring_up(executor, node)
        yield node, executor, pubs, outputs, [0]
        executor.shutdown()
        node.destroy_node()


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(values=st.lists(st.tuples(VALUES, VALUES, VALUES), min_size=3, max_size=3))
def test_no_node_takes_a_fuzzed_input_into_its_core_or_dies_of_it(
    fuzzed: tuple[Any, ...], values: list[tuple[float, ...]]
) -> None:
    """Observer, allocator and plant (the controller: above): any values on any input; each
    invalid message is counted as rejected, every output stays finite, the node keeps
    answering."""
    node, executor, pubs, outputs, counter = fuzzed
    counter[0] += 1
    stamp = counter[0] * 20_000_000
    rejected = sum(node._rejected.values())
    bad = 0
    for (pub, make), v in zip(pubs, values, strict=False):
        msg = make(v, stamp)
        bad += problem(msg, 0, 0.0) is not None
        pub.publish(msg)
    assert spin_until(executor, lambda: sum(node._rejected.values()) == rejected + bad, 5.0)
    spin_until(executor, lambda: False, 0.05)
    assert all(_finite(m) for m in outputs)
    assert node.lifecycle_state() == "active"


# --- the whole graph, fuzzed from outside -----------------------------------------------------

GRAPH_NS = "/fz_graph"
CHAIN_INPUTS: tuple[tuple[str, type, Any], ...] = (
    ("sensors/pose", PoseWithCovarianceStamped, _sensor_pose),
    ("sensors/twist", TwistWithCovarianceStamped, _sensor_twist),
    ("thrust/applied", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("state/pose", PoseStamped, lambda v, s: _pose(v, s)),
    ("state/twist", TwistStamped, lambda v, s: twist_msg(list(v), s)),
    ("disturbance/estimate", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("control/wrench", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("thrust/command", JointState, _command),
)
# an operator may send any setpoint in reach; a fault is one that is not a place to go
NOT_A_PLACE = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf]), st.floats(min_value=100.0, max_value=1e300)
)
STAMP_OFFSETS = st.sampled_from([0.0, -30.0, 1e6, -1e9])  # [s] from now: now, stale, ahead
BOUND_M = 2.0


@dataclass
class LiveGraph:
    run: subprocess.Popen[str]
    out: Path
    executor: SingleThreadedExecutor
    stranger: Node
    pubs: list[tuple[Any, Any]]
    setpoint: Any
    sent: set[tuple[str, int]] = field(default_factory=set)  # (topic, stamp) of the stranger's
    commands: list[tuple[float, ...]] = field(default_factory=list)  # its thrust commands


@pytest.fixture(scope="module")
def live_graph(tmp_path_factory: pytest.TempPathFactory, domain_id: int) -> Iterator[LiveGraph]:
    """The paper vessel keeping station (realtime 20 Hz, 40 s) run by `dp-hil run` in its own
    process, and a stranger node with a publisher on every input topic and the setpoint."""
    data = yaml.safe_load(PAPER.read_text())
    data["initial"] = {"x": 10.0, "y": 10.0, "psi_deg": 0.0}
    out = tmp_path_factory.mktemp("graph_fuzz")
    scenario = out / "station.yaml"
    scenario.write_text(yaml.safe_dump(data))
    cmd = [sys.executable, "-m", "dp_hil", "run", str(scenario), "--mode", "realtime",
           "--rate-hz", "20", "--duration", "40", "--out", str(out / "run"), "--namespace",
           GRAPH_NS, "--domain-id", str(domain_id), "--quiet", "--json"]  # fmt: skip
    run = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        with private_context(domain_id) as ctx:
            executor = SingleThreadedExecutor(context=ctx)
            stranger = Node("fuzzer", namespace="/elsewhere", context=ctx)
            executor.add_node(stranger)
            samples: list[Any] = []
            stranger.create_subscription(
                PoseStamped, f"{GRAPH_NS}/truth/pose", samples.append, CHAIN_QOS
            )
            if not spin_until(executor, lambda: len(samples) > 60, 60.0):
                os.killpg(run.pid, signal.SIGINT)
                out, err = run.communicate(timeout=30)
                pytest.fail(f"no graph after 60 s ({len(samples)} samples); dp-hil run said:\n"
                            f"{out[-1500:]}\n{err[-3000:]}")  # fmt: skip
            pubs = [
                (stranger.create_publisher(kind, f"{GRAPH_NS}/{topic}", CHAIN_QOS), make)
                for topic, kind, make in CHAIN_INPUTS
            ]
            setpoint = stranger.create_publisher(PoseStamped, f"{GRAPH_NS}/setpoint", SETPOINT_QOS)
            yield LiveGraph(run, out / "run", executor, stranger, pubs, setpoint)
            executor.shutdown()
            stranger.destroy_node()
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGINT)
            run.wait(30)


@pytest.mark.graph
@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    values=st.lists(st.tuples(VALUES, VALUES, VALUES), min_size=8, max_size=8),
    offsets=st.lists(STAMP_OFFSETS, min_size=8, max_size=8),
    goal=st.tuples(NOT_A_PLACE, SANE, SANE),
)
def test_a_live_graph_takes_fuzz_on_every_input_topic(
    live_graph: LiveGraph,
    values: list[tuple[float, ...]],
    offsets: list[float],
    goal: tuple[float, ...],
) -> None:
    """Any values and stamps on every chain topic and non-places on the setpoint, published into
    the running graph by a stranger (what the graph made of it: the next test)."""
    now = time.time_ns()
    for (pub, make), v, offset in zip(live_graph.pubs, values, offsets, strict=True):
        stamp = max(0, now + round(offset * 1e9))
        msg = make(v, stamp)
        live_graph.sent.add((pub.topic_name, stamp))
        if isinstance(msg, JointState):
            live_graph.commands.append(v)
        pub.publish(msg)
    live_graph.setpoint.publish(pose_msg(list(goal), 0))
    spin_until(live_graph.executor, lambda: False, 0.1)


@pytest.mark.graph
def test_the_fuzzed_graph_lived_kept_its_vessel_near_station_and_stayed_finite(
    live_graph: LiveGraph,
) -> None:
    """After the fuzz the stranger leaves and the run ends by itself: no node died (rc 0,
    nothing respawned), nothing non-finite left a node, no stranger's command was applied, and
    the vessel stayed within BOUND_M of its setpoint (while a stranger is on the chain topics
    the thrusters are at zero; the paper's disturbance drifts the vessel ~0.05 m/s^2)."""
    for pub, _ in live_graph.pubs:
        live_graph.stranger.destroy_publisher(pub)
    live_graph.stranger.destroy_publisher(live_graph.setpoint)
    stdout, stderr = live_graph.run.communicate(timeout=120)
    assert live_graph.run.returncode == 0, stderr[-3000:]
    metrics = json.loads(stdout)
    assert metrics["graph"]["node_events"] == []  # no node exited
    bag = read_bag(next((live_graph.out / "bag").glob("*.mcap")))
    outputs = {"state/pose": PoseStamped, "control/wrench": WrenchStamped,
               "thrust/command": JointState, "thrust/applied": WrenchStamped,
               "disturbance/estimate": WrenchStamped, "truth/pose": PoseStamped}  # fmt: skip
    counts = dict.fromkeys(outputs, 0)
    B = load_scenario(PAPER).plant.config.B
    evil = [B @ np.asarray(u) for u in live_graph.commands if np.all(np.isfinite(u))]
    for m in bag.messages:
        topic = m.topic.removeprefix(GRAPH_NS + "/")
        if topic not in outputs:
            continue
        msg = deserialize_message(m.data, outputs[topic])
        if (m.topic, stamp_ns(msg)) in live_graph.sent:
            continue  # the recorder records the stranger's messages too
        assert _finite(msg), (topic, msg)
        counts[topic] += 1
        if topic == "thrust/applied":
            tau = tau_from_wrench(msg)
            assert not any(np.allclose(tau, e, atol=1e-9) and np.any(e) for e in evil)
    assert all(counts.values()), counts  # the recorder saw every node's outputs
    eta = np.asarray(
        [eta_from_pose(deserialize_message(m.data, PoseStamped)) for m in bag.by_topic(
            f"{GRAPH_NS}/truth/pose")]
    )  # fmt: skip
    error = np.hypot(eta[:, 0] - 10.0, eta[:, 1] - 10.0)
    assert error.max() < BOUND_M, error.max()
    assert metrics["final_position_error_m"] < 0.2
