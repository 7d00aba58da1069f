"""Thrusters: their kinds and limits, the thrust matrix B of eq (4) at the thrusters' angles, the
extended thrust configuration (an azimuth as an (Fx, Fy) pair), per-thruster saturation (eq 22).

Angles are in body FRD, in radians, measured from forward (x) towards starboard (y): the
direction of a thruster's positive thrust. A thruster at (x, y) pushing with T along angle a
gives the hull X = T cos a, Y = T sin a, N = x Y - y X (Fossen 2021, eq 11.39: the columns
[cos a, sin a, x sin a - y cos a]).

Kinds:
- fixed: a propeller on a fixed line at `angle` (a main propeller: 0), ahead limit
  max_thrust_N and astern limit max_astern_N (a propeller gives less astern);
- tunnel: a tunnel thruster, a fixed athwartships line (angle pi/2 unless given), usually the
  same limit both ways;
- azimuth: rotatable; `angle` is where it starts; angle_range (min, max) or free all round;
  slew_rate [rad/s]; forbidden sectors (from, to) its angle must not be in (the jet would hit
  the hull or another thruster).
Dynamics (the plant's, `dp_plant.thruster_dynamics`): the delivered thrust follows the command
with a first-order time constant and a rate limit, an azimuth slews at its slew rate.
'surge' and 'sway' are CyberShip II's spelling of a fixed thruster at 0 and a tunnel at pi/2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike

from dp_common.arrays import FloatArray
from dp_common.validation import one_of


class Kind(StrEnum):
    FIXED = "fixed"
    TUNNEL = "tunnel"
    AZIMUTH = "azimuth"


# CyberShip II's axes (the scenario key `axis`): a kind and its line
LEGACY_AXES: dict[str, tuple[Kind, float]] = {
    "surge": (Kind.FIXED, 0.0),
    "sway": (Kind.TUNNEL, math.pi / 2.0),
}
KINDS = (*(str(k) for k in Kind), *LEGACY_AXES)
DEFAULT_ANGLE = {Kind.FIXED: 0.0, Kind.TUNNEL: math.pi / 2.0, Kind.AZIMUTH: 0.0}
ROUND_S = 1e-15  # |cos| or |sin| below this is 0 (cos(pi/2) = 6e-17: the tunnel's column exact)


def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def in_sector(angle: float, sector: tuple[float, float]) -> bool:
    """Is angle in the sector from sector[0] clockwise (increasing) to sector[1]?"""
    start, end = sector
    return wrap(angle - start) % (2.0 * math.pi) <= wrap(end - start) % (2.0 * math.pi)


@dataclass(frozen=True)
class Thruster:
    """One thruster at (x, y) [m] from the origin of the vessel's M and D, body FRD (y starboard).

    kind: fixed, tunnel or azimuth ('surge' / 'sway': fixed at 0 / tunnel at pi/2).
    max_thrust_N: ahead limit [N] (math.inf: unlimited); max_astern_N: astern limit [N] (None:
    the same as ahead; 0: ahead only). angle [rad]: the line of a fixed or tunnel thruster, the
    starting angle of an azimuth (None: the kind's default). Azimuth only: angle_range
    (min, max) [rad] or None (free), slew_rate [rad/s], forbidden sectors ((from, to), ...) [rad].
    time_constant_s: first-order response of the delivered thrust (0: at once);
    rate_limit_N_s: the delivered thrust's largest rate of change (inf: none).
    """

    name: str
    x: float
    y: float
    kind: str = Kind.FIXED
    max_thrust_N: float = math.inf
    angle: float | None = None
    max_astern_N: float | None = None
    angle_range: tuple[float, float] | None = None
    slew_rate: float = math.inf
    forbidden: tuple[tuple[float, float], ...] = ()
    time_constant_s: float = 0.0
    rate_limit_N_s: float = math.inf

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("thruster name must not be empty")
        what = f"thruster {self.name!r}"
        one_of(f"{what} kind", self.kind, KINDS)
        kind, line = LEGACY_AXES[self.kind] if self.kind in LEGACY_AXES else (Kind(self.kind), None)
        object.__setattr__(self, "kind", kind)
        angle = self.angle if self.angle is not None else line
        object.__setattr__(self, "angle", DEFAULT_ANGLE[kind] if angle is None else float(angle))
        for field_name in ("x", "y", "angle"):
            if not math.isfinite(getattr(self, field_name)):
                raise ValueError(f"{what} {field_name} must be finite")
        if not self.max_thrust_N > 0.0:
            raise ValueError(
                f"{what} max_thrust_N must be > 0 (inf = unlimited), got {self.max_thrust_N!r}"
            )
        astern = self.max_thrust_N if self.max_astern_N is None else self.max_astern_N
        if not astern >= 0.0:
            raise ValueError(f"{what} max_astern_N must be >= 0 (0: ahead only), got {astern!r}")
        object.__setattr__(self, "max_astern_N", float(astern))
        if not self.time_constant_s >= 0.0 or not math.isfinite(self.time_constant_s):
            raise ValueError(
                f"{what} time_constant_s must be >= 0 and finite, got {self.time_constant_s!r}"
            )
        if not self.rate_limit_N_s > 0.0:
            raise ValueError(
                f"{what} rate_limit_N_s must be > 0 (inf = none), got {self.rate_limit_N_s!r}"
            )
        self._check_azimuth(what)

    def _check_azimuth(self, what: str) -> None:
        if self.kind != Kind.AZIMUTH:
            extras = {
                "angle_range": self.angle_range is not None,
                "slew_rate": self.slew_rate != math.inf,
                "forbidden": bool(self.forbidden),
            }
            for key, given in extras.items():
                if given:
                    raise ValueError(f"{what}: {key} is for an azimuth, not a {self.kind} thruster")
            return
        if not self.slew_rate > 0.0:
            raise ValueError(
                f"{what} slew_rate must be > 0 rad/s (inf = instant), got {self.slew_rate!r}"
            )
        angle = float(self.angle or 0.0)
        if self.angle_range is not None:
            low, high = (float(a) for a in self.angle_range)
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"{what} angle_range must be (min, max) with min < max, got "
                                 f"{self.angle_range!r}")  # fmt: skip
            if not low <= angle <= high:
                raise ValueError(f"{what} angle {angle!r} is outside its angle_range {low, high}")
            object.__setattr__(self, "angle_range", (low, high))
        sectors = tuple((float(a), float(b)) for a, b in self.forbidden)
        for i, sector in enumerate(sectors):
            if not all(math.isfinite(a) for a in sector):
                raise ValueError(f"{what} forbidden sector {i}: not finite, got {sector!r}")
            if in_sector(angle, sector):
                raise ValueError(f"{what} angle {angle!r} is in its forbidden sector {sector}")
            for j, other in enumerate(sectors[:i]):
                if in_sector(sector[0], other) or in_sector(other[0], sector):
                    raise ValueError(f"{what} forbidden sectors {j} and {i} overlap: {other}, "
                                     f"{sector} (make them one)")  # fmt: skip
        object.__setattr__(self, "forbidden", sectors)

    @property
    def astern_N(self) -> float:
        return float(self.max_astern_N if self.max_astern_N is not None else self.max_thrust_N)

    @property
    def line(self) -> float:
        return float(self.angle if self.angle is not None else 0.0)

    @property
    def rotates(self) -> bool:
        return self.kind == Kind.AZIMUTH

    def column(self, angle: float | None = None) -> FloatArray:
        """Generalized force (X, Y, N) per newton of thrust along angle (default: its own)."""
        a = self.line if angle is None else angle
        c, s = math.cos(a), math.sin(a)
        c = 0.0 if abs(c) < ROUND_S else c
        s = 0.0 if abs(s) < ROUND_S else s
        return np.array([c, s, self.x * s - self.y * c])

    def allowed(self, angle: float) -> bool:
        """May this azimuth point at angle (its range, its forbidden sectors)?"""
        if self.angle_range is not None and not (
            self.angle_range[0] <= angle <= self.angle_range[1]
        ):
            return False
        return not any(in_sector(angle, s) for s in self.forbidden)


# CyberShip II (MSS initCS2.m): stern propellers at lx = -0.54, ly = -/+0.075, bow tunnel at 0.465.
CS2_THRUSTERS: tuple[Thruster, ...] = (
    Thruster("stern_port", -0.54, -0.075, "surge"),
    Thruster("stern_starboard", -0.54, 0.075, "surge"),
    Thruster("bow", 0.465, 0.0, "sway"),
)


def thrust_matrix(thrusters: Sequence[Thruster], angles: ArrayLike | None = None) -> FloatArray:
    """B of eq (4), shape (3, n): tau = B u for thruster forces u [N] along the thrusters'
    angles (default: their own lines; an azimuth's at `angles`).

    For CS2 this gives [[1, 1, 0], [0, 0, 1], [|ly1|, -|ly2|, |lx3|]], the paper's B.
    """
    if angles is None:
        return np.column_stack([t.column() for t in thrusters])
    at = np.asarray(angles, dtype=float)
    return np.column_stack([t.column(float(a)) for t, a in zip(thrusters, at, strict=True)])


def extended_matrix(thrusters: Sequence[Thruster]) -> FloatArray:
    """The extended thrust configuration (Fossen 2021, eq 11.50), shape (3, n + n_azimuth): a
    fixed or tunnel thruster one column along its line, an azimuth two, [1, 0, -y] for its Fx
    and [0, 1, x] for its Fy, so tau = B_e f is linear in f whatever the azimuths' angles."""
    columns: list[FloatArray] = []
    for t in thrusters:
        if t.rotates:
            columns += [np.array([1.0, 0.0, -t.y]), np.array([0.0, 1.0, t.x])]
        else:
            columns.append(t.column())
    return np.column_stack(columns)


def configuration_rank(thrusters: Sequence[Thruster]) -> int:
    """The rank of the extended configuration: 3 when the layout can give surge, sway and yaw."""
    return int(np.linalg.matrix_rank(extended_matrix(thrusters)))


def thrust_limits(thrusters: Sequence[Thruster]) -> FloatArray:
    """Per-thruster ahead limits [N], shape (n,); inf where unlimited."""
    return np.array([t.max_thrust_N for t in thrusters], dtype=float)


def astern_limits(thrusters: Sequence[Thruster]) -> FloatArray:
    """Per-thruster astern limits [N] (>= 0), shape (n,)."""
    return np.array([t.astern_N for t in thrusters], dtype=float)


def symmetric(thrusters: Sequence[Thruster]) -> bool:
    """Does every thruster have the same limit ahead and astern (eq 22's +/- box)?"""
    return all(t.astern_N == t.max_thrust_N for t in thrusters)


def saturate(u: ArrayLike, limits: ArrayLike, astern: ArrayLike | None = None) -> FloatArray:
    """Eq (22): clip each thruster force to [-astern, +limit] (astern None: +/- limit)."""
    lim = np.asarray(limits, dtype=float)
    low = -lim if astern is None else -np.asarray(astern, dtype=float)
    clipped: FloatArray = np.minimum(np.maximum(np.asarray(u, dtype=float), low), lim)
    return clipped  # np.clip's result (NaN stays NaN) at a third of its call's cost
