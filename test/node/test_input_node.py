"""The control side's sensor input node (dp_observer/input_node.py) on real rclpy, fed by the
vessel side's NMEA output node over a real UDP socket, or by its NavSatFix + Imu: the samples
come back as the plant sent them (stamp for stamp, the position within the sentences' rounding or
the geodesy's), a dropout as a sample without a fix, and bad input refused and counted."""

from __future__ import annotations

import math
import socket
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry

from dp_common.gnss import Datum, parse_epoch
from dp_hil.graph.processes import free_udp_port
from dp_hil.ros.conversions import (
    eta_from_sensor_pose,
    odometry_msg,
    sensor_pose_msg,
    stamp_ns,
    wrench_msg,
)
from dp_hil.ros.qos import DIAGNOSTICS_QOS
from dp_observer.input_node import SensorInputNode
from dp_plant.nmea import heading_sentences, position_sentences, utc
from dp_plant.nmea_node import NmeaNode
from test.node.rig import Probe, parameters
from test.ros_helpers import spin_until

NS = "/input_test"
PERIOD_NS = 20_000_000  # 50 Hz
EPOCH = "2026-12-22T23:59:59Z"  # the run crosses midnight: the date comes from the sentences
STD = [0.02, 0.02, 0.002]


def true_eta(k: int) -> list[float]:
    return [3.0 + 0.01 * k, -2.0 + 0.02 * k, math.remainder(0.3 + 0.05 * k, 2 * math.pi)]


def run_samples(executor: Any, pose: Any, odom: Any, steps: int) -> None:
    for k in range(steps):
        stamp = k * PERIOD_NS
        odom.publish(odometry_msg(true_eta(k), [0.5, 0.0, 0.01], stamp))
        fix = None if k == 5 else true_eta(k)  # a dropout at k = 5
        pose.publish(sensor_pose_msg(fix, STD, stamp))
        executor.spin_once(timeout_sec=0.01)


@pytest.mark.parametrize("source", ["nmea", "navsat"])
def test_the_vessels_samples_come_back_stamp_for_stamp(ros: tuple[Any, Any], source: str) -> None:
    ctx, executor = ros
    port = free_udp_port()
    common = {"epoch": EPOCH, "port": port}
    vessel = NmeaNode(
        context=ctx,
        namespace=NS,
        parameter_overrides=parameters(
            rate_hz=50.0, sensors__rate_hz=50.0, navsat=source == "navsat", **common
        ),
    )
    control = SensorInputNode(
        context=ctx, namespace=NS, parameter_overrides=parameters(source=source, **common)
    )
    for node in (vessel, control):
        executor.add_node(node)
    probe = Probe(ctx, executor, NS)
    got = probe.listen(PoseWithCovarianceStamped, "input/pose")
    pose = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
    odom = probe.pub(Odometry, "truth/odometry")
    probe.wait_matched(executor, pose, odom)
    if source == "navsat":
        assert spin_until(executor, lambda: control._subs[0].handle is not None)
        assert spin_until(executor, lambda: vessel._drivers is not None and all(
            p.get_subscription_count() > 0 for p in vessel._drivers))  # fmt: skip
    steps = 60  # 1.2 s, across midnight at k = 50
    run_samples(executor, pose, odom, steps)
    assert spin_until(executor, lambda: len(got) >= steps, 10.0)
    assert [stamp_ns(m) for m in got] == [k * PERIOD_NS for k in range(steps)]
    tolerance = 2e-4 if source == "nmea" else 1e-8  # 1e-7 minutes of latitude; the geodesy
    for k, msg in enumerate(got):
        eta = eta_from_sensor_pose(msg)
        if k == 5:
            assert eta is None  # the dropout: a sample without a fix, never a number
            continue
        assert eta is not None
        assert eta[:2] == pytest.approx(true_eta(k)[:2], abs=tolerance)
        heading_tolerance = math.radians(0.005) if source == "nmea" else 1e-12  # HDT's 0.01 deg
        assert math.remainder(eta[2] - true_eta(k)[2], 2 * math.pi) == pytest.approx(
            0.0, abs=heading_tolerance
        )
        assert math.sqrt(msg.pose.covariance[0]) == pytest.approx(0.02, rel=0.05 if source ==
                                                                  "nmea" else 1e-9)  # fmt: skip
    assert control.counts["accepted"] == steps - 1 and control.counts["no_fix"] == 1
    vessel.close()
    control.close()
    for node in (vessel, control):
        node.destroy_node()


def test_bad_sentences_are_refused_counted_and_reported(ros: tuple[Any, Any]) -> None:
    ctx, executor = ros
    port = free_udp_port()
    control = SensorInputNode(
        context=ctx,
        namespace=NS,
        parameter_overrides=parameters(port=port, epoch=EPOCH, rate_hz=50.0, sensors__rate_hz=50.0),
    )
    executor.add_node(control)
    probe = Probe(ctx, executor, NS)
    got = probe.listen(PoseWithCovarianceStamped, "input/pose")
    reports: list[DiagnosticArray] = []
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", reports.append, DIAGNOSTICS_QOS)
    epoch, datum = parse_epoch(EPOCH), Datum()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def cycle(k: int, north: float) -> list[str]:
        t = utc(epoch, k * PERIOD_NS)
        return [
            *position_sentences(t, datum, north, 1.0, 0.02, (0.0, 0.0)),
            *heading_sentences(0.1, 0.0),
        ]

    bad = cycle(1, 0.0)[0]
    lines = [
        *cycle(0, 0.0),
        bad[:-4] + ("00" if bad[-4:-2] != "00" else "11") + "\r\n",  # a wrong checksum
        "GPGGA no sentence at all\r\n",
        *cycle(2, 200.0),  # 200 m in 40 ms: a jump
        *cycle(3, 0.01),
    ]
    for line in lines:
        sender.sendto(line.encode("ascii"), ("127.0.0.1", port))
    assert spin_until(executor, lambda: len(got) >= 3, 5.0)
    assert [stamp_ns(m) for m in got] == [0, 2 * PERIOD_NS, 3 * PERIOD_NS]
    assert [eta_from_sensor_pose(m) is None for m in got] == [False, True, False]
    counts = control.counts
    assert (counts["checksum"], counts["malformed"], counts["jump"]) == (1, 1, 1)
    # the plant says sample 4 is due; its sentences never come: it goes without a fix, late
    applied = probe.pub(WrenchStamped, "thrust/applied")
    probe.wait_matched(executor, applied)
    applied.publish(wrench_msg([0.0, 0.0, 0.0], 3 * PERIOD_NS))
    assert spin_until(executor, lambda: len(got) >= 4, 5.0)
    assert stamp_ns(got[3]) == 4 * PERIOD_NS and eta_from_sensor_pose(got[3]) is None
    assert counts["overdue"] == 1
    control._report()
    warned = lambda: " ".join(  # noqa: E731  (WARN naming what each report's period refused)
        s.message for r in reports for s in r.status if s.name == "sensor_input"
    )
    assert spin_until(executor, lambda: all(w in warned() for w in ("1 checksum", "1 overdue")))
    sender.close()
    control.close()
    control.destroy_node()


def test_bad_parameters_are_refused_by_name(ros: tuple[Any, Any]) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match="source must be one of nmea, navsat, odometry"):
        SensorInputNode(context=ctx, namespace=NS, parameter_overrides=parameters(source="gps"))
    with pytest.raises(ValueError, match="epoch"):
        SensorInputNode(context=ctx, namespace=NS, parameter_overrides=parameters(epoch="noon"))
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    with pytest.raises(ValueError, match=r"cannot listen on udp://127\.0\.0\.1"):
        SensorInputNode(
            context=ctx, namespace=NS, parameter_overrides=parameters(port=busy.getsockname()[1])
        )
    busy.close()
