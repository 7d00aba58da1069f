"""Property-based fuzzing (hypothesis) of the input checks (dp_hil.ros.checks): a message passes
exactly when it is finite, within the plausible magnitude and (a pose) a rotation."""

from __future__ import annotations

import math

from hypothesis import given

from dp_hil.ros.checks import QUATERNION_TOLERANCE, problem
from dp_hil.ros.conversions import (
    pose_msg,
    twist_msg,
    wrench_msg,
)
from test.fuzz_inputs import (
    VALUES,
    plausible,
)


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
    assert (problem(msg, 0, 0.0) is None) == (plausible(x, y) and rotation)


@given(u=VALUES, v=VALUES, r=VALUES)
def test_a_twist_or_a_wrench_passes_exactly_when_it_is_finite(u: float, v: float, r: float) -> None:
    ok = plausible(u, v, r)
    assert (problem(twist_msg([u, v, r], 0), 0, 0.0) is None) == ok
    assert (problem(wrench_msg([u, v, r], 0), 0, 0.0) is None) == ok
