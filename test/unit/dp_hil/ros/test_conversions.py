"""Conversions on bare messages (no rclpy.init): eta, nu, tau, thruster forces, stamps."""

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from dp_hil.ros.conversions import (
    BODY_FRAME,
    WORLD_FRAME,
    eta_from_pose,
    joint_state_msg,
    ns_to_time,
    nu_from_twist,
    pose_msg,
    stamp_ns,
    tau_from_wrench,
    thrust_from_joint_state,
    time_to_ns,
    twist_msg,
    wrench_msg,
)


@pytest.mark.parametrize("stamp", [0, 1, 999_999_999, 1_000_000_000, 1_797_279_200_293_094_946])
def test_stamp_round_trip(stamp: int) -> None:
    assert time_to_ns(ns_to_time(stamp)) == stamp


@pytest.mark.parametrize("psi", [-3.0, -0.5, 0.0, 0.17453292519943295, 3.1])
def test_pose_round_trip_in_world_ned(psi: float) -> None:
    msg = pose_msg([5.0, -2.5, psi], 123)
    assert msg.header.frame_id == WORLD_FRAME
    assert stamp_ns(msg) == 123
    np.testing.assert_allclose(eta_from_pose(msg), [5.0, -2.5, psi], atol=1e-15)
    q = msg.pose.orientation
    assert math.hypot(q.x, q.y, q.z, q.w) == pytest.approx(1.0)


def test_twist_and_wrench_use_the_3dof_components_in_body_frame() -> None:
    tw = twist_msg([0.1, -0.2, 0.03], 5)
    assert tw.header.frame_id == BODY_FRAME
    assert (tw.twist.linear.x, tw.twist.linear.y, tw.twist.angular.z) == (0.1, -0.2, 0.03)
    np.testing.assert_array_equal(nu_from_twist(tw), [0.1, -0.2, 0.03])
    wr = wrench_msg([1.0, 2.0, 0.3], 7)
    assert (wr.wrench.force.x, wr.wrench.force.y, wr.wrench.torque.z) == (1.0, 2.0, 0.3)
    assert wr.wrench.force.z == 0.0 and wr.wrench.torque.x == 0.0
    np.testing.assert_array_equal(tau_from_wrench(wr), [1.0, 2.0, 0.3])


def test_thrust_command_is_read_by_name_in_any_order() -> None:
    msg = joint_state_msg(["bow", "stern_port", "stern_starboard"], [3.0, 1.0, 2.0], 9)
    u = thrust_from_joint_state(msg, ["stern_port", "stern_starboard", "bow"])
    np.testing.assert_array_equal(u, [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    ("names", "effort", "match"),
    [
        (["stern_port", "bow"], [1.0, 2.0], r"no effort for \['stern_starboard'\]"),
        (["stern_port", "stern_starboard", "bow"], [1.0, 2.0], "3 names but 2 effort values"),
        (["stern_port", "stern_starboard", "bow"], [1.0, math.inf, 0.0], "non-finite effort"),
    ],
)
def test_bad_thrust_commands_are_rejected(names, effort, match) -> None:
    msg = JointState(name=names, effort=effort)
    with pytest.raises(ValueError, match=match):
        thrust_from_joint_state(msg, ["stern_port", "stern_starboard", "bow"])


def test_odometry_carries_the_pose_in_world_and_the_velocity_in_the_body_frame() -> None:
    from dp_hil.ros.conversions import (
        BODY_FRAME,
        WORLD_FRAME,
        eta_from_pose,
        nu_from_twist,
        odometry_msg,
        pose_msg,
        twist_msg,
    )

    eta, nu, stamp = [1.5, -2.0, 0.7], [0.3, -0.1, 0.05], 1_234_000_000
    odom = odometry_msg(eta, nu, stamp)
    assert (odom.header.frame_id, odom.child_frame_id) == (WORLD_FRAME, BODY_FRAME)
    assert odom.header.stamp == pose_msg(eta, stamp).header.stamp
    pose, twist = pose_msg(eta, stamp), twist_msg(nu, stamp)
    pose.pose, twist.twist = odom.pose.pose, odom.twist.twist
    np.testing.assert_allclose(eta_from_pose(pose), eta, rtol=1e-15)
    np.testing.assert_allclose(nu_from_twist(twist), nu, rtol=1e-15)
