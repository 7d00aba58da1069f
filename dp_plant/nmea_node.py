"""NMEA 0183 output of the vessel's sensors (vessel side): `ros2 run dp_hil nmea --ros-args -r
__ns:=/cs2` (or `dp-hil run --nmea [HOST:]PORT`). What the plant's sensor model gives the
control side (`sensors/pose`: truth + noise + bias, or no fix) leaves the vessel as a real GNSS
receiver, gyrocompass and anemometer would send it to a DP computer (dp_plant/nmea.py): per
position sample GGA, GST, RMC, VTG, ZDA (a dropout: GGA quality 0, RMC void), HDT and ROT, and
MWV of the wind at the vessel; at the sensor model's rate, over UDP (one stream, or with
`split_ports` GNSS on `port`, the gyro on port + 1, the wind on port + 2) and, with `pty`, on a
pseudo-terminal for software that expects a serial device (its path logged, and linked from
`pty_link` when set); every sentence as sent also on `nmea/sentences` (for the bag: a
DiagnosticArray stamped with the sample, one status per sentence: name the talker and type,
message the sentence, hardware_id the device; the pinned wheels have no nmea_msgs, and this
standard type keeps the sample's stamp, which std_msgs/String would lose). Course, speed and
the rate of turn are the vessel's true motion (truth/odometry), the wind the true wind at the
vessel over the period that ended at the sample (truth/environment): the sensor model has no
noise for them. What needs no motion (GGA, GST, HDT) goes the moment the sample arrives; RMC,
VTG, ZDA, ROT and MWV once its truth has come (a device's sentences of a sample: one datagram).

Not a managed node; in the loop with `dp-hil run --sensor-input` (its sensor samples are read
reliably, the truth best effort). Parameters:
host (127.0.0.1), port (10110), split_ports (false), pty (false), pty_link (""),
datum.lat_deg / lon_deg / height_m (the local frame's origin, WGS-84), epoch (the UTC time of
stamp 0 of a simulated clock, lockstep, ISO 8601; "": the node's start; a realtime run's stamps
are the wall clock's UTC already), navsat (false: also publish each sample as a real vessel's
ROS drivers do, sensor_msgs/NavSatFix on gnss/fix and sensor_msgs/Imu on imu/data), rate_hz and
sensors.rate_hz (as the plant's).
"""

from __future__ import annotations

import math
import os
import socket
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, NavSatFix, NavSatStatus

from dp_common.frames import quaternion_to_yaw, yaw_to_quaternion
from dp_common.gnss import NMEA_PORT, Datum, parse_epoch
from dp_hil.ros.conversions import NO_DATA, ns_to_time, stamp_ns
from dp_hil.ros.process import run_unmanaged
from dp_hil.ros.qos import volatile
from dp_hil.ros.topics import (
    GNSS_FIX,
    IMU,
    NMEA_SENTENCES,
    SENSOR_POSE,
    TRUTH_ENVIRONMENT,
    TRUTH_ODOMETRY,
)
from dp_plant.nmea import (
    fix_sentences,
    hdt_sentence,
    motion_sentences,
    rot_sentence,
    utc,
    wind_sentence,
)

SENTENCES_QOS = volatile(200, reliable=True)  # the recorder must get every one
Measured = tuple[datetime, tuple[float, float] | None, float, float]  # utc, lat/lon, std, psi
LISTEN_QOS = volatile(200)
# the sensor samples themselves reliably: with the control side reading them back (dp-hil run
# --sensor-input) this node is in the loop, and a best-effort reader loses samples whenever its
# process falls behind (a lockstep loop would wait for a lost one for ever)
SAMPLES_QOS = volatile(200, reliable=True)


class NmeaNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("nmea", **kwargs)
        p = self._declare()
        self.log: RcutilsLogger = self.get_logger()  # type: ignore[no-untyped-call]
        self.datum = Datum(p["datum.lat_deg"], p["datum.lon_deg"], p["datum.height_m"])
        # on a whole second: a simulated stamp on whole centiseconds stays on them in the sentences
        self.epoch = parse_epoch(p["epoch"]) if p["epoch"] else _this_second()
        rate, sensor_rate = float(p["rate_hz"]), float(p["sensors.rate_hz"])
        if not (rate > 0.0 and 0.0 < sensor_rate <= rate):
            raise ValueError(f"need 0 < sensors.rate_hz ({sensor_rate}) <= rate_hz ({rate})")
        self.sensor_period_ns = round(1e9 / sensor_rate)
        self.half_sample_ns = round(0.5e9 / rate)
        port = int(p["port"])
        if not 1 <= port <= 65535 - 2:
            raise ValueError(f"port must be 1-65533, got {port}")
        self.host = str(p["host"])
        ports = (port, port + 1, port + 2) if p["split_ports"] else (port, port, port)
        self.targets = dict(zip(("gnss", "gyro", "wind"), ports, strict=True))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.pty: int | None = None
        self.pty_path = ""
        if p["pty"]:
            self.pty = self._open_pty(str(p["pty_link"]))
        self.sent = 0
        self.send_errors = 0
        self._record = self.create_publisher(DiagnosticArray, NMEA_SENTENCES, SENTENCES_QOS)
        self._drivers = None
        if p["navsat"]:  # the same samples as a real vessel's ROS drivers publish them
            self._drivers = (
                self.create_publisher(NavSatFix, GNSS_FIX, SENTENCES_QOS),
                self.create_publisher(Imu, IMU, SENTENCES_QOS),
            )
        # the truth by stamp, so a sensor sample meets its own sample's motion and wind even
        # when this node runs behind the loop
        self._odometry: dict[int, Odometry] = {}
        self._wind: dict[int, tuple[float, float]] = {}
        self._last_sample_ns: int | None = None
        self._pending: tuple[int, Measured] | None = None  # a sample awaiting its truth
        self._subs = [
            self.create_subscription(
                PoseWithCovarianceStamped, SENSOR_POSE, self._on_sensor, SAMPLES_QOS
            ),
            self.create_subscription(Odometry, TRUTH_ODOMETRY, self._on_odometry, LISTEN_QOS),
            self.create_subscription(
                JointState, TRUTH_ENVIRONMENT, self._on_environment, LISTEN_QOS
            ),
        ]
        where = ", ".join(f"{k} udp://{self.host}:{v}" for k, v in self.targets.items())
        self.log.info(
            f"NMEA 0183 out: {where}" + (f", pty {os.ttyname(self.pty)}" if self.pty else "")
        )

    def _declare(self) -> dict[str, Any]:
        defaults: dict[str, Any] = {
            "host": "127.0.0.1",
            "port": NMEA_PORT,
            "split_ports": False,
            "pty": False,
            "pty_link": "",
            "datum.lat_deg": Datum().lat_deg,
            "datum.lon_deg": Datum().lon_deg,
            "datum.height_m": Datum().height_m,
            "epoch": "",
            "navsat": False,
            "rate_hz": 100.0,
            "sensors.rate_hz": 100.0,
        }
        return {k: self.declare_parameter(k, v).value for k, v in defaults.items()}

    def _open_pty(self, link: str) -> int:
        master, slave = os.openpty()
        os.set_blocking(master, False)
        path = self.pty_path = os.ttyname(slave)
        if link:
            target = Path(link)
            if target.is_symlink() or target.exists():
                target.unlink()
            target.symlink_to(path)
        self._slave = slave  # kept open: a reader that closes and reopens sees no hangup
        return master

    def _on_odometry(self, msg: Odometry) -> None:
        _keep(self._odometry, stamp_ns(msg), msg)
        self._on_truth(stamp_ns(msg))

    def _on_environment(self, msg: JointState) -> None:
        values = dict(zip(msg.name, msg.position, strict=False))
        speed, towards = values.get("wind.speed_mps"), values.get("wind.direction_rad")
        if speed is not None and towards is not None and math.isfinite(speed + towards):
            _keep(self._wind, stamp_ns(msg), (float(speed), float(towards)))
            self._on_truth(stamp_ns(msg))

    def _velocity_ne(self, stamp: int) -> tuple[tuple[float, float], float]:
        """The vessel's velocity over ground (north, east) [m/s] and yaw rate [rad/s] at the
        sample (the latest one before it when it has not come yet; at rest before any)."""
        odometry = _at(self._odometry, stamp)
        if odometry is None:
            return (0.0, 0.0), 0.0
        q = odometry.pose.pose.orientation
        psi = quaternion_to_yaw(q.x, q.y, q.z, q.w)
        t = odometry.twist.twist
        u, v = t.linear.x, t.linear.y
        c, s = math.cos(psi), math.sin(psi)
        return (c * u - s * v, s * u + c * v), float(t.angular.z)

    def _on_sensor(self, msg: PoseWithCovarianceStamped) -> None:
        stamp = stamp_ns(msg)
        fix = msg.pose.covariance[0] != NO_DATA
        due = self._last_sample_ns is None or (
            stamp - self._last_sample_ns >= self.sensor_period_ns - self.half_sample_ns
        )
        if not due or (not fix and self._last_sample_ns is None):
            return  # between two sensor samples, or before the first fix
        self._last_sample_ns = stamp
        self._flush()  # a sample still waiting for its truth goes with what there is
        self._pending = (stamp, self._position_and_heading(msg))
        if stamp in self._odometry:
            self._flush()

    def _on_truth(self, stamp: int) -> None:
        """A truth message came: the waiting sample goes once its own motion is in (the wind is
        the one over the period that ended at it: the environment is stamped with the period's
        start, and the next period waits for this sample's command)."""
        if self._pending is None:
            return
        waiting = self._pending[0]
        if waiting in self._odometry or stamp > waiting:  # later truth: its own will not come
            self._flush()

    def _measured(self, msg: PoseWithCovarianceStamped) -> Measured:
        """The sample's UTC, its position (latitude, longitude; None: no fix), std, heading."""
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        if msg.pose.covariance[0] == NO_DATA:
            return utc(self.epoch, stamp_ns(msg)), None, 0.0, 0.0
        std = math.sqrt(max(msg.pose.covariance[0], 0.0))
        where = self.datum.geodetic(p.x, p.y)
        return utc(self.epoch, stamp_ns(msg)), where, std, quaternion_to_yaw(q.x, q.y, q.z, q.w)

    def _position_and_heading(self, msg: PoseWithCovarianceStamped) -> Measured:
        """What needs no motion goes at once: GGA, GST, HDT (and the drivers' messages, their
        yaw rate the latest known): a DP computer's fix is not held back by the truth."""
        stamp = stamp_ns(msg)
        measured = self._measured(msg)
        t, where, std, psi = measured
        self._send("gnss", fix_sentences(t, self.datum, where, std), stamp)
        if where is not None:
            self._send("gyro", [hdt_sentence(psi)], stamp)
        self._publish_drivers(msg, self._velocity_ne(stamp)[1])
        return measured

    def _flush(self) -> None:
        """The waiting sample's motion: RMC, VTG, ZDA, ROT and MWV."""
        pending, self._pending = self._pending, None
        if pending is None:
            return
        stamp, (t, where, std, psi) = pending
        velocity, rate = self._velocity_ne(stamp)
        self._send("gnss", motion_sentences(t, where, std, velocity), stamp)
        if where is None:  # a dropout: what a receiver without a fix sends
            return
        self._send("gyro", [rot_sentence(rate)], stamp)
        wind = _at(self._wind, stamp)
        if wind is not None:
            speed, towards = wind
            self._send("wind", [wind_sentence(speed, towards, velocity, psi)], stamp)

    def _publish_drivers(self, msg: PoseWithCovarianceStamped, rate: float) -> None:
        if self._drivers is not None:
            fix, imu = driver_messages(self.datum, msg, rate)
            self._drivers[0].publish(fix)
            if imu is not None:
                self._drivers[1].publish(imu)

    def _send(self, device: str, sentences: Sequence[str], stamp: int) -> None:
        record = DiagnosticArray(
            status=[
                DiagnosticStatus(name=text[1:6], message=text.rstrip(), hardware_id=device)
                for text in sentences
            ]
        )
        record.header.stamp = ns_to_time(stamp)
        data = "".join(sentences).encode("ascii")  # a device's sentences of one sample: one
        try:  # datagram, as NMEA-over-UDP equipment sends them; first, then the record
            self.sock.sendto(data, (self.host, self.targets[device]))
            if self.pty is not None:
                os.write(self.pty, data)
            self.sent += len(sentences)
        except (BlockingIOError, OSError):
            self.send_errors += 1  # a full pty or an unreachable host: those sentences lost
        self._record.publish(record)

    def close(self) -> None:  # a sample still waiting for its truth at the end is not sent
        self.sock.close()
        if self.pty is not None:
            os.close(self.pty)
            os.close(self._slave)


def driver_messages(
    datum: Datum, msg: PoseWithCovarianceStamped, rate: float
) -> tuple[NavSatFix, Imu | None]:
    """A sensor sample as a GNSS receiver's and a gyro's ROS drivers publish it: NavSatFix (no
    fix: STATUS_NO_FIX, NaN position) and Imu (REP-145: the body's FLU orientation in ENU,
    yaw = pi/2 - psi, the yaw rate about up, -r; no acceleration: covariance[0] = -1), both
    stamped with the sample; no Imu in a dropout (the sensor model drops the whole sample)."""
    fix = NavSatFix(header=msg.header)
    fix.header.frame_id = "gnss"
    fix.status.service = NavSatStatus.SERVICE_GPS
    if msg.pose.covariance[0] == NO_DATA:
        fix.status.status = NavSatStatus.STATUS_NO_FIX
        fix.latitude = fix.longitude = fix.altitude = math.nan
        return fix, None
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    psi = quaternion_to_yaw(q.x, q.y, q.z, q.w)
    fix.status.status = NavSatStatus.STATUS_FIX
    fix.latitude, fix.longitude = datum.geodetic(p.x, p.y)
    fix.altitude = datum.height_m
    variance = max(msg.pose.covariance[0], 0.0)
    fix.position_covariance = [variance, 0.0, 0.0, 0.0, variance, 0.0, 0.0, 0.0, 4.0 * variance]
    fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    imu = Imu(header=msg.header)
    imu.header.frame_id = "imu_link"
    x, y, z, w = yaw_to_quaternion(math.remainder(0.5 * math.pi - psi, 2.0 * math.pi))
    imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = x, y, z, w
    yaw_var = max(msg.pose.covariance[35], 0.0)
    imu.orientation_covariance = [1e-6, 0.0, 0.0, 0.0, 1e-6, 0.0, 0.0, 0.0, yaw_var]
    imu.angular_velocity.z = -rate
    imu.linear_acceleration_covariance[0] = -1.0
    return fix, imu


def _this_second() -> datetime:
    return datetime.now(UTC).replace(microsecond=0)


KEPT = 400  # samples of truth kept by stamp (4 s at 100 Hz)


def _keep(store: dict[int, Any], stamp: int, value: Any) -> None:
    store[stamp] = value
    while len(store) > KEPT:
        del store[next(iter(store))]


def _at(store: dict[int, Any], stamp: int) -> Any:
    """The value of that stamp, else of the latest one before it (None: none)."""
    if stamp in store:
        return store[stamp]
    earlier = [s for s in store if s <= stamp]
    return store[max(earlier)] if earlier else None


def main(args: Sequence[str] | None = None) -> int:
    return run_unmanaged("nmea", NmeaNode, args, in_loop=True)


if __name__ == "__main__":
    sys.exit(main())
