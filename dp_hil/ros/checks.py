"""What every node checks on every input message before it reaches a core: the stamp (a valid
time, within a window of the node's clock), the frame id, and the values (finite; a unit
quaternion). `problem(msg, ...)` returns the reason a message is rejected, or None.

The window compares the header stamp with the node's clock (sim time in lockstep, wall time in
realtime): a message older than the window is stale, one further ahead than it is from the
future; 0 switches the check off (e.g. to feed recorded messages to a node). An empty frame id
stands for the topic's frame (what `ros2 topic pub` sends by default).

`header_problem` (stamp, frame) and `value_problem` (the values) apart: a sample whose header is
right but whose values are not still marks its slot in time (the observer takes it as a sample
without a fix, i.e. dead reckoning), one with a wrong stamp does not.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from dp_hil.ros.conversions import BODY_FRAME, NO_DATA, WORLD_FRAME

QUATERNION_TOLERANCE = 0.01  # | |q| - 1 | above this is not an orientation
MAX_ABS = 1e9  # a position [m], velocity or force beyond this is not a measurement of a ship
DEFAULT_WINDOW_S = 2.0


def _finite(*values: float) -> bool:
    """Finite and of a magnitude a ship's state or load can have (MAX_ABS)."""
    return all(math.isfinite(v) and abs(v) <= MAX_ABS for v in values)


def _pose(p: Any) -> str | None:
    if not _finite(p.position.x, p.position.y, p.position.z):
        return "non-finite or absurd position"
    q = p.orientation
    if not _finite(q.x, q.y, q.z, q.w):
        return "non-finite orientation"
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        return f"orientation quaternion of norm {norm:.3g}, not a rotation"
    return None


def _twist(t: Any) -> str | None:
    if not _finite(t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z):
        return "non-finite or absurd velocity"
    return None


def _values(msg: Any) -> str | None:
    if isinstance(msg, PoseStamped):
        return _pose(msg.pose)
    if isinstance(msg, PoseWithCovarianceStamped):
        if msg.pose.covariance[0] == NO_DATA:
            return None  # a sample without a fix (REP 145): nothing to check
        return _pose(msg.pose.pose) or (
            None if _finite(*msg.pose.covariance) else "non-finite covariance"
        )
    if isinstance(msg, TwistStamped):
        return _twist(msg.twist)
    if isinstance(msg, TwistWithCovarianceStamped):
        if msg.twist.covariance[0] == NO_DATA:
            return None
        return _twist(msg.twist.twist)
    if isinstance(msg, WrenchStamped):
        w = msg.wrench
        ok = _finite(w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
        return None if ok else "non-finite or absurd wrench"
    if isinstance(msg, JointState):
        if len(msg.effort) != len(msg.name):
            return f"{len(msg.name)} names but {len(msg.effort)} effort values"
        return None if _finite(*msg.effort) else "non-finite or absurd effort"
    return None


_FRAMES = {
    PoseStamped: WORLD_FRAME,
    PoseWithCovarianceStamped: WORLD_FRAME,
    TwistStamped: BODY_FRAME,
    TwistWithCovarianceStamped: BODY_FRAME,
    WrenchStamped: BODY_FRAME,
}


def problem(msg: Any, now_ns: int, window_s: float) -> str | None:
    """Why msg must not reach a core, or None. now_ns: the node's clock [ns]."""
    return header_problem(msg, now_ns, window_s) or value_problem(msg)


def value_problem(msg: Any) -> str | None:
    """Why the values of msg are not a ship's (non-finite, absurd, not a rotation), or None."""
    if isinstance(msg, Clock | DiagnosticArray):
        return None
    return _values(msg)


def header_problem(msg: Any, now_ns: int, window_s: float) -> str | None:
    """Why the stamp or the frame of msg is wrong, or None. now_ns: the node's clock [ns]."""
    if isinstance(msg, Clock | DiagnosticArray):
        return None
    header = getattr(msg, "header", None)
    if header is not None:
        stamp = header.stamp
        if stamp.sec < 0 or not 0 <= stamp.nanosec < 1_000_000_000:
            return f"invalid stamp ({stamp.sec} s, {stamp.nanosec} ns)"
        frame = _FRAMES.get(type(msg))
        if frame is not None and header.frame_id not in ("", frame):
            return f"frame_id {header.frame_id!r}, expected {frame!r}"
        if window_s > 0.0:
            age = (now_ns - (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9
            where = f"the node's clock (window {window_s:g} s)"
            if age > window_s:
                return f"stale: stamped {age:.3f} s before {where}"
            if -age > window_s:
                return f"stamped {-age:.3f} s in the future of {where}"
    return None
