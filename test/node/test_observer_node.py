"""The observer node (dp_observer.observer_node) in this process over real DDS: one estimate per
sensor sample once its thrust is known, restarts after gaps."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus

from dp_hil.ros.conversions import (
    eta_from_pose,
    nu_from_twist,
    sensor_pose_msg,
    sensor_twist_msg,
    stamp_ns,
    tau_from_wrench,
    wrench_msg,
)
from dp_observer import observer
from test.node.rig import ObserverRig
from test.ros_helpers import spin_until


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
