"""The vessel's NMEA 0183 output node (dp_plant/nmea_node.py) on real rclpy and a real UDP
socket: the sensor samples in, sentences out at the sensor's rate that pynmea2 parses with
their checksums, the fix about the datum, a dropout as a receiver sends it."""

from __future__ import annotations

import math
import os
import socket
import termios
import tty
from typing import Any

import pynmea2
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry

from dp_common.gnss import Datum
from dp_hil.ros.conversions import odometry_msg, sensor_pose_msg
from dp_plant.nmea_node import NmeaNode
from test.node.rig import Probe, parameters
from test.ros_helpers import spin_until

NS = "/nmea_test"
PERIOD_NS = 10_000_000  # 100 Hz plant, 10 Hz sensor


def receive(sock: socket.socket) -> list[str]:
    out = []
    while True:
        try:
            out += sock.recv(4096).decode("ascii").splitlines()  # a device's sentences of a sample
        except BlockingIOError:
            return out


def test_sensor_samples_leave_as_checked_sentences_at_the_sensor_rate(
    ros: tuple[Any, Any],
) -> None:
    ctx, executor = ros
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    port = sock.getsockname()[1]
    node = NmeaNode(
        context=ctx,
        namespace=NS,
        parameter_overrides=parameters(
            port=port, rate_hz=100.0, sensors__rate_hz=10.0, epoch="2026-12-22T10:00:00Z"
        ),
    )
    executor.add_node(node)
    probe = Probe(ctx, executor, NS)
    pose = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
    odom = probe.pub(Odometry, "truth/odometry")
    probe.wait_matched(executor, pose, odom)
    heading = math.radians(30.0)
    odom.publish(odometry_msg([0.0, 0.0, heading], [0.5, 0.0, 0.01], 0))
    spin_until(executor, lambda: bool(node._odometry))
    got: list[str] = []
    for k in range(31):  # 0.3 s: fixes at k = 0, 10, 30 and a dropout at k = 20
        if k % 10 == 0 and k != 20:
            msg = sensor_pose_msg([12.0, -4.0, heading], [0.02, 0.02, 0.001], k * PERIOD_NS)
        else:
            msg = sensor_pose_msg(None, [0.02, 0.02, 0.001], k * PERIOD_NS)
        pose.publish(msg)
        odom.publish(odometry_msg([0.0, 0.0, heading], [0.5, 0.0, 0.01], k * PERIOD_NS))
        executor.spin_once(timeout_sec=0.01)
    assert spin_until(executor, lambda: got.extend(receive(sock)) or len(got) >= 24, 5.0)
    sentences = [pynmea2.parse(s.strip(), check=True) for s in got]  # every checksum holds
    kinds = [s.sentence_type for s in sentences]
    assert kinds.count("GGA") == 4 and kinds.count("HDT") == 3 and kinds.count("GST") == 3
    ggas = [s for s in sentences if s.sentence_type == "GGA"]
    assert [g.gps_qual for g in ggas] == [4, 4, 0, 4]  # the dropout: no fix
    n, e = Datum().local(ggas[0].latitude, ggas[0].longitude)
    assert n == pytest.approx(12.0, abs=1e-3) and e == pytest.approx(-4.0, abs=1e-3)
    assert ggas[1].timestamp.isoformat().startswith("10:00:00.10")
    hdt = next(s for s in sentences if s.sentence_type == "HDT")
    assert float(hdt.heading) == pytest.approx(30.0)
    vtg = next(s for s in sentences if s.sentence_type == "VTG")
    assert float(vtg.true_track) == pytest.approx(30.0)  # 0.5 m/s ahead on a 30 deg heading
    assert float(vtg.spd_over_grnd_kts) == pytest.approx(0.5 * 3600 / 1852, abs=1e-3)
    rot = next(s for s in sentences if s.sentence_type == "ROT")
    assert float(rot.rate_of_turn) == pytest.approx(math.degrees(0.01) * 60, abs=0.01)
    node.close()
    node.destroy_node()
    sock.close()


def test_bad_parameters_are_refused_by_name(ros: tuple[Any, Any]) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match=r"need 0 < sensors.rate_hz"):
        NmeaNode(context=ctx, namespace=NS, parameter_overrides=parameters(sensors__rate_hz=0.0))
    with pytest.raises(ValueError, match="datum latitude"):
        NmeaNode(context=ctx, namespace=NS, parameter_overrides=parameters(datum__lat_deg=95.0))


def test_a_pseudo_terminal_carries_the_same_sentences(ros: tuple[Any, Any], tmp_path: Any) -> None:
    ctx, executor = ros
    link = tmp_path / "gnss"
    node = NmeaNode(
        context=ctx,
        namespace=NS,
        parameter_overrides=parameters(
            port=9, pty=True, pty_link=str(link), rate_hz=100.0, sensors__rate_hz=100.0
        ),
    )
    executor.add_node(node)
    assert link.is_symlink() and os.readlink(link) == node.pty_path  # e.g. /dev/pts/3
    fd = os.open(link, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    tty.setraw(fd)  # as serial software opens it: no echo, no line editing
    termios.tcflush(fd, termios.TCIFLUSH)
    probe = Probe(ctx, executor, NS)
    pose = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
    odom = probe.pub(Odometry, "truth/odometry")
    probe.wait_matched(executor, pose, odom)
    for k in range(3):
        odom.publish(odometry_msg([1.0, 2.0, 0.0], [0.0, 0.0, 0.0], k * PERIOD_NS))
        pose.publish(sensor_pose_msg([1.0, 2.0, 0.0], [0.01, 0.01, 0.001], k * PERIOD_NS))
    data = b""

    def read() -> bool:
        nonlocal data
        try:
            data += os.read(fd, 65536)
        except BlockingIOError:
            pass
        return data.count(b"GGA") >= 2

    assert spin_until(executor, read, timeout_s=10.0)
    lines = [line for line in data.decode("ascii").split("\r\n") if line.startswith("$")]
    assert all(pynmea2.parse(line, check=True) for line in lines)
    os.close(fd)
    node.close()
    node.destroy_node()
