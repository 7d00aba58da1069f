"""`dp-hil replay`: republish a bag's raw CDR messages with the recorded timing (like
`ros2 bag play`), each topic with the QoS its publisher offered when it was recorded.

--speed scales time, --topics filters, --clock publishes /clock from the recorded log time (the
bag's own /clock is then not replayed), --wait-subscribers holds the start until every topic has
that many matched subscribers (so a consumer that starts with it misses nothing).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from dp_hil.bag.bagfile import BagContents, BagMessage, QosDict, read_bag
from dp_hil.ros.conversions import ns_to_time
from dp_hil.ros.process import StopFlag
from dp_hil.ros.qos import LIVELINESS_LEASE_S
from dp_hil.ros.topics import CLOCK, message_class


def qos_profile(offered: Sequence[QosDict]) -> QoSProfile:
    """The recorded publisher's QoS (the first one, if several published), offering the
    chain's liveliness lease whatever the recording says: the shortest any reader of the
    graph asks for, so a bag of any age matches every reader."""
    q = offered[0] if offered else {}
    return QoSProfile(
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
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


def _selected(
    bag: Path, contents: BagContents, topics: Sequence[str], clock: bool
) -> tuple[list[str], list[BagMessage]]:
    """The topics to replay and their messages in log-time order; an unknown topic or nothing
    left is an error naming what the bag has."""
    wanted = set(topics) or set(contents.topics)
    unknown = wanted - set(contents.topics)
    if unknown:
        raise ValueError(
            f"{bag}: no such topics {sorted(unknown)}; it has {sorted(contents.topics)}"
        )
    if clock:
        wanted.discard(CLOCK)
    messages = sorted((m for m in contents.messages if m.topic in wanted), key=lambda m: m.log_time)
    if not messages:
        raise ValueError(f"{bag}: nothing to replay on {sorted(wanted)}")
    return sorted(wanted), messages


def _wait_for_subscribers(
    executor: SingleThreadedExecutor,
    pubs: dict[str, Publisher],
    wanted: int,
    timeout_s: float,
    stop: StopFlag,
) -> None:
    deadline = time.monotonic() + timeout_s
    while wanted and not stop.requested:
        short = [t for t, p in pubs.items() if p.get_subscription_count() < wanted]
        if not short:
            return
        if time.monotonic() > deadline:
            raise ValueError(f"no {wanted} subscriber(s) after {timeout_s} s on {short}")
        executor.spin_once(timeout_sec=0.05)


def _play(
    executor: SingleThreadedExecutor,
    messages: list[BagMessage],
    pubs: dict[str, Publisher],
    clock_pub: Publisher | None,
    speed: float,
    stop: StopFlag,
) -> int:
    """Publish each message at its recorded time / speed; returns how many were sent."""
    sent = 0
    t0 = messages[0].log_time
    start = time.monotonic()
    for m in messages:
        if stop.requested:
            break
        due = start + (m.log_time - t0) * 1e-9 / speed
        while (wait := due - time.monotonic()) > 0 and not stop.requested:
            executor.spin_once(timeout_sec=min(wait, 0.05))
        if clock_pub is not None:
            clock_pub.publish(Clock(clock=ns_to_time(m.log_time)))
        pubs[m.topic].publish(m.data)
        sent += 1
    # let reliable writers hand over their last samples before the participant goes
    end = time.monotonic() + 0.5
    while time.monotonic() < end and not stop.requested:
        executor.spin_once(timeout_sec=0.05)
    return sent


def replay(
    bag: Path,
    speed: float = 1.0,
    topics: Sequence[str] = (),
    clock: bool = False,
    domain_id: int | None = None,
    wait_subscribers: int = 0,
    wait_timeout_s: float = 30.0,
) -> int:
    """Replay; returns the number of messages published."""
    if not speed > 0.0:
        raise ValueError(f"--speed must be > 0, got {speed}")
    contents = read_bag(bag)
    wanted, messages = _selected(bag, contents, topics, clock)
    context = Context()
    with StopFlag() as stop:
        rclpy.init(
            context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO
        )
        try:
            node = Node("dp_hil_replay", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            pubs = {
                t: node.create_publisher(
                    message_class(contents.topics[t].type), t, qos_profile(contents.topics[t].qos)
                )
                for t in wanted
            }
            clock_pub = node.create_publisher(Clock, CLOCK, 10) if clock else None
            _wait_for_subscribers(executor, pubs, wait_subscribers, wait_timeout_s, stop)
            sent = _play(executor, messages, pubs, clock_pub, speed, stop)
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
    return sent
