"""`dp-hil replay`: republish a bag's raw CDR messages with the recorded timing (like
`ros2 bag play`), each topic with the QoS its publisher offered when it was recorded.

--rate scales time, --topics filters, --clock publishes /clock from the recorded log time (the
bag's own /clock is then not replayed), --wait-subscribers holds the start until every topic has
that many matched subscribers (so a consumer that starts with it misses nothing).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from dp_hil.bag.bagfile import QosDict, read_bag
from dp_hil.ros.conversions import ns_to_time
from dp_hil.ros.topics import CLOCK, message_class


def qos_profile(offered: Sequence[QosDict]) -> QoSProfile:
    """The recorded publisher's QoS (the first one, if several published)."""
    q = offered[0] if offered else {}
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL
        if q.get("history") == "keep_all"
        else HistoryPolicy.KEEP_LAST,
        depth=max(1, int(q.get("depth", 10) or 10)),
        reliability=ReliabilityPolicy.BEST_EFFORT
        if q.get("reliability") == "best_effort"
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if q.get("durability") == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def replay(
    bag: Path,
    rate: float = 1.0,
    topics: Sequence[str] = (),
    clock: bool = False,
    domain_id: int | None = None,
    wait_subscribers: int = 0,
    wait_timeout_s: float = 30.0,
) -> int:
    """Replay; returns the number of messages published."""
    if not rate > 0.0:
        raise ValueError(f"--rate must be > 0, got {rate}")
    contents = read_bag(bag)
    wanted = set(topics) or set(contents.topics)
    unknown = wanted - set(contents.topics)
    if unknown:
        raise ValueError(
            f"{bag}: no such topics {sorted(unknown)}; it has {sorted(contents.topics)}"
        )
    if clock:
        wanted.discard(CLOCK)
    messages = [m for m in contents.messages if m.topic in wanted]
    messages.sort(key=lambda m: m.log_time)
    if not messages:
        raise ValueError(f"{bag}: nothing to replay on {sorted(wanted)}")

    stop = {"requested": False}

    def request_stop(signum: int, frame: FrameType | None) -> None:
        stop["requested"] = True

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    sent = 0
    try:
        node = Node("dp_hil_replay", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        pubs = {
            t: node.create_publisher(
                message_class(contents.topics[t].type), t, qos_profile(contents.topics[t].qos)
            )
            for t in sorted(wanted)
        }
        clock_pub = node.create_publisher(Clock, CLOCK, 10) if clock else None
        deadline = time.monotonic() + wait_timeout_s
        while (
            wait_subscribers
            and not stop["requested"]
            and any(p.get_subscription_count() < wait_subscribers for p in pubs.values())
        ):
            if time.monotonic() > deadline:
                short = [
                    t for t, p in pubs.items() if p.get_subscription_count() < wait_subscribers
                ]
                raise ValueError(
                    f"no {wait_subscribers} subscriber(s) after {wait_timeout_s} s on {short}"
                )
            executor.spin_once(timeout_sec=0.05)
        t0 = messages[0].log_time
        start = time.monotonic()
        for m in messages:
            if stop["requested"]:
                break
            due = start + (m.log_time - t0) * 1e-9 / rate
            while (wait := due - time.monotonic()) > 0 and not stop["requested"]:
                executor.spin_once(timeout_sec=min(wait, 0.05))
            if clock_pub is not None:
                clock_pub.publish(Clock(clock=ns_to_time(m.log_time)))
            pubs[m.topic].publish(m.data)
            sent += 1
        # let reliable writers hand over their last samples before the participant goes
        end = time.monotonic() + 0.5
        while time.monotonic() < end and not stop["requested"]:
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        for s, handler in previous.items():
            signal.signal(s, handler)
    return sent
