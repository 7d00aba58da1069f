"""What every node does (dp_hil.ros.node.DpNode), in this process over real DDS: parameters
checked at start and at run time, every input checked before the core sees it, one source
per chain input."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import (
    PoseStamped,
    TwistStamped,
    WrenchStamped,
)
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from dp_control.controller_node import ControllerNode
from dp_hil.ros.conversions import (
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.qos import CHAIN_QOS
from dp_observer.observer_node import ObserverNode
from test.node.rig import Probe, parameters, start_parameters
from test.paths import ROOT
from test.ros_helpers import bring_up, spin_until


def test_invalid_gain_at_start_raises_naming_the_parameter(ros) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match=r"K0 violates the observer condition of eq 11"):
        ObserverNode(
            context=ctx,
            namespace="/t_bad",
            parameter_overrides=start_parameters(gains__K0=[0.3, 5.0, 5.0]),
        )


def test_run_time_gain_change_is_validated_through_the_parameter_service(ros) -> None:
    ctx, executor = ros
    node = ControllerNode(context=ctx, namespace="/t_par", parameter_overrides=start_parameters())
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_par")
    client = AsyncParameterClient(probe.node, "/t_par/controller")
    assert client.wait_for_services(timeout_sec=10.0)

    def set_and_wait(params: list[Parameter]) -> Any:
        future = client.set_parameters(params)
        assert spin_until(executor, future.done)
        return future.result().results[0]

    refused = set_and_wait(parameters(gains__K2=[7.0, 0.5, 7.0]))
    assert not refused.successful
    assert (
        "gains.K2" in refused.reason and "K2 violates the closed-loop condition" in refused.reason
    )
    assert list(node.get_parameter("gains.K2").value) == [7.0, 7.0, 7.0]
    np.testing.assert_array_equal(np.diag(node.settings.config.law.K2), [7.0, 7.0, 7.0])

    accepted = set_and_wait(parameters(gains__K2=[8.0, 9.0, 10.0]))
    assert accepted.successful
    np.testing.assert_array_equal(np.diag(node.settings.config.law.K2), [8.0, 9.0, 10.0])

    read_only = set_and_wait(parameters(vessel__M=[1.0, 1.0, 1.0]))
    assert not read_only.successful and "read-only" in read_only.reason
    node.destroy_node()


def test_bad_inputs_are_rejected_counted_and_never_reach_the_core(ros) -> None:
    """NaN, a zero quaternion, a wrong frame, stale and future stamps on the controller's pose
    input: rejected and reported; the good message of the same stamp is then computed."""
    import time

    ctx, executor = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_bad",
        parameter_overrides=start_parameters(
            initial_setpoint=[1.0, 1.0, 0.0], input_stamp_window_s=2.0
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_bad")
    pose, twist, dhat = (
        probe.pub(PoseStamped, "state/pose"),
        probe.pub(TwistStamped, "state/twist"),
        probe.pub(WrenchStamped, "disturbance/estimate"),
    )
    out = probe.listen(WrenchStamped, "control/wrench")
    bring_up(executor, node)
    probe.wait_matched(executor, pose, twist, dhat)
    now = time.time_ns()
    good = pose_msg([0.5, 0.5, 0.1], now)
    nan = pose_msg([float("nan"), 0.5, 0.1], now)
    zero_q = pose_msg([0.5, 0.5, 0.1], now)
    zero_q.pose.orientation.z = zero_q.pose.orientation.w = 0.0
    frame = pose_msg([0.5, 0.5, 0.1], now, frame_id="map")
    stale, future = pose_msg([0.5, 0.5, 0.1], now - 10**10), pose_msg([0.5, 0.5, 0.1], now + 10**15)
    for msg in (nan, zero_q, frame, stale, future):
        pose.publish(msg)
        twist.publish(twist_msg([0.0, 0.0, 0.0], stamp_ns(msg)))
        dhat.publish(wrench_msg([0.0, 0.0, 0.0], stamp_ns(msg)))
    spin_until(executor, lambda: len(out) > 0, timeout_s=1.0)
    assert out == []  # none of them reached the controller (the twists and d_hat wait)
    # the pose of each; the twist and d_hat of the stale and the future stamp
    assert node._rejected == {"state/pose": 5, "state/twist": 2, "disturbance/estimate": 2}
    pose.publish(good)
    assert spin_until(executor, lambda: len(out) == 1)
    assert stamp_ns(out[0]) == now and np.all(np.isfinite(tau_from_wrench(out[0])))
    node.publish_diagnostics()
    twist_bad = twist_msg([float("inf"), 0.0, 0.0], now)
    twist.publish(twist_bad)
    assert spin_until(executor, lambda: node._rejected.get("state/twist") == 3)
    node.destroy_node()


@pytest.mark.parametrize(
    ("build", "reason"),
    [
        (lambda m: setattr(m.pose.position, "x", float("nan")), "non-finite or absurd position"),
        (lambda m: setattr(m.pose.orientation, "w", 0.5), "quaternion of norm"),
        (lambda m: setattr(m.header, "frame_id", "base_link_frd"), "frame_id 'base_link_frd'"),
        (lambda m: setattr(m.header.stamp, "sec", 10**6), "in the future"),
        (lambda m: setattr(m.header.stamp, "sec", 0), "stale: stamped"),
    ],
)
def test_every_check_names_its_reason(build: Any, reason: str) -> None:
    import time

    from dp_hil.ros.checks import problem

    now = time.time_ns() if reason != "in the future" else 0
    msg = pose_msg([1.0, 2.0, 0.3], now)
    assert problem(msg, now, 2.0) is None
    build(msg)
    found = problem(msg, now, 2.0)
    assert found is not None and reason in found
    assert problem(pose_msg([1.0, 2.0, 0.3], 10**6), 0, 0.0) is None  # window 0: no stamp check


def test_integer_values_are_taken_where_floats_are_meant_in_a_params_file(ros, tmp_path) -> None:
    """`gains.K1: [2, 2, 2]` and `setpoint_max_step_m: 20` (YAML integers) in a params file
    are the floats they stand for, as in a scenario file."""
    ctx, _ = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_int",
        parameter_overrides=[
            Parameter("gains.K1", value=[3, 3, 3]),
            Parameter("setpoint_max_step_m", value=20),
        ],
    )
    np.testing.assert_array_equal(np.diag(node.settings.config.law.K1), [3.0, 3.0, 3.0])
    assert node.settings.setpoint_max_step_m == 20.0
    assert node.get_parameter("gains.K1").type_ == Parameter.Type.DOUBLE_ARRAY
    node.destroy_node()


def test_every_chain_input_has_one_source_a_stranger_stops_it_until_gone(ros) -> None:
    """The controller takes state/pose, state/twist and disturbance/estimate only from this
    namespace's observer: it is not activated while a stranger publishes one of them, and while
    one appears during the run (here a second endpoint named `observer` in another namespace)
    it computes nothing (ERROR naming the endpoint), and resumes once the stranger is gone."""
    ctx, executor = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_src",
        parameter_overrides=start_parameters(
            initial_setpoint=[1.0, 1.0, 0.0], stranger_action="safe"
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_src")
    out = probe.listen(WrenchStamped, "control/wrench")
    source = Node("observer", namespace="/t_src", context=ctx)
    executor.add_node(source)
    pose, twist, dhat = (
        source.create_publisher(PoseStamped, "state/pose", CHAIN_QOS),
        source.create_publisher(TwistStamped, "state/twist", CHAIN_QOS),
        source.create_publisher(WrenchStamped, "disturbance/estimate", CHAIN_QOS),
    )
    early = probe.pub(TwistStamped, "state/twist")  # a stranger before activation
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    spin_until(executor, lambda: early.get_subscription_count() > 0)
    for _ in range(10):
        assert node.trigger_activate() == TransitionCallbackReturn.FAILURE
        executor.spin_once(timeout_sec=0.05)
    assert any("/t_src/probe (GID" in m for m in node.unmatched())
    probe.node.destroy_publisher(early)
    assert spin_until(executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS)

    def sample(k: int) -> None:
        pose.publish(pose_msg([0.5, 0.5, 0.0], k))
        twist.publish(twist_msg([0.0, 0.0, 0.0], k))
        dhat.publish(wrench_msg([0.0, 0.0, 0.0], k))

    sample(1)
    assert spin_until(executor, lambda: len(out) == 1)
    other = Node("observer", namespace="/elsewhere", context=ctx)
    executor.add_node(other)
    intruder = other.create_publisher(PoseStamped, "/t_src/state/pose", CHAIN_QOS)
    assert spin_until(executor, lambda: intruder.get_subscription_count() > 0)
    errors: list[str] = []
    for k in range(2, 12):
        intruder.publish(pose_msg([50.0, 50.0, 0.0], k))
        sample(k)
        spin_until(executor, lambda: False, timeout_s=0.05)
        level, message, values = node.status()
        if level == DiagnosticStatus.ERROR:
            errors.append(message)
    assert len(out) == 1  # nothing computed while the stranger was there
    assert any("stranger on /t_src/state/pose: /elsewhere/observer (GID" in e for e in errors)
    assert values["ignored_for_strangers[state/pose]"] >= 10
    other.destroy_node()
    assert spin_until(executor, lambda: node.status()[0] != DiagnosticStatus.ERROR)
    sample(20)
    assert spin_until(executor, lambda: len(out) == 2)  # resumed
    assert stamp_ns(out[1]) == 20
    source.destroy_node()
    node.destroy_node()


def _chain_source(ns: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "test.node.chain_source", ns],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def test_a_respawned_source_is_trusted_beside_its_dead_predecessor_a_second_live_one_is_not(
    ros,
) -> None:
    """Two live processes named `observer` in the namespace (a second graph) are strangers to
    each other: the controller computes nothing. One of them killed with SIGKILL stays in
    discovery for its participant's lease, but its writers lose their liveliness within about
    1 s: the one alive is trusted again while the dead one is still in the ROS graph (the
    respawn case; before, the rule waited for the lease)."""
    ctx, executor = ros
    ns = "/t_respawn"
    node = ControllerNode(
        context=ctx,
        namespace=ns,
        parameter_overrides=start_parameters(
            initial_setpoint=[1.0, 1.0, 0.0], stranger_action="safe"
        ),
    )
    executor.add_node(node)
    out = Probe(ctx, executor, ns).listen(WrenchStamped, "control/wrench")
    first = _chain_source(ns)
    second: subprocess.Popen[bytes] | None = None
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert spin_until(
            executor,
            lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS,
            timeout_s=20.0,
        )
        assert spin_until(executor, lambda: len(out) >= 3)
        second = _chain_source(ns)
        pose_topic = f"{ns}/state/pose"
        assert spin_until(executor, lambda: node.count_publishers(pose_topic) == 2, 20.0)
        # (the graph may name the newcomer only after its ERROR: node names come later)
        assert spin_until(executor, lambda: "a second endpoint of that name" in node.status()[1])
        assert node.status()[0] == DiagnosticStatus.ERROR
        spin_until(executor, lambda: False, timeout_s=0.3)  # what was in flight
        held = len(out)
        spin_until(executor, lambda: False, timeout_s=1.0)
        assert len(out) == held  # two alive: nothing trusted
        first.kill()
        first.wait()
        assert spin_until(executor, lambda: len(out) > held)  # the live one, within ~1 s
        assert node.count_publishers(pose_topic) == 2  # the dead one still in discovery
        assert node.status()[0] != DiagnosticStatus.ERROR
    finally:
        for proc in (first, second):
            if proc is not None:
                proc.kill()
                proc.wait()
        node.destroy_node()
