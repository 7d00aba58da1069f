"""The vessel's NMEA 0183 sentences (dp_plant/nmea.py), read back by pynmea2 (an independent
parser): checksums, talkers, the fix and its quality, the geodesy about the datum, course and
speed, heading and rate of turn, the relative wind, and a dropout as a receiver sends it."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import pynmea2
import pytest

from dp_common.gnss import Datum, parse_epoch
from dp_plant.nmea import (
    checksum,
    heading_sentences,
    position_sentences,
    sentence,
    utc,
    wind_sentence,
)

T = datetime(2026, 12, 22, 10, 30, 15, 250000, tzinfo=UTC)
DATUM = Datum(63.4389, 10.3992)


def parsed(text: str) -> pynmea2.NMEASentence:
    assert text.endswith("\r\n") and text.startswith("$")
    return pynmea2.parse(text.strip(), check=True)  # check: the checksum must hold


def test_the_checksum_is_the_xor_between_dollar_and_star() -> None:
    assert checksum("GPGLL,4916.45,N,12311.12,W,225444,A") == "31"  # NMEA 0183's own example
    assert (
        sentence("HE", "HDT", ["274.07", "T"])
        == "$HEHDT,274.07,T*" + checksum("HEHDT,274.07,T") + "\r\n"
    )


def test_a_fix_is_the_local_position_about_the_datum_within_the_rounding() -> None:
    gga, gst, rmc, vtg, zda = (
        parsed(s) for s in position_sentences(T, DATUM, 120.0, -35.0, 0.02, (1.0, 1.0))
    )
    assert (gga.talker, gga.sentence_type, gst.sentence_type) == ("GP", "GGA", "GST")
    assert gga.gps_qual == 4 and float(gga.horizontal_dil) == pytest.approx(2.0)  # RTK, 2 cm
    n, e = DATUM.local(gga.latitude, gga.longitude)
    assert n == pytest.approx(120.0, abs=1e-3) and e == pytest.approx(-35.0, abs=1e-3)
    assert (rmc.latitude, rmc.longitude) == (gga.latitude, gga.longitude) and rmc.status == "A"
    assert float(rmc.spd_over_grnd) == pytest.approx(math.sqrt(2.0) * 3600 / 1852, abs=1e-3)
    assert float(rmc.true_course) == pytest.approx(45.0) == float(vtg.true_track)
    assert float(vtg.spd_over_grnd_kmph) == pytest.approx(math.sqrt(2.0) * 3.6, abs=1e-3)
    assert float(gst.std_dev_latitude) == 0.02 == float(gst.std_dev_longitude)
    assert gga.timestamp.isoformat() == "10:30:15.250000+00:00" and rmc.datestamp.isoformat() == (
        "2026-12-22"
    )
    assert (int(zda.day), int(zda.month), int(zda.year)) == (22, 12, 2026)


def test_fix_quality_and_hdop_follow_the_sensor_model() -> None:
    def gga(std: float) -> pynmea2.NMEASentence:
        return parsed(position_sentences(T, DATUM, 0.0, 0.0, std, (0.0, 0.0))[0])

    assert [gga(s).gps_qual for s in (0.01, 0.5, 5.0)] == [4, 2, 1]
    assert float(gga(5.0).horizontal_dil) == pytest.approx(5.0 / 3.0, abs=0.05)


def test_a_dropout_is_a_fix_of_quality_0_and_a_void_rmc() -> None:
    out = [parsed(s) for s in position_sentences(T, DATUM, None, None, 0.02, (0.0, 0.0))]
    assert [s.sentence_type for s in out] == ["GGA", "RMC", "VTG", "ZDA"]  # no GST
    gga, rmc = out[0], out[1]
    assert gga.gps_qual == 0 and gga.lat == "" and rmc.status == "V"


def test_heading_and_rate_of_turn() -> None:
    hdt, rot = (parsed(s) for s in heading_sentences(math.radians(-30.0), math.radians(0.5)))
    assert (hdt.talker, float(hdt.heading)) == ("HE", 330.0)
    assert float(rot.rate_of_turn) == pytest.approx(30.0)  # deg/min, to starboard


def test_the_anemometer_measures_the_apparent_wind_relative_to_the_bow() -> None:
    # a 10 m/s wind from the north (towards south) on a vessel heading east at rest: from port
    mwv = parsed(wind_sentence(10.0, math.pi, (0.0, 0.0), math.pi / 2))
    assert (float(mwv.wind_angle), mwv.reference, float(mwv.wind_speed)) == (270.0, "R", 10.0)
    # the same vessel making 2 m/s east meets 2 m/s of head wind on top
    mwv = parsed(wind_sentence(10.0, math.pi, (0.0, 2.0), math.pi / 2))
    assert float(mwv.wind_speed) == pytest.approx(math.hypot(10.0, 2.0), abs=0.01)
    assert float(mwv.wind_angle) == pytest.approx(270.0 + math.degrees(math.atan2(2, 10)), abs=0.1)


def test_epoch_and_bad_datums_are_refused_by_name() -> None:
    assert parse_epoch("2026-12-22T10:00:00Z") == datetime(2026, 12, 22, 10, tzinfo=UTC)
    assert utc(parse_epoch("2026-12-22T10:00:00"), 1_500_000_000).second == 1
    with pytest.raises(ValueError, match="not an ISO 8601 time"):
        parse_epoch("yesterday")
    with pytest.raises(ValueError, match="datum latitude"):
        Datum(91.0, 0.0)
