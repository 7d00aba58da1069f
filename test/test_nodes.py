"""Node tests: each node in this process, private rclpy context, parameter overrides, real DDS."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState

from dp_allocation.allocation import AllocationConfig, allocate
from dp_allocation.allocator_node import AllocatorNode
from dp_control.backstepping import BacksteppingConfig, control_law
from dp_control.controller_node import ControllerNode
from dp_hil.ros.conversions import (
    eta_from_pose,
    eta_from_sensor_pose,
    joint_state_msg,
    nu_from_sensor_twist,
    nu_from_twist,
    pose_msg,
    sensor_pose_msg,
    sensor_twist_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from dp_hil.ros.qos import CHAIN_QOS
from dp_observer import observer
from dp_observer.observer_node import ObserverNode
from dp_plant.environment import Weather
from dp_plant.plant import PlantConfig, initial_state, plant_step
from dp_plant.plant_node import PlantNode
from test.ros_helpers import bring_up, private_context, spin_until


@pytest.fixture
def ros(domain_id: int) -> Iterator[tuple[Any, SingleThreadedExecutor]]:
    with private_context(domain_id) as ctx:
        executor = SingleThreadedExecutor(context=ctx)
        yield ctx, executor
        executor.shutdown()


class Probe:
    """A test node that publishes into and listens to one namespace."""

    def __init__(self, ctx: Any, executor: SingleThreadedExecutor, ns: str) -> None:
        self.node = Node("probe", namespace=ns, context=ctx)
        self.executor = executor
        executor.add_node(self.node)
        self.received: dict[str, list[Any]] = {}

    def pub(self, msg_type: type, topic: str) -> Any:
        return self.node.create_publisher(msg_type, topic, CHAIN_QOS)

    def listen(self, msg_type: type, topic: str) -> list[Any]:
        box: list[Any] = []
        self.node.create_subscription(msg_type, topic, box.append, CHAIN_QOS)
        return box

    def commander(self, name: str = "allocator") -> Any:
        """A thrust/command publisher on a node of its own: the plant accepts commands only
        from this namespace's allocator node."""
        node = Node(name, namespace=self.node.get_namespace(), context=self.node.context)
        self.executor.add_node(node)
        return node.create_publisher(JointState, "thrust/command", CHAIN_QOS)

    def wait_matched(self, executor: SingleThreadedExecutor, *pubs: Any) -> None:
        assert spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs))


def _params(**values: Any) -> list[Parameter]:
    return [Parameter(name.replace("__", "."), value=v) for name, v in values.items()]


def _overrides(**values: Any) -> list[Parameter]:
    """A node's start parameters; the stamp window off unless given: these tests stamp from 0
    on a wall clock."""
    return _params(**{"input_stamp_window_s": 0.0, "stranger_action": "report", **values})


class ObserverRig:
    """An observer node brought up with a probe publishing its inputs (sensors/pose,
    sensors/twist, thrust/applied) and listening to its three outputs."""

    def __init__(self, ctx: Any, executor: SingleThreadedExecutor, ns: str) -> None:
        self.node = ObserverNode(context=ctx, namespace=ns, parameter_overrides=_overrides())
        executor.add_node(self.node)
        probe = Probe(ctx, executor, ns)
        self.pose = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
        self.twist = probe.pub(TwistWithCovarianceStamped, "sensors/twist")
        self.applied = probe.pub(WrenchStamped, "thrust/applied")
        self.estimates = probe.listen(WrenchStamped, "disturbance/estimate")
        self.poses = probe.listen(PoseStamped, "state/pose")
        self.twists = probe.listen(TwistStamped, "state/twist")
        bring_up(executor, self.node)
        probe.wait_matched(executor, self.pose, self.twist, self.applied)


def test_invalid_gain_at_start_raises_naming_the_parameter(ros) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match=r"K0 violates the observer condition of eq 11"):
        ObserverNode(
            context=ctx,
            namespace="/t_bad",
            parameter_overrides=_overrides(gains__K0=[0.3, 5.0, 5.0]),
        )


def test_node_executable_exits_2_on_an_invalid_parameter() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "dp_control.controller_node",
            "--ros-args",
            "-p",
            "gains.K1:=[0.2, 2.0, 2.0]",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert "invalid parameter: controller: parameter gains.K1: K1 violates" in out.stderr


def test_run_time_gain_change_is_validated_through_the_parameter_service(ros) -> None:
    ctx, executor = ros
    node = ControllerNode(context=ctx, namespace="/t_par", parameter_overrides=_overrides())
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_par")
    client = AsyncParameterClient(probe.node, "/t_par/controller")
    assert client.wait_for_services(timeout_sec=10.0)

    def set_and_wait(params: list[Parameter]) -> Any:
        future = client.set_parameters(params)
        assert spin_until(executor, future.done)
        return future.result().results[0]

    refused = set_and_wait(_params(gains__K2=[7.0, 0.5, 7.0]))
    assert not refused.successful
    assert (
        "gains.K2" in refused.reason and "K2 violates the closed-loop condition" in refused.reason
    )
    assert list(node.get_parameter("gains.K2").value) == [7.0, 7.0, 7.0]
    np.testing.assert_array_equal(np.diag(node.settings.config.law.K2), [7.0, 7.0, 7.0])

    accepted = set_and_wait(_params(gains__K2=[8.0, 9.0, 10.0]))
    assert accepted.successful
    np.testing.assert_array_equal(np.diag(node.settings.config.law.K2), [8.0, 9.0, 10.0])

    read_only = set_and_wait(_params(vessel__M=[1.0, 1.0, 1.0]))
    assert not read_only.successful and "read-only" in read_only.reason
    node.destroy_node()


def test_controller_computes_eq_15_for_inputs_matched_by_stamp(ros) -> None:
    ctx, executor = ros
    eta_d = [10.0, 10.0, 0.0]
    node = ControllerNode(
        context=ctx, namespace="/t_ctl", parameter_overrides=_overrides(initial_setpoint=eta_d)
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_ctl")
    pose, twist, dhat = (
        probe.pub(PoseStamped, "state/pose"),
        probe.pub(TwistStamped, "state/twist"),
        probe.pub(WrenchStamped, "disturbance/estimate"),
    )
    out = probe.listen(WrenchStamped, "control/wrench")
    bring_up(executor, node)
    probe.wait_matched(executor, pose, twist, dhat)
    eta, nu, d_hat = [5.0, 5.0, 0.17], [0.1, 0.0, 0.01], [0.9, 1.1, 0.1]
    # out of order, and an unmatched pose of another stamp in between
    dhat.publish(wrench_msg(d_hat, 42))
    pose.publish(pose_msg([0.0, 0.0, 0.0], 41_000))
    pose.publish(pose_msg(eta, 42))
    twist.publish(twist_msg(nu, 42))
    assert spin_until(executor, lambda: len(out) >= 1)
    assert stamp_ns(out[0]) == 42
    expected = control_law(BacksteppingConfig(), eta_from_pose(pose_msg(eta, 0)), nu, d_hat, eta_d)
    np.testing.assert_allclose(tau_from_wrench(out[0]), expected, rtol=1e-14)
    node.destroy_node()


def test_observer_estimates_each_sensor_sample_once_its_predecessors_thrust_is_known(
    ros,
) -> None:
    _, executor = ros
    rig = ObserverRig(*ros, "/t_obs")
    node, pose, twist, applied = rig.node, rig.pose, rig.twist, rig.applied
    out, poses, twists = rig.estimates, rig.poses, rig.twists
    period = 10_000_000
    nu0, nu1, tau0 = [0.1, 0.0, 0.0], [0.12, 0.01, 0.0], [3.0, 1.0, 0.2]
    eta0, eta1 = [1.0, 2.0, 0.3], [1.001, 2.0, 0.3]
    for eta, nu, stamp in ((eta0, nu0, 0), (eta1, nu1, period)):
        pose.publish(sensor_pose_msg(eta, np.zeros(3), stamp))
        twist.publish(sensor_twist_msg(nu, np.zeros(3), stamp))  # before the thrust it needs
    assert spin_until(executor, lambda: len(out) >= 1)
    applied.publish(wrench_msg(tau0, 0))
    assert spin_until(executor, lambda: len(out) >= 2 and len(poses) >= 2 and len(twists) >= 2)
    cfg = observer.ObserverConfig()
    q0 = observer.initial_state(cfg, nu0)
    q1 = observer.propagate(cfg, q0, nu0, nu1, tau0, 0.01)
    assert [stamp_ns(m) for m in out] == [0, period] == [stamp_ns(m) for m in poses]
    np.testing.assert_allclose(tau_from_wrench(out[0]), observer.estimate(cfg, q0, nu0))
    np.testing.assert_allclose(tau_from_wrench(out[1]), observer.estimate(cfg, q1, nu1))
    # ideal sensors: the estimate is the measurement
    np.testing.assert_allclose(eta_from_pose(poses[1]), eta1, atol=1e-15)
    np.testing.assert_array_equal(nu_from_twist(twists[1]), nu1)
    node.destroy_node()


def test_allocator_publishes_named_thruster_forces_with_the_same_stamp(ros) -> None:
    ctx, executor = ros
    node = AllocatorNode(
        context=ctx,
        namespace="/t_alloc",
        parameter_overrides=_overrides(
            thrusters__max_thrust_N=[4.0, 4.0, 2.0], publish_allocated=True
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_alloc")
    wrench = probe.pub(WrenchStamped, "control/wrench")
    out = probe.listen(JointState, "thrust/command")
    sent = probe.listen(WrenchStamped, "thrust/allocated")
    bring_up(executor, node)
    probe.wait_matched(executor, wrench)
    wrench.publish(wrench_msg([20.0, -3.0, 1.0], 7))
    assert spin_until(executor, lambda: len(out) >= 1 and len(sent) >= 1)
    assert stamp_ns(out[0]) == 7 == stamp_ns(sent[0])
    assert list(out[0].name) == ["stern_port", "stern_starboard", "bow"]
    cfg = AllocationConfig(node.settings.config.thrusters)
    expected = allocate(cfg, [20.0, -3.0, 1.0]).u
    np.testing.assert_allclose(out[0].effort, expected)
    assert max(abs(np.asarray(out[0].effort)) - [4.0, 4.0, 2.0]) <= 1e-12
    np.testing.assert_allclose(tau_from_wrench(sent[0]), cfg.B @ expected)  # B u, not the ask


def test_lockstep_plant_steps_only_when_the_command_for_its_stamp_arrives(ros) -> None:
    ctx, executor = ros
    eta0 = [5.0, 5.0, 0.17]
    node = PlantNode(
        context=ctx,
        namespace="/t_plant",
        parameter_overrides=_overrides(
            mode="lockstep", initial__eta=eta0, disturbance__d=[1.0, 1.0, 0.1]
        ),
    )
    executor.add_node(node)
    assert node.lifecycle_state() == "unconfigured"
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    # no control side yet: activation is refused, naming what is unmatched
    assert node.trigger_activate() == TransitionCallbackReturn.FAILURE
    assert node.lifecycle_state() == "inactive"
    assert "sensors/pose (readers) 0/1" in "; ".join(node.unmatched())
    probe = Probe(ctx, executor, "/t_plant")
    poses = probe.listen(PoseWithCovarianceStamped, "sensors/pose")
    twists = probe.listen(TwistWithCovarianceStamped, "sensors/twist")
    truth = probe.listen(PoseStamped, "truth/pose")
    applied = probe.listen(WrenchStamped, "thrust/applied")
    command = probe.commander()
    assert spin_until(executor, lambda: node.trigger_activate() == TransitionCallbackReturn.SUCCESS)
    assert spin_until(executor, lambda: len(poses) >= 1)
    assert stamp_ns(poses[0]) == 0
    np.testing.assert_allclose(eta_from_sensor_pose(poses[0]), eta0, atol=1e-15)
    assert spin_until(executor, lambda: len(truth) >= 1)
    np.testing.assert_allclose(eta_from_pose(truth[0]), eta0, atol=1e-15)  # ideal sensors
    # a command for another stamp does not advance the plant
    names = ["stern_port", "stern_starboard", "bow"]
    command.publish(joint_state_msg(names, [9.0, 9.0, 9.0], 123))
    spin_until(executor, lambda: len(poses) >= 2, timeout_s=0.5)
    assert len(poses) == 1
    u = [2.0, -1.0, 0.5]
    command.publish(joint_state_msg(names, u, 0))
    assert spin_until(executor, lambda: len(poses) >= 2 and len(applied) >= 1)
    expected = plant_step(
        PlantConfig(environment=Weather(d=np.array([1.0, 1.0, 0.1]))),
        initial_state(PlantConfig(), eta0),
        u,
        0.0,
        0.01,
    )
    assert stamp_ns(poses[1]) == 10_000_000 and stamp_ns(applied[0]) == 0
    np.testing.assert_allclose(nu_from_sensor_twist(twists[1]), expected.state.nu, atol=1e-15)
    np.testing.assert_allclose(tau_from_wrench(applied[0]), expected.tau_applied)
    node.destroy_node()


def _realtime_plant(ctx: Any, executor: Any, namespace: str) -> tuple[Any, Any, list[Any], Any]:
    """A realtime plant at 20 Hz in namespace, a probe listening to thrust/applied and its
    command publisher."""
    node = PlantNode(
        context=ctx,
        namespace=namespace,
        parameter_overrides=_overrides(mode="realtime", rate_hz=20.0),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, namespace)
    return node, probe, probe.listen(WrenchStamped, "thrust/applied"), probe.commander()


def test_realtime_plant_watchdog_zeroes_the_thrusters_without_commands_and_resumes(ros) -> None:
    """Commands stop for 10 periods: 2 periods held, from the 3rd zero thrust and ERROR on the
    diagnostics, then the first valid command resumes the loop."""
    ctx, executor = ros
    node, probe, applied, command = _realtime_plant(ctx, executor, "/t_watchdog")
    names, u = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5]
    first: list[int] = []
    gap = range(10, 20)

    def answer(msg: PoseWithCovarianceStamped) -> None:
        stamp = stamp_ns(msg)
        first.append(first[0] if first else stamp)
        k = (stamp - first[0]) // 50_000_000
        if k not in gap:
            command.publish(joint_state_msg(names, u, stamp))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    health: list[tuple[Any, str]] = []

    def watch() -> bool:
        level, message, _ = node.health()
        health.append((level, message))
        return len(applied) >= 30

    assert spin_until(executor, watch, timeout_s=10.0)
    by_k = {(stamp_ns(m) - first[0]) // 50_000_000: tau_from_wrench(m) for m in applied}
    full = PlantConfig().B @ np.array(u)
    for k in (10, 11):  # within the timeout the last command is held
        np.testing.assert_allclose(by_k[k], full)
    for k in range(12, 20):  # then zero thrust
        np.testing.assert_array_equal(by_k[k], np.zeros(3))
    np.testing.assert_allclose(by_k[21], full)  # resumed
    errors = [m for level, m in health if level == DiagnosticStatus.ERROR]
    assert errors and "watchdog: no valid thrust command" in errors[0]
    assert health[-1][0] != DiagnosticStatus.ERROR  # recovered
    _, _, values = node.health()
    assert values["watchdog_events"] == 1 and values["watchdog_steps"] >= 8
    node.destroy_node()


def test_a_realtime_plant_whose_first_sample_is_never_answered_starts_without_it(ros) -> None:
    """The sample 0 lost (a best-effort sensor path): after FIRST_COMMAND_WAIT_S the schedule
    starts anyway, period 0 without a command (held zero), and later commands are applied."""
    from dp_plant.plant_node import FIRST_COMMAND_WAIT_S

    ctx, executor = ros
    node, probe, applied, command = _realtime_plant(ctx, executor, "/t_first")
    names, u = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5]
    first: list[int] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        first.append(first[0] if first else stamp_ns(msg))
        if stamp_ns(msg) != first[0]:  # every sample but the first
            command.publish(joint_state_msg(names, u, stamp_ns(msg)))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    started = time.monotonic()
    assert spin_until(executor, lambda: len(applied) >= 10, timeout_s=FIRST_COMMAND_WAIT_S + 5.0)
    assert time.monotonic() - started >= FIRST_COMMAND_WAIT_S - 0.5  # it waited first
    # by order, not by stamp: the schedule started 2 s late, so the stamps from sample 1 on were
    # re-anchored to the wall clock (the control side's stamp window would reject them)
    by_k = dict(enumerate(tau_from_wrench(m) for m in sorted(applied, key=stamp_ns)))
    assert stamp_ns(sorted(applied, key=stamp_ns)[1]) - first[0] > FIRST_COMMAND_WAIT_S * 1e9
    np.testing.assert_array_equal(by_k[0], np.zeros(3))  # no command: the held zero
    np.testing.assert_allclose(by_k[5], PlantConfig().B @ np.array(u))  # then the loop runs
    _, _, values = node.health()
    assert values["deadline_misses"] >= 1
    node.destroy_node()


def test_controller_restarts_its_fuzzy_weights_after_an_input_gap(ros) -> None:
    from dp_control.controller import ControllerState, controller_step, restarted

    ctx, executor = ros
    eta_d = [1.0, 1.0, 0.0]
    node = ControllerNode(
        context=ctx,
        namespace="/t_gap",
        parameter_overrides=_overrides(initial_setpoint=eta_d, fuzzy__enabled=True),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_gap")
    pose, twist, dhat = (
        probe.pub(PoseStamped, "state/pose"),
        probe.pub(TwistStamped, "state/twist"),
        probe.pub(WrenchStamped, "disturbance/estimate"),
    )
    out = probe.listen(WrenchStamped, "control/wrench")
    bring_up(executor, node)
    probe.wait_matched(executor, pose, twist, dhat)
    period = 10_000_000
    stamps = [k * period for k in range(8)] + [200 * period]  # 192 periods of nothing
    cfg, state = node.settings.config, ControllerState()
    expected = []
    for i, stamp in enumerate(stamps):
        eta, nu, d_hat = [0.01 * i, 0.0, 0.001 * i], [0.1, 0.02, 0.0], [0.5, 0.2, 0.0]
        if i == len(stamps) - 1:
            state = restarted(state)
        e = eta_from_pose(pose_msg(eta, 0))
        result, state = controller_step(cfg, state, stamp * 1e-9, e, nu, d_hat, eta_d)
        expected.append(result.tau)
        for pub, msg in ((pose, pose_msg(eta, stamp)), (twist, twist_msg(nu, stamp))):
            pub.publish(msg)
        dhat.publish(wrench_msg(d_hat, stamp))
        assert spin_until(executor, lambda n=i + 1: len(out) >= n)
    np.testing.assert_allclose([tau_from_wrench(m) for m in out], expected, rtol=1e-12)
    level, message, values = node.health()
    assert level == DiagnosticStatus.WARN and "1 input gaps (last 1.930 s), restarted" in message
    assert values["input_gaps"] == 1
    node.destroy_node()


def test_observer_restarts_after_an_input_gap_keeping_its_estimate(ros) -> None:
    _, executor = ros
    rig = ObserverRig(*ros, "/t_ogap")
    node, pose, twist, applied, out = rig.node, rig.pose, rig.twist, rig.applied, rig.estimates
    period = 10_000_000  # rate_hz 100, max_gap_periods 10
    for i, k in enumerate([*range(6), 500]):
        nu = [0.1 + 0.01 * k if k < 500 else 0.3, 0.0, 0.0]
        pose.publish(sensor_pose_msg([0.001 * k, 0.0, 0.0], np.zeros(3), k * period))
        twist.publish(sensor_twist_msg(nu, np.zeros(3), k * period))
        applied.publish(wrench_msg([2.0, 0.0, 0.0], k * period))
        assert spin_until(executor, lambda n=i + 1: len(out) >= n)
    assert stamp_ns(out[-1]) == 500 * period
    # the restart re-seeds the observer so that d_hat goes on from its last value
    np.testing.assert_allclose(tau_from_wrench(out[-1]), tau_from_wrench(out[-2]), atol=1e-12)
    assert not np.allclose(tau_from_wrench(out[-2]), 0.0)
    level, message, values = node.health()
    assert level == DiagnosticStatus.WARN and values["input_gaps"] == 1
    assert "input gaps (last 4.950 s)" in message
    node.destroy_node()


def test_bad_inputs_are_rejected_counted_and_never_reach_the_core(ros) -> None:
    """NaN, a zero quaternion, a wrong frame, stale and future stamps on the controller's pose
    input: rejected and reported; the good message of the same stamp is then computed."""
    import time

    ctx, executor = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_bad",
        parameter_overrides=_overrides(initial_setpoint=[1.0, 1.0, 0.0], input_stamp_window_s=2.0),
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


def test_a_setpoint_too_far_or_not_finite_is_refused_and_the_old_one_kept(ros) -> None:
    ctx, executor = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_sp",
        parameter_overrides=_overrides(initial_setpoint=[1.0, 1.0, 0.0], setpoint_max_step_m=20.0),
    )
    executor.add_node(node)
    from dp_hil.ros.qos import SETPOINT_QOS

    probe = Probe(ctx, executor, "/t_sp")
    for kind, topic in ((PoseStamped, "state/pose"), (TwistStamped, "state/twist")):
        probe.pub(kind, topic)
    probe.pub(WrenchStamped, "disturbance/estimate")
    probe.listen(WrenchStamped, "control/wrench")
    setpoint = probe.node.create_publisher(PoseStamped, "setpoint", SETPOINT_QOS)
    bring_up(executor, node)
    assert spin_until(executor, lambda: setpoint.get_subscription_count() > 0)
    far, nan = pose_msg([1e6, 0.0, 0.0], 0), pose_msg([float("nan"), 0.0, 0.0], 0)
    near = pose_msg([5.0, -3.0, 0.5], 0)  # stamp 0 (ros2 topic pub's): a command, any stamp
    setpoint.publish(far)  # depth 1: one at a time
    assert spin_until(executor, lambda: node._rejected_setpoints == 1)
    setpoint.publish(nan)
    assert spin_until(executor, lambda: node._rejected.get("setpoint") == 1)
    np.testing.assert_allclose(node._eta_d, [1.0, 1.0, 0.0])  # the old one kept
    setpoint.publish(near)
    assert spin_until(executor, lambda: not np.allclose(node._eta_d, [1.0, 1.0, 0.0]))
    np.testing.assert_allclose(node._eta_d, eta_from_pose(near))
    # each message reached both readers and was taken once
    assert node._rejected_setpoints == 1 and node._rejected == {"setpoint": 1}  # step, NaN
    level, message, _ = node.health()
    assert level == DiagnosticStatus.WARN and "1 setpoints rejected" in message
    # `ros2 topic pub`'s default QoS (reliable, volatile, depth 10) reaches the volatile reader
    default_pub = probe.node.create_publisher(PoseStamped, "setpoint", 10)
    assert spin_until(executor, lambda: default_pub.get_subscription_count() == 1)
    assert setpoint.get_subscription_count() == 2
    later = pose_msg([2.0, 4.0, -0.5], 0)
    default_pub.publish(later)
    assert spin_until(executor, lambda: np.allclose(node._eta_d, eta_from_pose(later)))
    node.destroy_node()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("/**:\n  ros__parameters:\n    rate_hzz: 50.0\n", "unknown parameter(s) ['rate_hzz']"),
        ("/**:\n  ros__parameters:\n    rate_hz: [1\n", "not valid YAML (line 4: expected ','"),
        ("/**:\n  ros__parameters:\n    rate_hz: true\n", "expecting type 'DOUBLE': rate_hz"),
        ("/**:\n  ros__parameters:\n    rate_hz: 3000.0\n", "out of range Min: 1.0, Max: 1000.0"),
    ],
)
def test_a_node_refuses_a_bad_params_file_in_one_line_exit_2(
    tmp_path: Any, text: str, message: str
) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    out = subprocess.run(
        [sys.executable, "-m", "dp_plant.plant_node", "--ros-args", "--params-file", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    ours = [line for line in out.stderr.splitlines() if line.startswith("[dp_hil]")]
    assert len(ours) == 1 and message in ours[0], out.stderr
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr  # nothing else either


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


def test_a_strangers_commands_are_never_applied_and_the_plant_resumes_when_it_is_gone(ros) -> None:
    """A second node publishing thrust/command at the right stamps (9 N each): reported as an
    ERROR naming it, no command applied while it is there (the watchdog's zero thrust), the
    allocator's commands applied again once it is gone."""
    ctx, executor = ros
    node = PlantNode(
        context=ctx,
        namespace="/t_stranger",
        parameter_overrides=_overrides(mode="realtime", rate_hz=20.0, stranger_action="safe"),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_stranger")
    applied = probe.listen(WrenchStamped, "thrust/applied")
    command = probe.commander()
    names, u, evil = ["stern_port", "stern_starboard", "bow"], [1.0, 1.0, 0.5], [9.0, 9.0, 9.0]
    first: list[int] = []
    intruder: list[Any] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        stamp = stamp_ns(msg)
        first.append(first[0] if first else stamp)
        k = (stamp - first[0]) // 50_000_000
        if k == 10:
            stranger = Node("intruder", namespace="/elsewhere", context=ctx)
            pub = stranger.create_publisher(JointState, "/t_stranger/thrust/command", CHAIN_QOS)
            intruder.extend([stranger, pub])
        if intruder and k < 30:
            intruder[1].publish(joint_state_msg(names, evil, stamp))  # first, at the right stamp
        if k == 30 and intruder:
            intruder[0].destroy_node()
            intruder.clear()
        command.publish(joint_state_msg(names, u, stamp))

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    errors: list[str] = []

    def watch() -> bool:
        level, message, _ = node.status()
        if level == DiagnosticStatus.ERROR:
            errors.append(message)
        return len(applied) >= 45

    assert spin_until(executor, watch, timeout_s=15.0)
    taus = [tau_from_wrench(m) for m in applied]
    full, bad = PlantConfig().B @ np.array(u), PlantConfig().B @ np.array(evil)
    assert not any(np.allclose(t, bad) for t in taus)  # never a stranger's command
    assert any(np.allclose(t, 0.0) for t in taus[12:30])  # the safe state meanwhile
    np.testing.assert_allclose(taus[-1], full)  # resumed once it was gone
    assert any(
        "stranger on /t_stranger/thrust/command: /elsewhere/intruder (GID" in e for e in errors
    )
    _, _, values = node.status()
    assert values["stranger_events"] >= 1 and values["ignored_for_strangers[thrust/command]"] > 0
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
        parameter_overrides=_overrides(initial_setpoint=[1.0, 1.0, 0.0], stranger_action="safe"),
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


def test_a_stalled_plant_catches_up_so_its_stamps_stay_on_the_wall_clock(ros) -> None:
    """Realtime 20 Hz; the process does not spin for 1 s (a stall: the timer skips those
    ticks). The plant integrates the ~20 missed periods at the next tick (the watchdog's
    thrust), counts them as deadline misses, and its stamps are back on wall time: the nodes'
    stamp window would otherwise reject a plant that lags."""
    ctx, executor = ros
    node = PlantNode(
        context=ctx,
        namespace="/t_stall",
        parameter_overrides=_overrides(mode="realtime", rate_hz=20.0),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, "/t_stall")
    command = probe.commander()
    seen: list[tuple[int, float]] = []

    def answer(msg: PoseWithCovarianceStamped) -> None:
        seen.append((stamp_ns(msg), time.time()))
        command.publish(joint_state_msg(["stern_port", "stern_starboard", "bow"], [0.1] * 3,
                                        stamp_ns(msg)))  # fmt: skip

    probe.node.create_subscription(PoseWithCovarianceStamped, "sensors/pose", answer, CHAIN_QOS)
    bring_up(executor, node)
    assert spin_until(executor, lambda: len(seen) >= 20)
    time.sleep(1.0)  # nothing spins: the plant's ticks do not come
    count = len(seen)
    assert spin_until(executor, lambda: len(seen) >= count + 30)
    lag = [wall - stamp * 1e-9 for stamp, wall in seen[count + 25 :]]
    assert max(lag) < 0.15, lag  # within a few periods of the wall clock again
    _, _, values = node.status()
    assert values["catch_ups"] >= 1 and 15 <= values["caught_up_periods"] <= 25, values
    node.destroy_node()


def test_a_sensor_sample_whose_velocity_never_comes_does_not_block_the_observer(ros) -> None:
    """sensors/twist of sample 1 lost (refused, or its stranger still there): once three
    samples wait behind it, sample 1 is estimated without a velocity (passthrough: the last
    one held) and the rest follow; before, the observer waited for it for ever."""
    _, executor = ros
    rig = ObserverRig(*ros, "/t_novel")
    node, pose, twist, applied = rig.node, rig.pose, rig.twist, rig.applied
    poses, twists = rig.poses, rig.twists
    period = 10_000_000
    for k in range(6):
        pose.publish(sensor_pose_msg([1.0 + 0.001 * k, 2.0, 0.3], np.zeros(3), k * period))
        if k != 1:
            twist.publish(sensor_twist_msg([0.1 + 0.01 * k, 0.0, 0.0], np.zeros(3), k * period))
        applied.publish(wrench_msg([1.0, 0.0, 0.0], k * period))
    assert spin_until(executor, lambda: len(poses) >= 5)
    stamps = [stamp_ns(m) for m in poses]
    assert stamps[:4] == [0, period, 2 * period, 3 * period], stamps
    np.testing.assert_array_equal(nu_from_twist(twists[1]), [0.1, 0.0, 0.0])  # held
    assert node.status()[2]["missing_velocity_samples"] == 1
    node.destroy_node()


def test_the_observer_starts_at_the_first_sample_it_can_start_from(ros) -> None:
    """passthrough needs a velocity to start: the first samples' twists lost, the observer
    neither dies (navigate refuses such a start) nor waits; it starts at sample 3."""
    _, executor = ros
    rig = ObserverRig(*ros, "/t_start")
    node, pose, twist, applied, poses = rig.node, rig.pose, rig.twist, rig.applied, rig.poses
    period = 10_000_000
    for k in range(8):
        pose.publish(sensor_pose_msg([1.0, 2.0, 0.3], np.zeros(3), k * period))
        if k >= 3:
            twist.publish(sensor_twist_msg([0.1, 0.0, 0.0], np.zeros(3), k * period))
        applied.publish(wrench_msg([1.0, 0.0, 0.0], k * period))
    assert spin_until(executor, lambda: len(poses) >= 5)
    assert stamp_ns(poses[0]) == 3 * period
    assert node.lifecycle_state() == "active"
    node.destroy_node()
