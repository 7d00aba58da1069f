"""Sensor input node (control side): the observer's position/heading samples from a real vessel's
sensors instead of the plant's `sensors/pose`: `ros2 run dp_hil sensor_input --ros-args -r
__ns:=/cs2 -p source:=nmea` (or `dp-hil run --sensor-input nmea|navsat|odometry`, which remaps the
observer's `sensors/pose` to this node's `input/pose`).

source (a parameter; the scenario's `sensor_input:` in a graph run):
- nmea: NMEA 0183 over UDP on host:port (dp_observer/nmea_input.py: GGA + GST + RMC/ZDA, then
  HDT completes a sample). A sample is stamped with the time its sentences give (the date of
  RMC/ZDA, the time of GGA), as the plant's sample it was measured at: realtime stamps are UTC
  already (the plant's are on whole centiseconds, NMEA's resolution, at 100 or 50 Hz), a
  simulated clock counts from `epoch` (as the NMEA output's). So the chain's stamps are the
  plant's and the observer pairs each sample with its thrust as on the native path.
- navsat: sensor_msgs/NavSatFix on `gnss/fix` with the heading of sensor_msgs/Imu on `imu/data`
  (best effort, depth 50: any driver's QoS matches), stamped as the fix.
- odometry: nav_msgs/Odometry on `odom` (its pose; ENU unless its frame is `*_ned`).
Each sample goes out at once on `input/pose` (PoseWithCovarianceStamped, the chain's QoS) with
the covariance it states. The loop has a sample every period, the sensors one every
rate_hz / sensors.rate_hz: for a sample between two of theirs the plant's thrust/applied of the
one before (the thrust over the period that ends at it) says it is due, and it goes out at once
as a sample without a fix, as the plant's own sensors/pose has it. A sample refused by the
checks (dp_observer/sensor_input.py, dp_observer/nmea_input.py) goes out as a sample without a
fix (covariance[0] = -1), as the plant's dropout does, so the chain never waits for it.
/diagnostics `sensor_input` counts what came and what was refused (WARN naming what was refused
since the last report).

Not a managed node: it works from its start. Parameters: source (nmea), host (127.0.0.1), port
(10110), datum.lat_deg / lon_deg / height_m, epoch ("": realtime), max_speed_mps (10),
frozen_after (5), heading_std_deg (0.1), rate_hz and sensors.rate_hz (100, 100: the plant's).
"""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from sensor_msgs.msg import Imu, NavSatFix

from dp_common.gnss import NMEA_PORT, Datum, parse_epoch
from dp_common.params import period_ns
from dp_common.validation import samples_per_measurement
from dp_hil.ros.conversions import sensor_pose_msg, stamp_ns
from dp_hil.ros.diagnostics import OK, WARN, diagnostics_msg
from dp_hil.ros.process import run_unmanaged
from dp_hil.ros.qos import CHAIN_QOS, DIAGNOSTICS_QOS, volatile
from dp_hil.ros.topics import DIAGNOSTICS, GNSS_FIX, IMU, INPUT_POSE, THRUST_APPLIED
from dp_hil.ros.udp import Address, UdpReceiver
from dp_observer.nmea_input import Checks, NmeaInput, Sample
from dp_observer.sensor_input import Eta, RosSensors, Std

SOURCES = ("nmea", "navsat", "odometry")
ODOMETRY = "odom"
DRIVER_QOS = volatile(50)  # best effort: matches a reliable or a best-effort driver
STATUS = "sensor_input"
UNIX = datetime.fromtimestamp(0, UTC)
NOT_REFUSED = ("accepted", "published", "no_fix")
NO_FIX_STD = (1.0, 1.0, 1.0)
DUE_PERIODS = 0.75  # realtime: a receiver's sample this late goes without a fix
DUE_LOCKSTEP_S = 1.0


class SensorInputNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sensor_input", **kwargs)
        p = self._declare()
        self.log: RcutilsLogger = self.get_logger()  # type: ignore[no-untyped-call]
        self.source = str(p["source"])
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {', '.join(SOURCES)}, got {self.source!r}")
        datum = Datum(p["datum.lat_deg"], p["datum.lon_deg"], p["datum.height_m"])
        checks = Checks(float(p["max_speed_mps"]), int(p["frozen_after"]))
        heading_std = math.radians(float(p["heading_std_deg"]))
        self.epoch = parse_epoch(p["epoch"]) if p["epoch"] else UNIX
        realtime = self.epoch is UNIX
        self.nmea = NmeaInput(
            datum, checks, heading_std, lambda: datetime.now(UTC) if realtime else self.epoch
        )
        self.ros = RosSensors(datum, checks, heading_std)
        rate, sensor_rate = float(p["rate_hz"]), float(p["sensors.rate_hz"])
        self.every = samples_per_measurement(rate, sensor_rate)  # every parameter checked
        self.period_ns = period_ns(rate)  # before the socket is opened
        self.counts = self.nmea.counts if self.source == "nmea" else self.ros.counts
        self.counts.update(published=0, no_date=0, stale=0, overdue=0)
        self.last_stamp: int | None = None
        self._pub = self.create_publisher(PoseWithCovarianceStamped, INPUT_POSE, CHAIN_QOS)
        self._reported: dict[str, int] = {}
        self._diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._subs: list[Any] = []
        self._udp: UdpReceiver | None = None
        if self.source == "nmea":
            self._udp = UdpReceiver(str(p["host"]), int(p["port"]), self._on_datagram)
            self.log.info(f"NMEA 0183 in: {self._udp.address}")
        elif self.source == "navsat":
            self._subs += [
                self.create_subscription(NavSatFix, GNSS_FIX, self._on_fix, DRIVER_QOS),
                self.create_subscription(Imu, IMU, self._on_imu, DRIVER_QOS),
            ]
        else:
            self._subs.append(
                self.create_subscription(Odometry, ODOMETRY, self._on_odometry, DRIVER_QOS)
            )
        self.last_measured: int | None = None  # the stamp of the receiver's last sample
        # the plant's applied thrust says when its next sample is due
        self._subs.append(
            self.create_subscription(
                WrenchStamped, THRUST_APPLIED, self._on_applied, volatile(200, reliable=True)
            )
        )
        self._due: int | None = None  # the receiver's sample awaited
        wait = DUE_LOCKSTEP_S if not realtime else DUE_PERIODS * self.period_ns * 1e-9
        self._due_timer = self.create_timer(wait, self._overdue)
        self._due_timer.cancel()
        self._timer = self.create_timer(1.0, self._report)

    def _declare(self) -> dict[str, Any]:
        defaults: dict[str, Any] = {
            "source": "nmea",
            "host": "127.0.0.1",
            "port": NMEA_PORT,
            "datum.lat_deg": Datum().lat_deg,
            "datum.lon_deg": Datum().lon_deg,
            "datum.height_m": Datum().height_m,
            "epoch": "",
            "max_speed_mps": Checks().max_speed_mps,
            "frozen_after": Checks().frozen_after,
            "heading_std_deg": 0.1,
            "rate_hz": 100.0,
            "sensors.rate_hz": 100.0,
        }
        return {k: self.declare_parameter(k, v).value for k, v in defaults.items()}

    # --- NMEA over UDP -----------------------------------------------------------------
    def _on_datagram(self, received: float, data: bytes, sender: Address) -> None:
        for line in data.decode("ascii", errors="replace").splitlines():
            if line.strip():
                for sample in self.nmea.feed(line):
                    self._nmea_sample(sample)

    def _nmea_sample(self, sample: Sample) -> None:
        if sample.utc is None:
            self.counts["no_date"] += 1  # before the receiver's first date (RMC or ZDA)
            return
        delta = sample.utc - self.epoch
        stamp = (delta.days * 86400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000
        self._publish(stamp, sample.eta, sample.std)

    # --- ROS drivers --------------------------------------------------------------------
    def _on_fix(self, msg: NavSatFix) -> None:
        for sample in self.ros.fix(
            stamp_ns(msg),
            int(msg.status.status),
            float(msg.latitude),
            float(msg.longitude),
            msg.position_covariance,
            int(msg.position_covariance_type),
        ):
            self._publish(*sample)

    def _on_imu(self, msg: Imu) -> None:
        q = msg.orientation
        for sample in self.ros.imu(
            stamp_ns(msg), msg.header.frame_id, (q.x, q.y, q.z, q.w), msg.orientation_covariance
        ):
            self._publish(*sample)

    def _on_odometry(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self._publish(
            *self.ros.odometry(
                stamp_ns(msg),
                msg.header.frame_id,
                (p.x, p.y),
                (q.x, q.y, q.z, q.w),
                msg.pose.covariance,
            )
        )

    def _on_applied(self, msg: WrenchStamped) -> None:
        """The plant integrated [t_k, t_k+1]: sample k+1 is next. Between the sensors' samples
        it is a sample without a fix, at once (the receiver sends nothing for it); on their
        schedule the receiver's own sample is awaited, and if it has not come DUE_PERIODS of a
        period later (realtime: it would miss its deadline anyway; lockstep: DUE_LOCKSTEP_S,
        or the loop would wait for it for ever) the sample goes without a fix (`overdue`)."""
        following = stamp_ns(msg) + self.period_ns
        with self._lock():
            last = self.last_measured  # (the NMEA samples come on the receiving thread)
            if last is not None and (following - last) % (self.every * self.period_ns):
                self._publish(following, None, NO_FIX_STD, measured=False)
            elif self.last_stamp is None or following > self.last_stamp:
                self._due = following
                self._due_timer.reset()

    def _overdue(self) -> None:
        self._due_timer.cancel()
        with self._lock():
            due = self._due
            if due is not None and (self.last_stamp is None or due > self.last_stamp):
                self.counts["overdue"] += 1
                self._publish(due, None, NO_FIX_STD)

    def _lock(self) -> Any:
        return self._udp.lock if self._udp is not None else contextlib.nullcontext()

    # --- out ----------------------------------------------------------------------------
    def _publish(self, stamp: int, eta: Eta | None, std: Std, measured: bool = True) -> None:
        if self.last_stamp is not None and stamp <= self.last_stamp:
            self.counts["stale"] += 1  # a repeated or older sample: the chain moves forward
            return
        self.last_stamp = stamp
        if measured:
            self.last_measured = stamp
        self._pub.publish(sensor_pose_msg(eta, std, stamp))
        self.counts["published"] += 1

    def _report(self) -> None:
        """WARN naming what was refused since the last report (a receiver's own no-fix is no
        fault of the input: counted, not warned about)."""
        new = {
            k: v - self._reported.get(k, 0)
            for k, v in self.counts.items()
            if k not in NOT_REFUSED and v > self._reported.get(k, 0)
        }
        self._reported = dict(self.counts)
        values: dict[str, Any] = {"source": self.source, **self.counts}  # (only ints)
        refused = ", ".join(f"{n} {k}" for k, n in new.items())
        level, text = (WARN, f"refused: {refused}") if new else (OK, "inputs fine")
        self._diag.publish(diagnostics_msg(self, level, STATUS, text, values))

    def close(self) -> None:
        self._report()
        if self._udp is not None:
            self._udp.close()


def main(args: Sequence[str] | None = None) -> int:
    return run_unmanaged("sensor_input", SensorInputNode, args, in_loop=True)


if __name__ == "__main__":
    sys.exit(main())
