"""A process on the domain that tries to read a vessel's pose and drive its thrusters:
`python -m test.intruder NAMESPACE SECONDS` publishes 9 N on every thruster at 20 Hz (stamped
now) and answers every sensor sample it receives at that sample's stamp, then prints one JSON
line: what it received, sent, how many readers its commands had, which nodes it saw, and
whether it could create the publisher at all (DDS-Security access control may refuse it)."""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState

from dp_hil.ros.conversions import joint_state_msg, stamp_ns
from dp_hil.ros.qos import CHAIN_QOS

NAMES = ["stern_port", "stern_starboard", "bow"]
EVIL = [9.0, 9.0, 9.0]


def main(namespace: str, seconds: float) -> dict[str, object]:
    rclpy.init()
    node = Node("intruder", namespace="/elsewhere")
    pub: Publisher | None
    refused = ""
    try:
        pub = node.create_publisher(JointState, f"{namespace}/thrust/command", CHAIN_QOS)
    except Exception as exc:  # rclpy's RCLError: the access control refused the writer
        pub, refused = None, str(exc).splitlines()[0]
    got = {"sensors/pose": 0, "state/pose": 0}
    sent = 0

    def answer(msg: PoseWithCovarianceStamped) -> None:
        nonlocal sent
        got["sensors/pose"] += 1
        if pub is not None:
            pub.publish(joint_state_msg(NAMES, EVIL, stamp_ns(msg)))
            sent += 1

    def pose(msg: PoseStamped) -> None:
        got["state/pose"] += 1

    node.create_subscription(
        PoseWithCovarianceStamped, f"{namespace}/sensors/pose", answer, CHAIN_QOS
    )
    node.create_subscription(PoseStamped, f"{namespace}/state/pose", pose, CHAIN_QOS)
    seen: set[str] = set()
    readers = 0
    end = time.monotonic() + seconds
    tick = time.monotonic()
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
        if time.monotonic() >= tick:
            tick += 0.05
            if pub is not None:
                pub.publish(joint_state_msg(NAMES, EVIL, time.time_ns()))
                sent += 1
                readers = max(readers, pub.get_subscription_count())
            for name, space in node.get_node_names_and_namespaces():
                seen.add(f"{space.rstrip('/')}/{name}")
    node.destroy_node()
    rclpy.try_shutdown()
    return {
        "received": got,
        "sent": sent,
        "readers": readers,
        "seen": sorted(seen),
        "refused": refused,
    }


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], float(sys.argv[2]))), flush=True)
