"""Recorder node: every topic of the vessel's namespace plus /clock and /diagnostics, raw CDR
straight into a rosbag2 MCAP bag (no decode/encode on the hot path).

QoS is adapted to the publishers found on each topic (a reliable subscription gets nothing from
a best-effort publisher; a transient-local one would not match a volatile publisher): reliable
only if every publisher is, transient-local only if every publisher is. Log time is the DDS
receive time, publish time the source time. New topics are picked up while recording.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo

from dp_hil.bag.bagfile import BagWriter, QosDict, qos_dict
from dp_hil.node_params import RECORDER, RecorderSettings
from dp_hil.ros.node import OK, DpNode, run_node
from dp_hil.ros.qos import LOSSLESS_READER_DEPTH
from dp_hil.ros.topics import CLOCK, DIAGNOSTICS

GLOBAL_TOPICS = (CLOCK, DIAGNOSTICS)
# Reader queue: deep enough to ride out a lagging process and transient-local history bursts.
READER_DEPTH = LOSSLESS_READER_DEPTH


def message_class(type_name: str) -> type:
    """`geometry_msgs/msg/PoseStamped` -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)  # type: ignore[no-any-return]


def adapted_qos(publishers: Sequence[TopicEndpointInfo]) -> QoSProfile:
    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=READER_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def offered(p: TopicEndpointInfo) -> QosDict:
    q = p.qos_profile
    return qos_dict(
        "reliable" if q.reliability == ReliabilityPolicy.RELIABLE else "best_effort",
        "transient_local" if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile",
        int(q.depth),
        "keep_all" if q.history == HistoryPolicy.KEEP_ALL else "keep_last",
    )


class RecorderNode(DpNode[RecorderSettings]):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", RECORDER, **kwargs)
        s = self.settings
        self._bag = BagWriter(
            Path(s.output), s.flush_period_s, {"dp_hil": {"run_info": s.run_info}}
        )
        self._recorded: dict[str, Any] = {}
        self._skipped: dict[str, str] = {}
        self.create_timer(0.25, self._discover, clock=self.steady)
        self.create_timer(min(0.1, s.flush_period_s), self._bag.maybe_flush, clock=self.steady)
        self.get_logger().info(f"recording to {self._bag.path}")

    def _wanted(self, topic: str) -> bool:
        if self.settings.topics:
            return topic in self.settings.topics
        ns = self.get_namespace().rstrip("/") + "/"
        return topic in GLOBAL_TOPICS or (ns != "/" and topic.startswith(ns))

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # QoS is only known once a publisher exists
            if len(types) != 1:
                self._skip(topic, f"several types {types}")
                continue
            try:
                msg_type = message_class(types[0])
            except (ImportError, AttributeError, ValueError) as exc:
                self._skip(topic, f"type {types[0]} not importable ({exc})")
                continue
            self._bag.add_topic(
                topic,
                types[0],
                [offered(p) for p in publishers],
                str(publishers[0].topic_type_hash),
            )
            self._recorded[topic] = self.create_subscription(
                msg_type, topic, self._writer_for(topic), adapted_qos(publishers), raw=True
            )

    def _skip(self, topic: str, why: str) -> None:
        if self._skipped.get(topic) != why:
            self._skipped[topic] = why
            self.get_logger().warning(f"not recording {topic}: {why}")

    def _writer_for(self, topic: str) -> Callable[[bytes, dict[str, int]], None]:
        write = self._bag.write

        def record(data: bytes, info: dict[str, int]) -> None:
            write(
                topic,
                data,
                info.get("received_timestamp") or time.time_ns(),
                info.get("source_timestamp"),
            )

        return record

    def health(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {
            "bag": str(self._bag.path),
            "recording": ",".join(sorted(self._recorded)),
            "flushes": self._bag.flushes,
        }
        values.update({f"count[{t}]": info.count for t, info in self._bag.topics.items()})
        return OK, f"{len(self._recorded)} topics", values

    def on_shutdown(self) -> None:
        self._bag.close()
        total = sum(t.count for t in self._bag.topics.values())
        self.get_logger().info(f"closed {self._bag.path}: {total} messages")


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(RecorderNode, args))


if __name__ == "__main__":
    main()
