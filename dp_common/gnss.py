"""GNSS shared by the vessel's NMEA output and the control side's NMEA input: the local frame
about a geodetic datum (WGS-84 through pymap3d), and what a receiver's fix quality and HDOP
say of its position error."""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime

import pymap3d

NMEA_PORT = 10110  # NMEA 0183 over UDP, by convention
# a receiver's 1-sigma range error per fix type, from which HDOP = position std / UERE
UERE_M = {4: 0.01, 2: 0.5, 1: 3.0}


@dataclass(frozen=True)
class Datum:
    """Where the local frame's origin is on the WGS-84 ellipsoid (default: Trondheimsfjord,
    the home of CyberShip II)."""

    lat_deg: float = 63.4389
    lon_deg: float = 10.3992
    height_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 < self.lat_deg < 90.0):
            raise ValueError(f"datum latitude must be in (-90, 90) deg, got {self.lat_deg!r}")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"datum longitude must be in [-180, 180] deg, got {self.lon_deg!r}")
        if not math.isfinite(self.height_m):
            raise ValueError(f"datum height must be finite, got {self.height_m!r}")

    def geodetic(self, north: float, east: float) -> tuple[float, float]:
        """(latitude, longitude) [deg] of a point of the local frame (at the datum's height)."""
        lat, lon, _ = pymap3d.ned2geodetic(
            north, east, 0.0, self.lat_deg, self.lon_deg, self.height_m
        )
        return float(lat), float(lon)

    def local(self, lat: float, lon: float) -> tuple[float, float]:
        """(north, east) [m] of a latitude and longitude [deg] in the local frame."""
        n, e, _ = pymap3d.geodetic2ned(
            lat, lon, self.height_m, self.lat_deg, self.lon_deg, self.height_m
        )
        return float(n), float(e)


def fix_quality(position_std_m: float) -> int:
    """GGA's fix quality from the sensor model's position noise: 4 RTK fixed (<= 5 cm), 2
    differential (<= 1 m), 1 autonomous."""
    return 4 if position_std_m <= 0.05 else 2 if position_std_m <= 1.0 else 1


def hdop(position_std_m: float) -> float:
    return max(0.5, min(99.9, position_std_m / UERE_M[fix_quality(position_std_m)]))


def parse_epoch(text: str) -> datetime:
    """An ISO 8601 time (UTC when it names no zone); ValueError naming it otherwise."""
    try:
        t = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise ValueError(f"epoch: {text!r} is not an ISO 8601 time") from None
    return t.replace(tzinfo=UTC) if t.tzinfo is None else t.astimezone(UTC)
