"""Property-based fuzzing (hypothesis) of what a node takes in: every check holds for any value
(NaN, infinities, absurd magnitudes, broken quaternions), and a controller node fed such
messages over real DDS never dies, never publishes a non-finite demand, and computes exactly
the samples whose three inputs are all valid."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter

from dp_control.controller_node import ControllerNode
from dp_hil.ros.checks import MAX_ABS, QUATERNION_TOLERANCE, problem
from dp_hil.ros.conversions import pose_msg, stamp_ns, tau_from_wrench, twist_msg, wrench_msg
from dp_hil.ros.qos import CHAIN_QOS
from test.ros_helpers import private_context, spin_until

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
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert spin_until(
            executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        )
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
