"""What the fuzz tests send: hypothesis strategies for any float (NaN, infinities, absurd
magnitudes) and messages of each chain input built from fuzzed values; whether a message is
finite throughout."""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
)
from hypothesis import strategies as st
from sensor_msgs.msg import JointState

from dp_hil.ros.checks import MAX_ABS
from dp_hil.ros.conversions import (
    joint_state_msg,
    pose_msg,
    sensor_pose_msg,
    sensor_twist_msg,
)

ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)
SANE = st.floats(min_value=-1e3, max_value=1e3)
VALUES = st.one_of(SANE, ANY, st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e12]))


def fuzzed_sensor_pose(v: tuple[float, ...], stamp: int) -> Any:
    msg = sensor_pose_msg([0.0, 0.0, 0.0], [0.1, 0.1, 0.01], stamp)
    msg.pose.pose.position.x, msg.pose.pose.position.y = v[0], v[1]
    msg.pose.pose.orientation.z = v[2]  # any value: a rotation only for |z| ~ 0 with w = 1
    return msg


def fuzzed_pose(v: tuple[float, ...], stamp: int) -> Any:
    msg = pose_msg([0.0, 0.0, 0.0], stamp)
    msg.pose.position.x, msg.pose.position.y, msg.pose.orientation.z = v
    return msg


def fuzzed_sensor_twist(v: tuple[float, ...], stamp: int) -> Any:
    return sensor_twist_msg(list(v), [0.01, 0.01, 0.01], stamp)


def fuzzed_command(v: tuple[float, ...], stamp: int) -> Any:
    return joint_state_msg(["stern_port", "stern_starboard", "bow"], list(v), stamp)


def all_finite(msg: Any) -> bool:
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


def plausible(*values: float) -> bool:
    """Finite and within the checks' plausible magnitude (dp_hil.ros.checks.MAX_ABS)."""
    return all(math.isfinite(v) and abs(v) <= MAX_ABS for v in values)
