"""Recorder node: every topic of the vessel's namespace plus /clock and /diagnostics, raw CDR
straight into a rosbag2 MCAP bag (no decode/encode on the hot path). A managed node:
configure opens the bag and records every topic as it is discovered (a latched setpoint is
there before anything else); activate succeeds once every topic of the `topics` list is
subscribed and matched (so a launcher can start the plant knowing nothing is missed);
deactivate flushes; stopping the process drains what DDS still holds, then closes the bag.

QoS is adapted to the publishers found on each topic (a reliable subscription gets nothing from
a best-effort publisher; a transient-local one would not match a volatile publisher): reliable
only if every publisher is, transient-local only if every publisher is. Log time is the DDS
receive time, publish time the source time. New topics are picked up while recording.

Full disk (dp_hil.bag.bagfile): the bag is closed early, valid and indexed, with everything up to
then; the recorder stays up, reports ERROR on /diagnostics (bag_closed_early: the cause) and
counts what it no longer records; the launcher stops or continues the run by its policy.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, cast

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo

from dp_hil.bag.bagfile import BagWriter, QosDict, qos_dict
from dp_hil.bag.params import RECORDER, RecorderSettings
from dp_hil.ros.node import ERROR, OK, DpNode, run_node
from dp_hil.ros.qos import LOSSLESS_READER_DEPTH
from dp_hil.ros.topics import CLOCK, DIAGNOSTICS, message_class

GLOBAL_TOPICS = (CLOCK, DIAGNOSTICS)
# Reader queue: deep enough to ride out a lagging process and transient-local history bursts.
READER_DEPTH = LOSSLESS_READER_DEPTH
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 5.0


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
        self._bag: BagWriter | None = None
        self._recorded: dict[str, Any] = {}
        self._skipped: dict[str, str] = {}
        self._last_write = 0.0
        self._timers: list[Any] = []

    def configure(self) -> None:
        s = self.settings
        self._bag = BagWriter(
            Path(s.output),
            s.flush_period_s,
            {"dp_hil": {"run_info": s.run_info}},
            reserve_bytes=round(s.reserve_mb * 2**20),
            min_free_bytes=round(s.min_free_mb * 2**20),
        )
        self._early: str | None = None
        self._timers = [
            self.create_timer(0.25, self._discover, clock=self.steady),
            self.create_timer(min(0.1, s.flush_period_s), self._maybe_flush, clock=self.steady),
        ]
        self._discover()
        self.log.info(f"recording to {self._bag.path}")

    def _maybe_flush(self) -> None:
        if self._bag is not None:
            self._bag.maybe_flush()
            self._notice_early_close()

    def _notice_early_close(self) -> None:
        bag = self._bag
        if bag is not None and bag.closed_early is not None and self._early is None:
            self._early = bag.closed_early
            total = sum(t.count for t in bag.topics.values())
            self.log.error(
                f"bag closed early: {bag.closed_early}; {bag.path} holds {total} messages, "
                "nothing more is recorded"
            )
            self.publish_diagnostics()

    def unmatched(self) -> list[str]:
        """Listed topics not yet subscribed, or subscribed with no publisher matched."""
        return [
            f"{t} (recorder)"
            for t in self.settings.topics
            if t not in self._recorded or self._recorded[t].get_publisher_count() < 1
        ]

    def deactivate(self) -> None:
        if self._bag is not None:
            self._bag.flush()

    def cleanup(self) -> None:
        for timer in self._timers:
            self.destroy_timer(timer)
        self._timers = []
        for sub in self._recorded.values():
            self.destroy_subscription(sub)
        self._recorded = {}
        self._close()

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
            assert self._bag is not None
            self._bag.add_topic(
                topic,
                types[0],
                [offered(p) for p in publishers],
                str(publishers[0].topic_type_hash),
            )
            self._recorded[topic] = self.create_subscription(
                msg_type,
                topic,
                cast(Callable[[bytes], None], self._writer_for(topic)),
                adapted_qos(publishers),
                raw=True,
            )

    def _skip(self, topic: str, why: str) -> None:
        if self._skipped.get(topic) != why:
            self._skipped[topic] = why
            self.log.warning(f"not recording {topic}: {why}")

    def _writer_for(self, topic: str) -> Callable[[bytes, dict[str, int]], None]:
        assert self._bag is not None
        write = self._bag.write

        def record(data: bytes, info: dict[str, int]) -> None:
            self._last_write = time.monotonic()
            write(
                topic,
                data,
                info.get("received_timestamp") or time.time_ns(),
                info.get("source_timestamp"),
            )
            if self._early is None and self._bag is not None and self._bag.closed_early:
                self._notice_early_close()

        return record

    def health(self) -> tuple[int, str, dict[str, Any]]:
        if self._bag is None:
            return OK, "no bag open", {}
        values: dict[str, Any] = {"bag": str(self._bag.path), "flushes": self._bag.flushes}
        values.update({f"count[{t}]": info.count for t, info in self._bag.topics.items()})
        if self._bag.closed_early is not None:
            values["bag_closed_early"] = self._bag.closed_early
            values["not_recorded"] = self._bag.not_recorded
            return ERROR, f"bag closed early: {self._bag.closed_early}", values
        return OK, f"{len(self._recorded)} topics", values

    def drain(self, executor: SingleThreadedExecutor) -> None:
        """Take what the publishers' reliable history still delivers: until quiet for
        DRAIN_QUIET_S (at most DRAIN_MAX_S), so a stop right after the run loses nothing."""
        if self._bag is None:
            return
        deadline = time.monotonic() + DRAIN_MAX_S
        self._last_write = max(self._last_write, time.monotonic())
        while time.monotonic() < min(deadline, self._last_write + DRAIN_QUIET_S):
            executor.spin_once(timeout_sec=0.05)

    def finish(self) -> None:
        self._close()

    def _close(self) -> None:
        if self._bag is None:
            return
        bag, self._bag = self._bag, None
        try:
            bag.close()
        except OSError as exc:
            self.log.error(
                f"closing {bag.path} failed ({exc.strerror}); the file holds a valid prefix: "
                "`dp-hil bag repair` completes it"
            )
            return
        total = sum(t.count for t in bag.topics.values())
        lost = (
            f"; {bag.not_recorded} not recorded after it closed early" if bag.closed_early else ""
        )
        self.log.info(f"closed {bag.path}: {total} messages{lost or ''}")


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(RecorderNode, args))


if __name__ == "__main__":
    main()
