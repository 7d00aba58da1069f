"""The vessel's UDP command bridge (dp_plant/command_udp_node.py) on real rclpy and real UDP
sockets: a DP computer's datagram goes on as thrust/command stamped with the plant's sample in
progress; a bad, stale or stranger's datagram never does, and a stranger stops every command
until it is silent."""

from __future__ import annotations

import socket
import time
from typing import Any

import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from sensor_msgs.msg import JointState

from dp_common.command_datagram import encode
from dp_hil.graph.processes import free_udp_port
from dp_hil.ros.conversions import sensor_pose_msg, stamp_ns
from dp_plant.command_udp_node import CommandUdpNode
from test.node.rig import Probe, parameters
from test.ros_helpers import spin_until

NS = "/commands_test"
NAMES = ["stern_port", "stern_starboard", "bow"]


def test_the_dp_computers_commands_go_on_and_nothing_else(ros: tuple[Any, Any]) -> None:
    ctx, executor = ros
    port = free_udp_port()
    bridge = CommandUdpNode(
        context=ctx, namespace=NS, parameter_overrides=parameters(port=port, restart_s=0.5)
    )
    executor.add_node(bridge)
    probe = Probe(ctx, executor, NS)
    commands = probe.listen(JointState, "thrust/command")
    sample = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
    probe.wait_matched(executor, sample)
    dpc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(sock: socket.socket, text: str) -> None:
        sock.sendto(text.encode("ascii"), ("127.0.0.1", port))

    send(dpc, encode(0, NAMES, [1.0, 1.0, 1.0]))  # before the plant's first sample: dropped
    assert spin_until(executor, lambda: bridge.counts["before_first_sample"] == 1, 5.0)
    sample.publish(sensor_pose_msg([0.0, 0.0, 0.0], [0.1, 0.1, 0.01], 40_000_000))
    assert spin_until(executor, lambda: bridge.sample_stamp == 40_000_000, 5.0)
    send(dpc, encode(1, NAMES, [1.5, -2.0, 0.25]))
    assert spin_until(executor, lambda: len(commands) == 1, 5.0)
    assert stamp_ns(commands[0]) == 40_000_000 and list(commands[0].name) == NAMES
    assert list(commands[0].effort) == [1.5, -2.0, 0.25] and not list(commands[0].position)
    send(dpc, encode(1, NAMES, [9.0, 9.0, 9.0]))  # the same seq again: stale
    send(dpc, "$PDPHT,2,stern_port,1,,bow,1,*00\r\n")  # a wrong checksum
    send(dpc, encode(3, ["stern_port", "bow", "tunnel"], [0.0, 0.0, 0.0]))  # not this vessel
    assert spin_until(
        executor, lambda: bridge.counts["stale"] == 1 and bridge.counts["invalid"] == 2, 5.0
    )
    assert "unknown thruster 'tunnel'" in bridge.last_error
    send(stranger, encode(10, NAMES, [4.0, 4.0, 4.0]))
    assert spin_until(executor, lambda: bridge.counts["stranger"] == 1, 5.0)
    send(dpc, encode(4, NAMES, [2.0, 2.0, 2.0]))  # within restart_s of the stranger: held back
    assert spin_until(executor, lambda: bridge.counts["while_stranger"] == 1, 5.0)
    time.sleep(0.6)  # the stranger silent for restart_s: the DP computer's commands go on
    send(dpc, encode(5, NAMES, [3.0, 3.0, 3.0]))
    assert spin_until(executor, lambda: len(commands) == 2, 5.0)
    assert list(commands[1].effort) == [3.0, 3.0, 3.0]
    assert bridge.counts["forwarded"] == 2  # nothing refused ever went on
    for sock in (dpc, stranger):
        sock.close()
    bridge.close()
    bridge.destroy_node()


def test_bad_parameters_are_refused_by_name(ros: tuple[Any, Any]) -> None:
    ctx, _ = ros
    with pytest.raises(ValueError, match="restart_s must be > 0"):
        CommandUdpNode(context=ctx, namespace=NS, parameter_overrides=parameters(restart_s=0.0))
    with pytest.raises(ValueError, match="stranger_action must be safe or report"):
        CommandUdpNode(
            context=ctx, namespace=NS, parameter_overrides=parameters(stranger_action="kill")
        )


def test_noise_makes_no_one_the_dp_computer_and_lockstep_waits_for_its_sample(
    ros: tuple[Any, Any],
) -> None:
    """Datagrams that are no command (here a DDS packet's first bytes, as the discovery of a
    domain whose ports reach this one sends them) are invalid from anyone and leave the first
    valid sender the DP computer; in lockstep a command that overtakes its sample goes on with
    that sample, never with the one already answered."""
    ctx, executor = ros
    port = free_udp_port()
    bridge = CommandUdpNode(
        context=ctx, namespace=NS, parameter_overrides=parameters(port=port, lockstep=True)
    )
    executor.add_node(bridge)
    probe = Probe(ctx, executor, NS)
    commands = probe.listen(JointState, "thrust/command")
    sample = probe.pub(PoseWithCovarianceStamped, "sensors/pose")
    probe.wait_matched(executor, sample)
    noise = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dpc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(sock: socket.socket, text: bytes) -> None:
        sock.sendto(text, ("127.0.0.1", port))

    def publish_sample(stamp: int) -> None:
        sample.publish(sensor_pose_msg([0.0, 0.0, 0.0], [0.1, 0.1, 0.01], stamp))

    send(noise, b"RTPS\x02\x03\x01\x0f" + bytes(12))
    assert spin_until(executor, lambda: bridge.counts["invalid"] == 1, 5.0)
    assert bridge.sender is None and "from 127.0.0.1:" in bridge.last_error
    send(dpc, encode(0, NAMES, [1.0, 0.0, 0.0]).encode())  # before sample 0: held for it
    assert spin_until(executor, lambda: bridge.counts["held"] == 1, 5.0)
    assert bridge.sender == ("127.0.0.1", dpc.getsockname()[1]) and not commands
    publish_sample(0)
    assert spin_until(executor, lambda: len(commands) == 1, 5.0)
    publish_sample(20_000_000)
    assert spin_until(executor, lambda: bridge.sample_stamp == 20_000_000, 5.0)
    send(dpc, encode(1, NAMES, [2.0, 0.0, 0.0]).encode())  # sample 1 seen: at once
    assert spin_until(executor, lambda: len(commands) == 2, 5.0)
    send(dpc, encode(2, NAMES, [3.0, 0.0, 0.0]).encode())  # overtakes sample 2: held
    send(noise, b"RTPS\x02\x03\x01\x0f" + bytes(12))
    assert spin_until(executor, lambda: bridge.counts["held"] == 2, 5.0)
    assert bridge.counts["stranger"] == 0 and len(commands) == 2
    publish_sample(40_000_000)
    assert spin_until(executor, lambda: len(commands) == 3, 5.0)
    assert [stamp_ns(c) for c in commands] == [0, 20_000_000, 40_000_000]
    assert [c.effort[0] for c in commands] == [1.0, 2.0, 3.0]
    for sock in (noise, dpc):
        sock.close()
    bridge.close()
    bridge.destroy_node()
