"""Recorder node: every topic of the vessel's namespace plus /clock and /diagnostics, raw CDR
straight into a rosbag2 MCAP bag (no decode/encode on the hot path). A managed node:
configure opens the bag and records every topic as it is discovered (a latched setpoint is
there before anything else); activate succeeds once every topic of the `topics` list is
subscribed and matched (so a launcher can start the plant knowing nothing is missed);
deactivate flushes; stopping the process drains what DDS still holds, then closes the bag.

QoS is adapted to the publishers found on each topic (a reliable subscription gets nothing from
a best-effort publisher; a transient-local one would not match a volatile publisher): reliable
only if every publisher is, transient-local only if every publisher is. Log time is the DDS
receive time, or with log_time stamp the sample's own stamp (sim time in lockstep: the bag's
timeline is its data's); publish time is the source time. New topics are picked up while
recording.

Intake in batches: the subscriptions belong to a second node of the process ("intake") that no
executor spins, so no message wakes the recorder; every TAKE_PERIOD_S a timer takes what each
reader queue holds (DDS keeps receiving and acknowledging meanwhile, up to READER_DEPTH per
topic) and writes it in receive-time order. A wake-up per message made the recorder the
graph's largest CPU user, taking a core from the loop (docs/performance.md).

Full disk (dp_hil.bag.bagfile): the bag is closed early, valid and indexed, with everything up to
then; the recorder stays up, reports ERROR on /diagnostics (bag_closed_early: the cause) and
counts what it no longer records; the launcher stops or continues the run by its policy.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo

from dp_hil.bag.bagfile import (
    BagWriter,
    QosDict,
    leading_stamp_ns,
    qos_dict,
    starts_with_stamp,
)
from dp_hil.bag.params import RECORDER, RecorderSettings
from dp_hil.ros.diagnostics import ERROR, OK
from dp_hil.ros.node import DpNode
from dp_hil.ros.process import run_node
from dp_hil.ros.qos import LOSSLESS_READER_DEPTH
from dp_hil.ros.topics import CLOCK, DIAGNOSTICS, message_class

GLOBAL_TOPICS = (CLOCK, DIAGNOSTICS)
# Reader queue: deep enough to ride out a lagging process and transient-local history bursts.
READER_DEPTH = LOSSLESS_READER_DEPTH
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 5.0
# log_time stamp: a stamp this far from the run's (a wall-clock stamp in a sim-time run) is on
# another clock and is logged at the run's newest stamp
OTHER_CLOCK_NS = 3600 * 1_000_000_000
HOLD_MAX = 20_000  # log_time stamp: messages held for the first /clock at most
TAKE_PERIOD_S = 0.02  # 50 takes/s: ~70 messages per topic per take at 250 samples/s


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
        # the readers' node: not spun (global arguments off: the command line's node-name remap
        # would give it the recorder's name)
        self._intake = Node(
            f"{self.get_name()}_intake",
            namespace=self.get_namespace(),
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
        )
        self._bag: BagWriter | None = None
        self._recorded: dict[str, Any] = {}
        self._skipped: dict[str, str] = {}
        self._last_write = 0.0
        self._timers: list[Any] = []
        self._stamped: set[str] = set()  # recorded topics whose messages start with a stamp
        self._sim_ns: int | None = None  # the clock's newest time (log_time stamp)
        self._held: list[tuple[int, int, str, bytes]] = []  # before the first /clock
        self._clockless = False  # log_time stamp without a /clock: receive times after all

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
            self.create_timer(TAKE_PERIOD_S, self._take, clock=self.steady),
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
            self._intake.destroy_subscription(sub)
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
            if starts_with_stamp(types[0]):
                self._stamped.add(topic)
            self._recorded[topic] = self._intake.create_subscription(
                msg_type, topic, _never_called, adapted_qos(publishers), raw=True
            )

    def _skip(self, topic: str, why: str) -> None:
        if self._skipped.get(topic) != why:
            self._skipped[topic] = why
            self.log.warning(f"not recording {topic}: {why}")

    def _take(self) -> int:
        """Write what every reader queue holds, in receive-time order; returns how many."""
        if self._bag is None:
            return 0
        batch: list[tuple[int, int, str, bytes]] = []
        for topic, sub in self._recorded.items():
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    data, info = taken
                    received = info.get("received_timestamp") or time.time_ns()
                    batch.append((received, info.get("source_timestamp") or received, topic, data))
        if not batch:
            return 0
        self._last_write = time.monotonic()
        batch.sort(key=lambda m: m[0])
        write = self._bag.write
        if self.settings.log_time == "stamp":
            for message in batch:
                self._write_on_stamps(*message)
        else:
            for received, source, topic, data in batch:
                write(topic, data, received, source)
        if self._early is None and self._bag.closed_early:
            self._notice_early_close()
        return len(batch)

    def _write_on_stamps(self, received: int, source: int, topic: str, data: bytes) -> None:
        """log_time stamp: a message is logged at its own stamp, or at the clock's newest
        time if it has none or one on another clock (a wall-clock stamp in a sim-time run).
        What comes before the first /clock waits for it (the run's time is unknown until
        then); at the end, without any clock, it is logged at its receive time."""
        assert self._bag is not None
        if self._clockless:
            self._bag.write(topic, data, received, source)
            return
        if topic == CLOCK:
            stamp = leading_stamp_ns(data)
            if stamp is not None:
                self._sim_ns = stamp if self._sim_ns is None else max(self._sim_ns, stamp)
        if self._sim_ns is None:
            if len(self._held) < HOLD_MAX:
                self._held.append((received, source, topic, data))
                return
            self.log.warning(  # no /clock (not a lockstep graph): fall back to receive times
                f"log_time stamp: no /clock in {HOLD_MAX} messages; logging at receive times"
            )
            self._clockless = True
            for late in [*self._held, (received, source, topic, data)]:
                self._bag.write(late[2], late[3], late[0], late[1])
            self._held = []
            return
        if self._held:
            held, self._held = self._held, []
            for _, sent, name, cdr in held:
                self._bag.write(name, cdr, self._stamp_time(name, cdr), sent)
        self._bag.write(topic, data, self._stamp_time(topic, data), source)

    def _stamp_time(self, topic: str, data: bytes) -> int:
        assert self._sim_ns is not None
        stamp = leading_stamp_ns(data) if topic in self._stamped else None
        if stamp is not None and abs(stamp - self._sim_ns) < OTHER_CLOCK_NS:
            return stamp
        return self._sim_ns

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

    def drain(self, executor: Executor) -> None:
        """Take what the publishers' reliable history still delivers: until quiet for
        DRAIN_QUIET_S (at most DRAIN_MAX_S), so a stop right after the run loses nothing."""
        if self._bag is None:
            return
        deadline = time.monotonic() + DRAIN_MAX_S
        self._last_write = max(self._last_write, time.monotonic())
        while time.monotonic() < min(deadline, self._last_write + DRAIN_QUIET_S):
            if not self._take():
                executor.spin_once(timeout_sec=0.05)

    def finish(self) -> None:
        self._take()
        self._close()
        self._intake.destroy_node()

    def _close(self) -> None:
        if self._bag is None:
            return
        for received, source, topic, data in self._held:  # no clock came: receive times
            self._bag.write(topic, data, received, source)
        self._held = []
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


def _never_called(msg: Any) -> None:
    """The intake node is not spun: its subscriptions are read by RecorderNode._take."""


def main(args: Sequence[str] | None = None) -> None:
    raise SystemExit(run_node(RecorderNode, args))


if __name__ == "__main__":
    main()
