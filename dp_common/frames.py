"""Frames and angle helpers shared by every core (NED earth frame, FRD body frame).

The paper's J(psi) in eq (12)-(13) is the rotation R(psi) of eq (3).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray

# d R(psi) / d psi = R(psi) @ S, with S the 3-DOF skew generator about z.
S_YAW: FloatArray = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def wrap_angle(angle: float) -> float:
    """Wrap an angle [rad] to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def rotation(psi: float) -> FloatArray:
    """Rotation body FRD -> earth NED, eq (3). Shape (3, 3); psi in rad, clockwise from north."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pose_error(eta: ArrayLike, eta_d: ArrayLike) -> FloatArray:
    """z1 = eta - eta_d with the heading component wrapped to [-pi, pi). Shape (3,), [m, m, rad]."""
    z1: FloatArray = np.asarray(eta, dtype=float) - np.asarray(eta_d, dtype=float)
    z1[2] = wrap_angle(float(z1[2]))
    return z1


def yaw_to_quaternion(psi: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation psi [rad] about z."""
    half = 0.5 * psi
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] in [-pi, pi] of a quaternion (x, y, z, w); roll and pitch are ignored."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
