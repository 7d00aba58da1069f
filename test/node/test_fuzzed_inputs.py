"""Property-based fuzzing (hypothesis) of what a node takes in over real DDS: a controller fed
any values never dies, never publishes a non-finite demand and computes exactly the samples
whose three inputs are all valid; no node takes a fuzzed input into its core or dies of it."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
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
from sensor_msgs.msg import JointState

from dp_allocation.allocator_node import AllocatorNode
from dp_control.controller_node import ControllerNode
from dp_hil.ros.checks import problem
from dp_hil.ros.conversions import (
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.qos import CHAIN_QOS
from dp_observer.observer_node import ObserverNode
from dp_plant.plant_node import PlantNode
from test.fuzz_inputs import (
    SANE,
    VALUES,
    all_finite,
    fuzzed_command,
    fuzzed_sensor_pose,
    fuzzed_sensor_twist,
    plausible,
)
from test.ros_helpers import bring_up, private_context, spin_until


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
    valid = plausible(*eta) and plausible(*nu) and plausible(*d)
    bad = sum(not plausible(*v) for v in (eta, nu, d))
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


NODES = {
    "observer": Inputs(
        ObserverNode,
        "plant",
        (
            ("sensors/pose", PoseWithCovarianceStamped, fuzzed_sensor_pose),
            ("sensors/twist", TwistWithCovarianceStamped, fuzzed_sensor_twist),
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
        (("thrust/command", JointState, fuzzed_command),),
        (
            ("thrust/applied", WrenchStamped),
            ("truth/pose", PoseStamped),
            ("sensors/pose", PoseWithCovarianceStamped),
            ("sensors/twist", TwistWithCovarianceStamped),
        ),
        (("mode", "realtime"), ("rate_hz", 50.0)),
    ),
}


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
    assert all(all_finite(m) for m in outputs)
    assert node.lifecycle_state() == "active"
