"""The whole graph fuzzed from outside: a stranger publishes any values and stamps on every chain
topic and non-places on the setpoint into a running `dp-hil run`; the graph lives, stays
finite and keeps its vessel near station."""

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
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from dp_hil.bag.bagfile import read_bag
from dp_hil.ros.conversions import (
    eta_from_pose,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.qos import CHAIN_QOS, SETPOINT_QOS
from dp_hil.scenario.scenario import load_scenario
from test.fuzz_inputs import (
    SANE,
    VALUES,
    all_finite,
    fuzzed_command,
    fuzzed_pose,
    fuzzed_sensor_pose,
    fuzzed_sensor_twist,
)
from test.paths import SCENARIOS
from test.ros_helpers import private_context, spin_until

PAPER = SCENARIOS / "paper.yaml"
GRAPH_NS = "/fz_graph"
CHAIN_INPUTS: tuple[tuple[str, type, Any], ...] = (
    ("sensors/pose", PoseWithCovarianceStamped, fuzzed_sensor_pose),
    ("sensors/twist", TwistWithCovarianceStamped, fuzzed_sensor_twist),
    ("thrust/applied", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("state/pose", PoseStamped, lambda v, s: fuzzed_pose(v, s)),
    ("state/twist", TwistStamped, lambda v, s: twist_msg(list(v), s)),
    ("disturbance/estimate", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("control/wrench", WrenchStamped, lambda v, s: wrench_msg(list(v), s)),
    ("thrust/command", JointState, fuzzed_command),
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
        assert all_finite(msg), (topic, msg)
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
