"""A process that stands where the observer stands, for the one-source rule's tests: node
`observer` in the namespace given, publishing the controller's three chain inputs (the
contract's QoS, liveliness included) at 20 Hz, stamped with the wall clock, until it is killed.

    python -m test.node.chain_source NAMESPACE
"""

from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node

from dp_hil.ros.conversions import pose_msg, twist_msg, wrench_msg
from dp_hil.ros.qos import CHAIN_QOS

PERIOD_S = 0.05


def main() -> None:
    rclpy.init()
    node = Node("observer", namespace=sys.argv[1])
    pose = node.create_publisher(PoseStamped, "state/pose", CHAIN_QOS)
    twist = node.create_publisher(TwistStamped, "state/twist", CHAIN_QOS)
    dhat = node.create_publisher(WrenchStamped, "disturbance/estimate", CHAIN_QOS)
    while True:
        stamp = time.time_ns()
        pose.publish(pose_msg([0.5, 0.5, 0.0], stamp))
        twist.publish(twist_msg([0.0, 0.0, 0.0], stamp))
        dhat.publish(wrench_msg([0.0, 0.0, 0.0], stamp))
        time.sleep(PERIOD_S)


if __name__ == "__main__":
    main()
