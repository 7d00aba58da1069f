"""Thruster geometry, the thrust matrix B of eq (4), and per-thruster saturation of eq (22)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.validation import one_of

AXES = ("surge", "sway")


@dataclass(frozen=True)
class Thruster:
    """One fixed thruster. Position (x, y) [m] relative to the CG in body FRD (y starboard).

    axis: 'surge' (force along body x, e.g. a main propeller) or 'sway' (a tunnel thruster).
    max_thrust_N: |T| limit [N] of the physical device; math.inf means unlimited.
    """

    name: str
    x: float
    y: float
    axis: str
    max_thrust_N: float = math.inf

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("thruster name must not be empty")
        one_of(f"thruster {self.name!r} axis", self.axis, AXES)
        for field_name in ("x", "y"):
            if not math.isfinite(getattr(self, field_name)):
                raise ValueError(f"thruster {self.name!r} {field_name} must be finite")
        if not self.max_thrust_N > 0.0:
            raise ValueError(
                f"thruster {self.name!r} max_thrust_N must be > 0 (inf = unlimited), "
                f"got {self.max_thrust_N!r}"
            )

    def column(self) -> FloatArray:
        """Generalized force (X, Y, N) per newton of thrust: N = x*Fy - y*Fx."""
        if self.axis == "surge":
            return np.array([1.0, 0.0, -self.y])
        return np.array([0.0, 1.0, self.x])


# CyberShip II (MSS initCS2.m): stern propellers at lx = -0.54, ly = -/+0.075, bow tunnel at 0.465.
CS2_THRUSTERS: tuple[Thruster, ...] = (
    Thruster("stern_port", -0.54, -0.075, "surge"),
    Thruster("stern_starboard", -0.54, 0.075, "surge"),
    Thruster("bow", 0.465, 0.0, "sway"),
)


def thrust_matrix(thrusters: tuple[Thruster, ...]) -> FloatArray:
    """B of eq (4), shape (3, n): tau = B u for thruster forces u [N].

    For CS2 this gives [[1, 1, 0], [0, 0, 1], [|ly1|, -|ly2|, |lx3|]], the paper's B.
    """
    return np.column_stack([t.column() for t in thrusters])


def thrust_limits(thrusters: tuple[Thruster, ...]) -> FloatArray:
    """Per-thruster |T| limits [N], shape (n,); inf where unlimited."""
    return np.array([t.max_thrust_N for t in thrusters], dtype=float)


def saturate(u: ArrayLike, limits: ArrayLike) -> FloatArray:
    """Eq (22): clip each thruster force to +/- its limit. Returns a new array."""
    lim = np.asarray(limits, dtype=float)
    clipped: FloatArray = np.clip(np.asarray(u, dtype=float), -lim, lim)
    return clipped
