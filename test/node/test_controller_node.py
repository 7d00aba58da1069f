"""The controller node (dp_control.controller_node) in this process over real DDS: eq (15) on
inputs matched by stamp, the fuzzy weights after a gap, the setpoint's checks."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import (
    PoseStamped,
    TwistStamped,
    WrenchStamped,
)

from dp_control.backstepping import BacksteppingConfig, control_law
from dp_control.controller_node import ControllerNode
from dp_hil.ros.conversions import (
    eta_from_pose,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    twist_msg,
    wrench_msg,
)
from test.node.rig import Probe, start_parameters
from test.ros_helpers import bring_up, spin_until


def test_controller_computes_eq_15_for_inputs_matched_by_stamp(ros) -> None:
    ctx, executor = ros
    eta_d = [10.0, 10.0, 0.0]
    node = ControllerNode(
        context=ctx,
        namespace="/t_ctl",
        parameter_overrides=start_parameters(initial_setpoint=eta_d),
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


def test_controller_restarts_its_fuzzy_weights_after_an_input_gap(ros) -> None:
    from dp_control.controller import ControllerState, controller_step, restarted

    ctx, executor = ros
    eta_d = [1.0, 1.0, 0.0]
    node = ControllerNode(
        context=ctx,
        namespace="/t_gap",
        parameter_overrides=start_parameters(initial_setpoint=eta_d, fuzzy__enabled=True),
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


def test_a_setpoint_too_far_or_not_finite_is_refused_and_the_old_one_kept(ros) -> None:
    ctx, executor = ros
    node = ControllerNode(
        context=ctx,
        namespace="/t_sp",
        parameter_overrides=start_parameters(
            initial_setpoint=[1.0, 1.0, 0.0], setpoint_max_step_m=20.0
        ),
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
