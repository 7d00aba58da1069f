"""The control side's reading of standard ROS sensor messages (a real vessel's drivers): a GNSS
fix (sensor_msgs/NavSatFix) paired with a heading source (sensor_msgs/Imu), or an odometry
(nav_msgs/Odometry), turned into the observer's position/heading sample in the datum's local
frame with the std each message states. The NMEA 0183 reading is dp_observer/nmea_input.py.

Frames, as ROS drivers give them (REP-103, REP-145): the Imu's orientation is its body (FLU) in
ENU, so the paper's heading is psi = pi/2 - yaw; an Imu whose frame_id ends in `_frd` states its
orientation in NED already. An Odometry whose frame_id ends in `_ned` (dp_hil's own world_ned) is
taken as it is, any other (`odom`, `map`) as ENU. Refused and counted, never a number for the
estimator: a fix with no fix status or a non-finite position (`no_fix`, `malformed`), a heading
that is no rotation about z or says it has no data (`bad_heading`), a position jump or a frozen
receiver (`jump`, `frozen`: the checks of the NMEA path, dp_observer.nmea_input.FixGate).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from dp_common.frames import quaternion_to_yaw
from dp_common.gnss import Datum
from dp_observer.nmea_input import COUNTS, Checks, FixGate

Std = tuple[float, float, float]
Eta = tuple[float, float, float]
NAVSAT_NO_FIX = -1  # sensor_msgs/NavSatStatus STATUS_NO_FIX
COVARIANCE_UNKNOWN = 0  # NavSatFix COVARIANCE_TYPE_UNKNOWN


def enu_yaw_to_heading(yaw: float) -> float:
    """An ENU yaw (counter-clockwise from east) as the paper's heading (clockwise from north)."""
    return math.remainder(0.5 * math.pi - yaw, 2.0 * math.pi)


@dataclass(frozen=True)
class Heading:
    """One heading measurement [rad] with its std, stamped [ns]."""

    stamp: int
    psi: float
    std: float


WAIT_FIXES = 2  # a fix waits for its heading while at most this many newer fixes came


@dataclass
class RosSensors:
    """NavSatFix + Imu (or Odometry) in, (stamp, eta or None, std) samples out."""

    datum: Datum
    checks: Checks = field(default_factory=Checks)
    heading_std_rad: float = math.radians(0.1)  # an Imu that states no orientation covariance
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTS, 0))
    _headings: list[Heading] = field(default_factory=list)
    # the fixes waiting for their heading (stamp, (north, east, std) or None: no fix), in order
    _pending: list[tuple[int, tuple[float, float, float] | None]] = field(default_factory=list)
    _gate: FixGate | None = None

    def __post_init__(self) -> None:
        self._gate = FixGate(self.checks, self.counts)

    # --- NavSatFix + Imu --------------------------------------------------------------------
    def fix(
        self,
        stamp: int,
        status: int,
        lat: float,
        lon: float,
        covariance: Sequence[float],
        covariance_type: int,
    ) -> list[tuple[int, Eta | None, Std]]:
        """A NavSatFix; the samples now complete, in stamp order (one waiting for its heading
        goes with the latest heading before it once more than WAIT_FIXES newer fixes came)."""
        if status <= NAVSAT_NO_FIX:
            self.counts["no_fix"] += 1
            self._pending.append((stamp, None))
        elif not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90.0):
            self.counts["malformed"] += 1
            self._pending.append((stamp, None))
        else:
            north, east = self.datum.local(lat, lon)
            std = self.checks.default_std_m
            if covariance_type != COVARIANCE_UNKNOWN and len(covariance) >= 5:
                variance = max(float(covariance[0]), float(covariance[4]))
                std = math.sqrt(variance) if math.isfinite(variance) and variance > 0 else std
            assert self._gate is not None
            fine = self._gate.passes(stamp * 1e-9, north, east, std)
            self._pending.append((stamp, (north, east, std) if fine else None))
        return self._ready()

    def imu(
        self, stamp: int, frame_id: str, q: Sequence[float], covariance: Sequence[float]
    ) -> list[tuple[int, Eta | None, Std]]:
        """An Imu (its orientation the heading); the samples it completes, in stamp order."""
        x, y, z, w = (float(v) for v in q)
        no_data = len(covariance) > 0 and covariance[0] == -1.0
        tilt = math.hypot(x, y)
        norm = math.sqrt(x * x + y * y + z * z + w * w)
        if no_data or not math.isfinite(norm) or abs(norm - 1.0) > 1e-3 or tilt > 0.1:
            self.counts["bad_heading"] += 1  # no rotation, or no rotation about z (a sea keeps
            # roll and pitch well below the 11 deg this allows)
            return []
        yaw = quaternion_to_yaw(x, y, z, w)
        psi = (
            math.remainder(yaw, 2.0 * math.pi)
            if frame_id.endswith("_frd")
            else (enu_yaw_to_heading(yaw))
        )
        variance = float(covariance[8]) if len(covariance) >= 9 else 0.0
        std = (
            math.sqrt(variance)
            if math.isfinite(variance) and variance > 0
            else (self.heading_std_rad)
        )
        self._headings.append(Heading(stamp, psi, std))
        del self._headings[:-50]
        return self._ready()

    def _ready(self) -> list[tuple[int, Eta | None, Std]]:
        """The waiting samples now complete, oldest first: one without a fix at once, a fix once
        its heading is in (an Imu stamped at or after it: the two topics arrive in either
        order), or once more than WAIT_FIXES newer fixes came without it."""
        out = []
        while self._pending:
            stamp, fix = self._pending[0]
            heading_in = any(h.stamp >= stamp for h in self._headings)
            if fix is not None and not heading_in and len(self._pending) - 1 <= WAIT_FIXES:
                break
            out += self._sample(*self._pending.pop(0))
        return out

    def _sample(
        self, stamp: int, fix: tuple[float, float, float] | None
    ) -> list[tuple[int, Eta | None, Std]]:
        before = [h for h in self._headings if h.stamp <= stamp]
        if fix is None:
            return [(stamp, None, (1.0, 1.0, self.heading_std_rad))]
        if not before:
            self.counts["bad_heading"] += 1  # a fix with no heading yet: no sample
            return [(stamp, None, (1.0, 1.0, self.heading_std_rad))]
        heading = before[-1]
        north, east, std = fix
        self.counts["accepted"] += 1
        return [(stamp, (north, east, heading.psi), (std, std, heading.std))]

    # --- Odometry ---------------------------------------------------------------------------
    def odometry(
        self,
        stamp: int,
        frame_id: str,
        position: tuple[float, float],
        q: Sequence[float],
        covariance: Sequence[float],
    ) -> tuple[int, Eta | None, Std]:
        """An Odometry's pose: one sample (no fix when it is not finite or fails the checks)."""
        x, y = position
        qx, qy, qz, qw = (float(v) for v in q)
        ned = frame_id.endswith("_ned")
        north, east = (x, y) if ned else (y, x)
        yaw = quaternion_to_yaw(qx, qy, qz, qw) if all(map(math.isfinite, q)) else math.nan
        psi = math.remainder(yaw, 2.0 * math.pi) if ned else enu_yaw_to_heading(yaw)
        if not all(map(math.isfinite, (north, east, psi))):
            self.counts["malformed"] += 1
            return stamp, None, (1.0, 1.0, self.heading_std_rad)
        cov = [float(c) for c in covariance] if len(covariance) == 36 else [0.0] * 36
        std_xy = math.sqrt(max(cov[0], cov[7], 0.0)) or self.checks.default_std_m
        std_psi = math.sqrt(max(cov[35], 0.0)) or self.heading_std_rad
        assert self._gate is not None
        if not self._gate.passes(stamp * 1e-9, north, east, std_xy):
            return stamp, None, (1.0, 1.0, self.heading_std_rad)
        self.counts["accepted"] += 1
        return stamp, (north, east, psi), (std_xy, std_xy, std_psi)
