"""The one place numpy vectors become messages and back (no rclpy.init needed to use it).

eta <-> PoseStamped (world_ned), nu <-> TwistStamped (base_link_frd), both -> Odometry,
measurements <-> Pose/TwistWithCovarianceStamped (covariance[0] = -1: no fix), named values <->
JointState.position, tau <-> WrenchStamped (force.x, force.y, torque.z), thruster forces <->
JointState.effort. Stamps are integer nanoseconds; a run's stamps are epoch + k * period_ns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike
from sensor_msgs.msg import JointState

from dp_common.arrays import FloatArray
from dp_common.frames import quaternion_to_yaw, yaw_to_quaternion

WORLD_FRAME = "world_ned"
BODY_FRAME = "base_link_frd"
_NS = 1_000_000_000


def ns_to_time(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // _NS, nanosec=stamp_ns % _NS)


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def stamp_ns(msg: Any) -> int:
    """The header stamp [ns] of any stamped message."""
    return time_to_ns(msg.header.stamp)


def pose_msg(eta: ArrayLike, stamp: int, frame_id: str = WORLD_FRAME) -> PoseStamped:
    e = np.asarray(eta, float)
    msg = PoseStamped()
    msg.header.stamp = ns_to_time(stamp)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(e[0]), float(e[1])
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(e[2]))
    return msg


def eta_from_pose(msg: PoseStamped) -> FloatArray:
    q = msg.pose.orientation
    psi = quaternion_to_yaw(q.x, q.y, q.z, q.w)
    return np.array([msg.pose.position.x, msg.pose.position.y, psi])


# The 6x6 covariance's diagonal entries of x, y, yaw (and u, v, r): rows 0, 1, 5.
_COV = (0, 7, 35)
NO_DATA = -1.0  # covariance[0] = -1: "no data" (REP 145), a sample without a fix


def _covariance(std: ArrayLike | None) -> list[float]:
    cov = [0.0] * 36
    if std is None:
        cov[0] = NO_DATA
    else:
        for i, s in zip(_COV, np.asarray(std, float), strict=True):
            cov[i] = float(s) ** 2
    return cov


def sensor_pose_msg(eta: ArrayLike | None, std: ArrayLike, stamp: int) -> PoseWithCovarianceStamped:
    """A position/heading measurement with its noise variance, or (eta None) a sample without a
    fix: covariance[0] = -1, pose zero."""
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = ns_to_time(stamp)
    msg.header.frame_id = WORLD_FRAME
    if eta is not None:
        msg.pose.pose = pose_msg(eta, stamp).pose
    else:
        msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance = _covariance(None if eta is None else std)
    return msg


def eta_from_sensor_pose(msg: PoseWithCovarianceStamped) -> FloatArray | None:
    """The measured eta, or None for a sample without a fix."""
    if msg.pose.covariance[0] == NO_DATA:
        return None
    q = msg.pose.pose.orientation
    p = msg.pose.pose.position
    return np.array([p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)])


def sensor_twist_msg(
    nu: ArrayLike | None, std: ArrayLike, stamp: int
) -> TwistWithCovarianceStamped:
    msg = TwistWithCovarianceStamped()
    msg.header.stamp = ns_to_time(stamp)
    msg.header.frame_id = BODY_FRAME
    if nu is not None:
        n = np.asarray(nu, float)
        t = msg.twist.twist
        t.linear.x, t.linear.y, t.angular.z = (float(v) for v in n)
    msg.twist.covariance = _covariance(None if nu is None else std)
    return msg


def nu_from_sensor_twist(msg: TwistWithCovarianceStamped) -> FloatArray | None:
    if msg.twist.covariance[0] == NO_DATA:
        return None
    t = msg.twist.twist
    return np.array([t.linear.x, t.linear.y, t.angular.z])


def named_values_msg(names: Sequence[str], values: ArrayLike, stamp: int) -> JointState:
    """A stamped named vector (the environment's truth): names in `name`, values in
    `position` (JointState as a named-array carrier; NaN for a component that is off)."""
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp)
    msg.name = list(names)
    msg.position = [float(v) for v in np.asarray(values, float)]
    return msg


def twist_msg(nu: ArrayLike, stamp: int) -> TwistStamped:
    n = np.asarray(nu, float)
    msg = TwistStamped()
    msg.header.stamp = ns_to_time(stamp)
    msg.header.frame_id = BODY_FRAME
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = (float(v) for v in n)
    return msg


def odometry_msg(eta: ArrayLike, nu: ArrayLike, stamp: int) -> Odometry:
    """nav_msgs/Odometry of the vessel: the pose in world_ned, the velocity in base_link_frd
    (child_frame_id), as ROS tools expect; no covariance (the truth)."""
    pose = pose_msg(eta, stamp)
    msg = Odometry(header=pose.header, child_frame_id=BODY_FRAME)
    msg.pose.pose = pose.pose
    msg.twist.twist = twist_msg(nu, stamp).twist
    return msg


def nu_from_twist(msg: TwistStamped) -> FloatArray:
    return np.array([msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z])


def wrench_msg(tau: ArrayLike, stamp: int) -> WrenchStamped:
    t = np.asarray(tau, float)
    msg = WrenchStamped()
    msg.header.stamp = ns_to_time(stamp)
    msg.header.frame_id = BODY_FRAME
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = (float(v) for v in t)
    return msg


def tau_from_wrench(msg: WrenchStamped) -> FloatArray:
    return np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z])


def joint_state_msg(
    names: Sequence[str], forces: ArrayLike, stamp: int, angles: ArrayLike | None = None
) -> JointState:
    """Per-thruster thrust in effort [N] and, for a layout with azimuths, each thruster's angle
    in position [rad] (DESIGN: arrays of actuators are JointState)."""
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp)
    msg.name = list(names)
    msg.effort = [float(v) for v in np.asarray(forces, float)]
    if angles is not None:
        msg.position = [float(v) for v in np.asarray(angles, float)]
    return msg


def angles_from_joint_state(msg: JointState, names: Sequence[str]) -> FloatArray | None:
    """The angles (position) ordered like names; None when the message carries none."""
    if not len(msg.position):
        return None
    if len(msg.position) != len(msg.name):
        raise ValueError(
            f"thrust command: {len(msg.name)} names but {len(msg.position)} angles (position)"
        )
    by_name = dict(zip(msg.name, msg.position, strict=True))
    angles = np.array([by_name[n] for n in names], dtype=float)
    if not np.all(np.isfinite(angles)):
        raise ValueError(f"thrust command: non-finite angle {angles.tolist()}")
    return angles


def feedback_from_joint_state(
    msg: JointState, names: Sequence[str]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """thrust/feedback -> (thrust, angle, available) ordered like names: a thruster the message
    leaves out has failed (0 N, its angle unknown: NaN)."""
    if len(msg.effort) != len(msg.name) or len(msg.position) != len(msg.name):
        raise ValueError(
            f"thrust feedback: {len(msg.name)} names, {len(msg.effort)} efforts, "
            f"{len(msg.position)} positions"
        )
    unknown = sorted(set(msg.name) - set(names))
    if unknown:
        raise ValueError(f"thrust feedback: unknown thrusters {unknown}")
    effort = dict(zip(msg.name, msg.effort, strict=True))
    position = dict(zip(msg.name, msg.position, strict=True))
    thrust = np.array([effort.get(n, 0.0) for n in names], dtype=float)
    angle = np.array([position.get(n, math.nan) for n in names], dtype=float)
    available = np.array([n in effort for n in names])
    if not (np.all(np.isfinite(thrust)) and np.all(np.isfinite(angle[available]))):
        raise ValueError(f"thrust feedback: non-finite values {list(msg.effort)}")
    return thrust, angle, available


def thrust_from_joint_state(msg: JointState, names: Sequence[str]) -> FloatArray:
    """Forces ordered like names; the message may list the thrusters in any order."""
    if len(msg.effort) != len(msg.name):
        raise ValueError(
            f"thrust command: {len(msg.name)} names but {len(msg.effort)} effort values"
        )
    by_name = dict(zip(msg.name, msg.effort, strict=True))
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"thrust command: no effort for {missing}; got names {list(msg.name)}")
    forces = np.array([by_name[n] for n in names], dtype=float)
    if not np.all(np.isfinite(forces)):
        raise ValueError(f"thrust command: non-finite effort {forces.tolist()}")
    return forces
