"""The control side's reading of ROS drivers' messages (dp_observer/sensor_input.py): the ENU of
ROS against the paper's NED, the pairing of a fix with its heading, and every bad input refused
and counted as a sample without a fix; and the NMEA reading's UTC, from which the input node
recovers the sample's stamp."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta

import pytest

from dp_common.frames import yaw_to_quaternion
from dp_common.gnss import Datum
from dp_observer.nmea_input import NmeaInput
from dp_observer.sensor_input import RosSensors, enu_yaw_to_heading
from dp_plant.nmea import fix_sentences, hdt_sentence, heading_sentences, position_sentences

DATUM = Datum()
KNOWN = 2  # NavSatFix COVARIANCE_TYPE_DIAGONAL_KNOWN


def enu(psi: float) -> tuple[float, float, float, float]:
    """The Imu orientation (ENU) of a vessel heading psi (NED)."""
    return yaw_to_quaternion(math.remainder(0.5 * math.pi - psi, 2 * math.pi))


def fix_at(sensors: RosSensors, stamp: int, north: float, east: float) -> list:
    lat, lon = DATUM.geodetic(north, east)
    return sensors.fix(stamp, 0, lat, lon, [0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.16], KNOWN)


def test_enu_yaw_is_the_heading_measured_the_other_way_from_the_other_axis() -> None:
    assert enu_yaw_to_heading(0.0) == pytest.approx(0.5 * math.pi)  # facing east
    assert enu_yaw_to_heading(0.5 * math.pi) == pytest.approx(0.0)  # facing north
    assert enu_yaw_to_heading(math.pi) == pytest.approx(-0.5 * math.pi)  # facing west


def test_a_fix_waits_for_its_heading_and_goes_with_it() -> None:
    s = RosSensors(DATUM)
    assert fix_at(s, 100, 10.0, -5.0) == []  # its heading has not come yet
    [(stamp, eta, std)] = s.imu(100, "imu_link", enu(0.4), [0.0] * 8 + [1e-4])
    assert stamp == 100 and eta is not None
    assert eta == pytest.approx((10.0, -5.0, 0.4), abs=1e-8)
    assert std == pytest.approx((0.2, 0.2, 0.01))
    s.imu(200, "imu_link", enu(0.5), [0.0] * 9)  # a heading first: the fix takes it at once
    [(_, eta, std)] = fix_at(s, 200, 10.1, -5.0)
    assert eta is not None and eta[2] == pytest.approx(0.5)
    assert std[2] == pytest.approx(math.radians(0.1))  # no covariance stated: the default


def test_an_frd_imu_states_its_heading_in_ned() -> None:
    s = RosSensors(DATUM)
    s.imu(0, "imu_frd", yaw_to_quaternion(0.4), [0.0] * 9)
    [(_, eta, _)] = fix_at(s, 0, 0.0, 0.0)
    assert eta is not None and eta[2] == pytest.approx(0.4)


def test_bad_drivers_input_is_a_sample_without_a_fix_and_counted() -> None:
    s = RosSensors(DATUM)
    s.imu(0, "imu_link", enu(0.0), [0.0] * 9)
    assert fix_at(s, 0, 0.0, 0.0)[0][1] is not None
    [(_, eta, _)] = s.fix(10, -1, 0.0, 0.0, [0.0] * 9, 0)  # STATUS_NO_FIX
    assert eta is None and s.counts["no_fix"] == 1
    [(_, eta, _)] = s.fix(20, 0, math.nan, 0.0, [0.0] * 9, 0)
    assert eta is None and s.counts["malformed"] == 1
    [(_, eta, _)] = fix_at(s, 30, 500.0, 0.0)  # 500 m in 30 ns
    assert eta is None and s.counts["jump"] == 1
    assert s.imu(40, "imu_link", (0.3, 0.0, 0.0, 0.954), [0.0] * 9) == []  # 35 deg of roll
    assert s.imu(40, "imu_link", (0.0, 0.0, 0.0, 0.0), [0.0] * 9) == []  # no rotation
    assert s.imu(40, "imu_link", enu(0.0), [-1.0] + [0.0] * 8) == []  # "no orientation"
    assert s.counts["bad_heading"] == 3
    assert s.counts["accepted"] == 1


def test_a_fix_without_any_heading_before_it_is_no_sample() -> None:
    s = RosSensors(DATUM)
    assert fix_at(s, 0, 0.0, 0.0) == []
    assert fix_at(s, 10, 0.0, 0.0) == []  # its heading may still come (the topics race)
    assert fix_at(s, 20, 0.0, 0.0) == []
    # a third newer fix (more than WAIT_FIXES) and still none: the first goes without heading
    [(stamp, eta, _)] = fix_at(s, 30, 0.0, 0.0)
    assert stamp == 0 and eta is None and s.counts["bad_heading"] == 1


def test_a_heading_that_comes_after_the_next_fix_still_goes_with_its_own() -> None:
    """NavSatFix and Imu are two topics: under load the Imu of sample k can arrive after the
    fix of k + 1; each fix still takes the heading of its own stamp, and the samples come out
    in stamp order."""
    s = RosSensors(DATUM)
    s.imu(0, "imu_link", enu(0.1), [0.0] * 9)
    assert fix_at(s, 0, 0.0, 0.0)[0][1] is not None
    assert fix_at(s, 10, 1.0, 0.0) == []
    assert fix_at(s, 20, 2.0, 0.0) == []  # before the Imu of 10
    [(t1, eta1, _)] = s.imu(10, "imu_link", enu(0.2), [0.0] * 9)
    [(t2, eta2, _)] = s.imu(20, "imu_link", enu(0.3), [0.0] * 9)
    assert (t1, t2) == (10, 20) and eta1 is not None and eta2 is not None
    assert (eta1[2], eta2[2]) == pytest.approx((0.2, 0.3))


@pytest.mark.parametrize(
    ("frame", "position", "q", "eta"),
    [
        ("world_ned", (3.0, 4.0), yaw_to_quaternion(0.2), (3.0, 4.0, 0.2)),
        ("odom", (4.0, 3.0), enu(0.2), (3.0, 4.0, 0.2)),  # ENU: x east, y north
    ],
)
def test_an_odometry_is_read_in_its_frame(
    frame: str, position: tuple[float, float], q: tuple, eta: tuple
) -> None:
    covariance = [0.0] * 36
    covariance[0] = covariance[7] = 0.25
    stamp, got, std = RosSensors(DATUM).odometry(5, frame, position, q, covariance)
    assert stamp == 5 and got == pytest.approx(eta, abs=1e-12)
    assert std[0] == pytest.approx(0.5) and std[2] == pytest.approx(math.radians(0.1))
    bad = RosSensors(DATUM)
    assert bad.odometry(5, frame, (math.inf, 0.0), q, covariance)[1] is None
    assert bad.counts["malformed"] == 1


def test_an_nmea_sample_carries_the_utc_its_sentences_give() -> None:
    reader = NmeaInput(DATUM)
    t = datetime(2026, 12, 22, 23, 59, 59, 980000, tzinfo=UTC)
    lines = [*position_sentences(t, DATUM, 1.0, 2.0, 0.02, (0.0, 0.0)), *heading_sentences(0.1, 0)]
    [sample] = [s for line in lines for s in reader.feed(line)]
    assert sample.utc == t  # the date of RMC/ZDA with the time of GGA, to the centisecond
    assert sample.eta == pytest.approx((1.0, 2.0, 0.1), abs=2e-4)


def test_a_cycle_before_the_receivers_date_takes_the_date_nearest_its_clock() -> None:
    # the vessel sends GGA, GST and HDT before RMC and ZDA: the first cycle has no date yet
    near = datetime(2026, 12, 23, 0, 0, 0, 20000, tzinfo=UTC)  # the clock just past midnight
    reader = NmeaInput(DATUM, reference=lambda: near)
    out = []
    for t in (near - timedelta(milliseconds=40), near - timedelta(milliseconds=20), near):
        where = DATUM.geodetic(1.0, 2.0)
        for line in [*fix_sentences(t, DATUM, where, 0.02), hdt_sentence(0.1)]:
            out += reader.feed(line)
    # 23:59:59.98 is of the day before the clock's; the next cycles roll past midnight
    assert [s.utc for s in out] == [near - timedelta(milliseconds=40), near - timedelta(
        milliseconds=20), near]  # fmt: skip
