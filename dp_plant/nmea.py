"""NMEA 0183 sentences of the vessel's simulated sensors, ROS-free: what a real vessel's GNSS
receiver, gyrocompass and anemometer send a DP computer.

A position sample (the sensor model's: truth + noise + bias, or a dropout) becomes GGA (fix
quality and HDOP from the sensor model), GST (its position error std), RMC and VTG (speed and
course over ground from the vessel's velocity) and ZDA (date and time); a heading sample HDT
and ROT (the rate gyro); the wind at the vessel MWV (relative to the bow, as an anemometer on
the mast measures it). A dropout is what a receiver sends without a fix: GGA with quality 0 and
empty position fields, RMC with status V, no GST; the gyro keeps going. Positions are in the
local NED frame of the vessel's model [m] and become latitude and longitude about a geodetic
datum (`Datum`: WGS-84 through pymap3d). Every sentence ends in its checksum and CR LF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from dp_common.gnss import Datum, fix_quality, hdop
from dp_common.nmea0183 import checksum, sentence

__all__ = ["checksum", "sentence"]  # the framing, from dp_common.nmea0183

KNOTS_PER_MPS = 3600.0 / 1852.0


def _lat(lat: float) -> list[str]:
    d = int(abs(lat))
    return [f"{d:02d}{(abs(lat) - d) * 60.0:010.7f}", "N" if lat >= 0.0 else "S"]


def _lon(lon: float) -> list[str]:
    d = int(abs(lon))
    return [f"{d:03d}{(abs(lon) - d) * 60.0:010.7f}", "E" if lon >= 0.0 else "W"]


def _time(t: datetime) -> str:
    return f"{t:%H%M%S}.{t.microsecond // 10000:02d}"


@dataclass(frozen=True)
class Talkers:
    gnss: str = "GP"
    gyro: str = "HE"
    wind: str = "WI"


LatLon = tuple[float, float]


def position_sentences(
    t: datetime,
    datum: Datum,
    north: float | None,
    east: float | None,
    std_m: float,
    velocity_ne: tuple[float, float],
    talkers: Talkers = Talkers(),
) -> list[str]:
    """GGA, GST, RMC, VTG, ZDA of one position sample (north None: a dropout, no fix)."""
    where = None if north is None or east is None else datum.geodetic(north, east)
    return [
        *fix_sentences(t, datum, where, std_m, talkers),
        *motion_sentences(t, where, std_m, velocity_ne, talkers),
    ]


def fix_sentences(
    t: datetime, datum: Datum, where: LatLon | None, std_m: float, talkers: Talkers = Talkers()
) -> list[str]:
    """GGA and GST of a position (latitude, longitude) [deg]; None: GGA without a fix. What
    needs no motion, so it may go before the vessel's velocity is known."""
    g, hms = talkers.gnss, _time(t)
    if where is None:
        return [sentence(g, "GGA", [hms, "", "", "", "", "0", "00", "", "", "M", "", "M", "", ""])]
    quality = fix_quality(std_m)
    std = f"{std_m:.4f}"
    gga = [hms, *_where(where), str(quality), "12", f"{hdop(std_m):.1f}"]
    return [
        sentence(g, "GGA", [*gga, f"{datum.height_m:.3f}", "M", "0.0", "M", "", ""]),
        sentence(g, "GST", [hms, std, std, std, "0.0", std, std, ""]),
    ]


def motion_sentences(
    t: datetime,
    where: LatLon | None,
    std_m: float,
    velocity_ne: tuple[float, float],
    talkers: Talkers = Talkers(),
) -> list[str]:
    """RMC, VTG (speed and course over ground) and ZDA (date and time) of a position sample
    (where None: RMC void, VTG empty)."""
    g, hms, date = talkers.gnss, _time(t), f"{t:%d%m%y}"
    zda = sentence(g, "ZDA", [hms, f"{t:%d}", f"{t:%m}", f"{t:%Y}", "00", "00"])
    if where is None:
        return [
            sentence(g, "RMC", [hms, "V", "", "", "", "", "", "", date, "", "", "N"]),
            sentence(g, "VTG", ["", "T", "", "M", "", "N", "", "K", "N"]),
            zda,
        ]
    quality = fix_quality(std_m)
    speed = math.hypot(*velocity_ne)
    course = f"{math.degrees(math.atan2(velocity_ne[1], velocity_ne[0])) % 360.0:.2f}"
    knots = f"{speed * KNOTS_PER_MPS:.3f}"
    mode = "R" if quality == 4 else "D" if quality == 2 else "A"
    return [
        sentence(g, "RMC", [hms, "A", *_where(where), knots, course, date, "", "", mode]),
        sentence(g, "VTG", [course, "T", "", "M", knots, "N", f"{speed * 3.6:.3f}", "K", mode]),
        zda,
    ]


def _where(where: LatLon) -> list[str]:
    return [*_lat(where[0]), *_lon(where[1])]


def heading_sentences(
    heading_rad: float, rate_rad_s: float, talkers: Talkers = Talkers()
) -> list[str]:
    """HDT (true heading [deg]) and ROT (rate of turn [deg/min], positive to starboard)."""
    return [hdt_sentence(heading_rad, talkers), rot_sentence(rate_rad_s, talkers)]


def hdt_sentence(heading_rad: float, talkers: Talkers = Talkers()) -> str:
    return sentence(talkers.gyro, "HDT", [f"{math.degrees(heading_rad) % 360.0:.2f}", "T"])


def rot_sentence(rate_rad_s: float, talkers: Talkers = Talkers()) -> str:
    return sentence(talkers.gyro, "ROT", [f"{math.degrees(rate_rad_s) * 60.0:.2f}", "A"])


def wind_sentence(
    wind_speed: float,
    wind_towards_rad: float,
    vessel_velocity_ne: tuple[float, float],
    heading_rad: float,
    talkers: Talkers = Talkers(),
) -> str:
    """MWV, relative: the apparent wind (the true wind less the vessel's velocity) by the angle
    it comes from, clockwise from the bow [deg], and its speed [m/s]."""
    air_n = wind_speed * math.cos(wind_towards_rad) - vessel_velocity_ne[0]
    air_e = wind_speed * math.sin(wind_towards_rad) - vessel_velocity_ne[1]
    source = math.degrees(math.atan2(-air_e, -air_n))
    angle = (source - math.degrees(heading_rad)) % 360.0
    return sentence(
        talkers.wind, "MWV", [f"{angle:.1f}", "R", f"{math.hypot(air_n, air_e):.2f}", "M", "A"]
    )


WALL_CLOCK_NS = 10**18  # stamps from here on (2001-09-09) are a wall clock's: UTC already


def utc(epoch: datetime, stamp_ns: int) -> datetime:
    """The UTC time of a sample stamp [ns]: a wall clock's stamp (realtime: ROS time) is that
    time itself; a simulated time (lockstep: from 0) counts from epoch."""
    if stamp_ns >= WALL_CLOCK_NS:
        return datetime.fromtimestamp(0, UTC) + timedelta(microseconds=stamp_ns // 1000)
    return epoch + timedelta(microseconds=stamp_ns // 1000)
