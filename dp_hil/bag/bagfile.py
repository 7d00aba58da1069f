"""rosbag2-compatible MCAP bags: write raw CDR, read (also a killed recorder's file), repair.

Layout, as rosbag2's MCAP storage writes it: a directory with metadata.yaml and <name>_0.mcap;
MCAP profile "ros2", one schema per type ("ros2msg" definition text), one channel per topic with
metadata offered_qos_profiles and topic_type_hash, messages encoded "cdr".

Crash safety: the mcap writer holds the current chunk in memory; BagWriter closes a chunk and
flushes the file at least every `flush_period_s`, so a SIGKILL loses at most that much. The
truncation-tolerant reader returns every message of the complete chunks; `repair` rewrites such
a file as a complete, indexed MCAP (the original kept beside it) and writes metadata.yaml.

Full disk: the writer's bytes go to the file only at a flush, through DurableFile, which keeps
what the disk did not take (the mcap writer never sees a failed write, so no record is cut).
A reserve file (reserve_bytes, made when the bag is opened) guarantees the room to close: when
a flush fails (ENOSPC, EDQUOT, EFBIG, EIO) or the free space falls below min_free_bytes, the
reserve is deleted, the pending bytes written, the summary and metadata.yaml too: the bag is
closed early, valid and indexed, and `closed_early` says why; later messages are counted as
not recorded. If even that fails the file is a valid prefix and `repair` completes it.
No rclpy here: bags are read and repaired on machines without ROS.
"""

from __future__ import annotations

import errno
import os
import shutil
import struct
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import yaml
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

METADATA_FILE = "metadata.yaml"
ROSBAG2_VERSION = 9
FLUSH_PERIOD_S = 0.5
CHUNK_SIZE = 256 * 1024
RESERVE_FILE = ".dp_hil_reserve"  # room kept for closing the bag on a full disk
RESERVE_BYTES = 4 * 1024 * 1024
MIN_FREE_BYTES = 16 * 1024 * 1024
# an OSError of these on writing the bag: the disk (or quota, or file size limit) is exhausted
DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO)
_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

# QoS dictionary as rosbag2 (metadata version 9) writes offered_qos_profiles; an unset
# deadline, lifespan or lease is rmw's RMW_DURATION_INFINITE (INT64_MAX ns), as Jazzy's rosbag2
# writes it (not the Foxy-era {2147483647, 4294967295}).
QosDict = dict[str, Any]
_DURATION_INFINITE = {"sec": 9223372036, "nsec": 854775807}
ROS_DISTRO = "jazzy"


def qos_dict(reliability: str, durability: str, depth: int, history: str = "keep_last") -> QosDict:
    return {
        "history": history,
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(_DURATION_INFINITE),
        "lifespan": dict(_DURATION_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(_DURATION_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def starts_with_stamp(msg_type: str) -> bool:
    """Whether msg_type's CDR starts with a builtin_interfaces/Time (a std_msgs/Header or the
    clock's time), which leading_stamp_ns reads."""
    fields = _TYPESTORE.fielddefs.get(msg_type)
    if not fields or not fields[1]:
        return False
    kind = fields[1][0][1][1]
    return kind in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")


def leading_stamp_ns(cdr: bytes) -> int | None:
    """The builtin_interfaces/Time a message's CDR starts with (after the 4-byte encapsulation
    header); None if too short."""
    if len(cdr) < 12:
        return None
    order = "<" if cdr[1] & 1 else ">"  # encapsulation: CDR_LE = 0x0001
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def message_definition(msg_type: str) -> str:
    """The ros2msg schema text (the type and all it depends on) rosbag2 stores for msg_type."""
    text, _ = _TYPESTORE.generate_msgdef(msg_type, ros_version=2)
    return text


def type_hash(msg_type: str) -> str:
    return _TYPESTORE.hash_rihs01(msg_type)


@dataclass
class TopicInfo:
    name: str
    type: str
    qos: list[QosDict]
    type_hash: str
    count: int = 0


@dataclass
class BagMessage:
    topic: str
    type: str
    log_time: int  # ns, when the recorder received it
    publish_time: int  # ns, when the publisher sent it (source timestamp)
    data: bytes  # CDR


def mcap_path(bag_dir: Path) -> Path:
    files = sorted(bag_dir.glob("*.mcap"))
    if not files:
        raise ValueError(f"{bag_dir}: no .mcap file in the bag directory")
    return files[0]


class DurableFile:
    """A write-only file for the mcap writer: write() only appends to memory, flush() writes to
    the file and keeps whatever the disk refused (a retry goes on where it stopped)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pending = bytearray()
        self._position = 0

    def write(self, data: bytes) -> int:
        self._pending += data
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    @property
    def pending(self) -> int:
        return len(self._pending)

    def flush(self) -> None:
        written = 0
        try:
            with memoryview(self._pending) as view:
                while written < len(view):
                    written += os.write(self._fd, view[written:])
        finally:
            del self._pending[:written]

    def close(self) -> None:
        try:
            self.flush()
        finally:
            os.close(self._fd)


def _reserve(path: Path, size: int) -> None:
    """A file of `size` bytes that really takes room on the disk (zeros written, not sparse)."""
    block = bytes(min(size, 1 << 20))
    with path.open("wb") as f:
        left = size
        while left > 0:
            left -= f.write(block[:left])
        f.flush()
        os.fsync(f.fileno())


class BagWriter:
    """Append raw CDR messages to a new rosbag2 directory; close() writes the summary."""

    def __init__(
        self,
        bag_dir: Path,
        flush_period_s: float = FLUSH_PERIOD_S,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        reserve_bytes: int = RESERVE_BYTES,
        min_free_bytes: int = MIN_FREE_BYTES,
    ) -> None:
        if bag_dir.exists() and any(bag_dir.iterdir()):
            raise ValueError(f"{bag_dir}: bag directory exists and is not empty; not overwriting")
        bag_dir.mkdir(parents=True, exist_ok=True)
        self.bag_dir = bag_dir
        self.path = bag_dir / f"{bag_dir.name}_0.mcap"
        self._reserve = bag_dir / RESERVE_FILE
        self._min_free = min_free_bytes
        if reserve_bytes > 0:
            try:
                _reserve(self._reserve, reserve_bytes)
            except OSError as exc:
                self._reserve.unlink(missing_ok=True)
                raise ValueError(
                    f"{bag_dir}: no room for the bag's {reserve_bytes / 2**20:g} MiB reserve "
                    f"({exc.strerror})"
                ) from exc
        self.closed_early: str | None = None  # why the bag was closed before close()
        self.not_recorded = 0  # messages after an early close
        self._file = DurableFile(self.path)
        self._writer = Writer(
            cast(IO[bytes], self._file), chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD
        )
        self._writer.start(profile="ros2", library="dp_hil")
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, dict(data))
        self._flush_period_s = flush_period_s
        self._last_flush = time.monotonic()
        self.topics: dict[str, TopicInfo] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns = 0
        self.flushes = 0
        self._closed = False

    def add_topic(self, name: str, msg_type: str, qos: list[QosDict], hash_: str = "") -> None:
        if name in self.topics:
            return
        if msg_type not in self._schemas:
            self._schemas[msg_type] = self._writer.register_schema(
                msg_type, "ros2msg", message_definition(msg_type).encode()
            )
        hash_ = hash_ or type_hash(msg_type)
        self._channels[name] = self._writer.register_channel(
            name,
            "cdr",
            self._schemas[msg_type],
            {
                "offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False),
                "topic_type_hash": hash_,
            },
        )
        self.topics[name] = TopicInfo(name, msg_type, qos, hash_)

    def write(
        self, topic: str, data: bytes, log_time: int, publish_time: int | None = None
    ) -> None:
        if self._closed:
            self.not_recorded += 1
            return
        self._writer.add_message(
            self._channels[topic],
            log_time,
            data,
            publish_time if publish_time is not None else log_time,
        )
        self.topics[topic].count += 1
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = max(self.end_ns, log_time)
        self.maybe_flush()

    def maybe_flush(self, now: float | None = None) -> None:
        """Close the open chunk and flush the file if the last flush is flush_period_s old."""
        now = time.monotonic() if now is None else now
        if now - self._last_flush >= self._flush_period_s:
            self.flush(now)

    def flush(self, now: float | None = None) -> None:
        """Close the open chunk and flush the file now; on a full disk, close the bag."""
        if self._closed:
            return
        self._last_flush = time.monotonic() if now is None else now
        free = self._free_bytes()
        if free is not None and free < self._min_free:
            self._close_early(
                f"disk nearly full: {free / 2**20:.1f} MiB free under {self.bag_dir}, less than "
                f"the {self._min_free / 2**20:g} MiB kept free"
            )
            return
        try:
            self._writer.flush()  # the chunk into DurableFile's memory, then to the file
        except OSError as exc:
            if exc.errno not in DISK_FULL:
                raise
            self._close_early(f"writing the bag failed: {exc.strerror} (errno {exc.errno})")
            return
        self.flushes += 1

    def _free_bytes(self) -> int | None:
        try:
            return shutil.disk_usage(self.bag_dir).free
        except OSError:
            return None

    def _close_early(self, reason: str) -> None:
        """Free the reserve and close the bag (summary, metadata) with what it holds."""
        self._reserve.unlink(missing_ok=True)
        try:
            self.close()
        except OSError as exc:
            reason += (
                f"; closing it failed too ({exc.strerror}): the file holds a valid prefix, "
                "`dp-hil bag repair` completes it"
            )
        self.closed_early = reason

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._reserve.unlink(missing_ok=True)  # its room is for this summary and metadata
        text = metadata_yaml(
            self.path.name, list(self.topics.values()), self.start_ns or 0, self.end_ns
        )
        # the record rosbag2's MCAP storage writes (and reads the distro from), with the whole
        # metadata.yaml as newer rosbag2 also keeps it: the .mcap alone describes the bag
        self._writer.add_metadata(
            "rosbag2", {"ROS_DISTRO": ROS_DISTRO, "serialized_metadata": text}
        )
        self._writer.finish()
        # flush, not fsync: the threat is a dying process (the page cache survives it); an
        # fsync of a large bag can take seconds on a busy disk and hold up the run's stop
        self._file.close()
        _write_text(self.bag_dir, text)


def write_metadata(
    bag_dir: Path, file_name: str, topics: Sequence[TopicInfo], start_ns: int, end_ns: int
) -> None:
    """metadata.yaml in rosbag2's format (version 9), as `ros2 bag info` and rosbags read it."""
    _write_text(bag_dir, metadata_yaml(file_name, topics, start_ns, end_ns))


def _write_text(bag_dir: Path, text: str) -> None:
    tmp = bag_dir / (METADATA_FILE + ".tmp")
    tmp.write_text(text)
    tmp.replace(bag_dir / METADATA_FILE)


def metadata_yaml(file_name: str, topics: Sequence[TopicInfo], start_ns: int, end_ns: int) -> str:
    """The text of metadata.yaml (rosbag2 version 9) for a bag of one file."""
    count = sum(t.count for t in topics)
    duration = max(0, end_ns - start_ns)
    info = {
        "rosbag2_bagfile_information": {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [file_name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": t.qos,
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [
                {
                    "path": file_name,
                    "starting_time": {"nanoseconds_since_epoch": start_ns},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }
    }
    return yaml.safe_dump(info, sort_keys=False)


def metadata_counts(bag_dir: Path) -> dict[str, int]:
    """Messages per topic as a closed bag's metadata.yaml states them."""
    path = bag_dir / METADATA_FILE
    try:
        info = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: no readable rosbag2 metadata ({exc})") from exc
    return {
        t["topic_metadata"]["name"]: int(t["message_count"])
        for t in info["topics_with_message_count"]
    }


@dataclass
class BagContents:
    """What a (possibly truncated) bag file holds."""

    topics: dict[str, TopicInfo]
    messages: list[BagMessage]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = True  # False: no MCAP footer, the writer was killed (repair it)

    def by_topic(self, topic: str) -> list[BagMessage]:
        return [m for m in self.messages if m.topic == topic]


def read_bag(bag: Path) -> BagContents:
    """Every message of a bag directory or .mcap file, in file order; tolerant of truncation.
    A rosbag2 directory in another storage (sqlite3, e.g. from `rosbags-convert
    --dst-storage sqlite3` or `ros2 bag record -s sqlite3`) is read through rosbags' reader."""
    if bag.is_dir() and not any(bag.glob("*.mcap")) and any(bag.glob("*.db3")):
        return _read_rosbag2(bag)
    if bag.suffix == ".db3":
        return _read_rosbag2(bag.parent)
    path = mcap_path(bag) if bag.is_dir() else bag
    schemas: dict[int, str] = {}
    channels: dict[int, TopicInfo] = {}
    topics: dict[str, TopicInfo] = {}
    messages: list[BagMessage] = []
    metadata: dict[str, dict[str, str]] = {}
    complete = False
    with path.open("rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel) and record.id not in channels:
                    qos = yaml.safe_load(record.metadata.get("offered_qos_profiles", "[]")) or []
                    info = topics.setdefault(
                        record.topic,
                        TopicInfo(
                            record.topic,
                            schemas.get(record.schema_id, ""),
                            qos,
                            record.metadata.get("topic_type_hash", ""),
                        ),
                    )
                    channels[record.id] = info
                elif isinstance(record, Message):
                    info = channels[record.channel_id]
                    info.count += 1
                    messages.append(
                        BagMessage(
                            info.name,
                            info.type,
                            record.log_time,
                            record.publish_time,
                            bytes(record.data),
                        )
                    )
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    complete = True
        except Exception as exc:
            # a killed writer: the file ends inside a record (or a chunk); keep what came
            # before it
            if not messages and not topics:
                raise ValueError(f"{path}: not a readable MCAP file ({exc})") from exc
    return BagContents(topics, messages, metadata, complete)


def _read_rosbag2(bag_dir: Path) -> BagContents:
    """A rosbag2 bag in any storage rosbags reads, in log-time order (log time is the bag's
    timestamp; it keeps no separate publish time). MCAP metadata (the run's parameters) is not
    carried by such a bag: the analysis then uses the nodes' defaults."""
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    topics: dict[str, TopicInfo] = {}
    messages: list[BagMessage] = []
    try:
        with Reader(bag_dir) as reader:
            for c in reader.connections:
                qos = [_qos_of(q) for q in getattr(c.ext, "offered_qos_profiles", [])]
                topics.setdefault(c.topic, TopicInfo(c.topic, c.msgtype, qos, c.digest))
            for c, timestamp, data in reader.messages():
                topics[c.topic].count += 1
                messages.append(BagMessage(c.topic, c.msgtype, timestamp, timestamp, bytes(data)))
    except ReaderError as exc:
        raise ValueError(f"{bag_dir}: not a readable rosbag2 bag ({exc})") from exc
    return BagContents(topics, messages, {}, True)


def _qos_of(q: Any) -> QosDict:
    """rosbags' Qos record as the QoS dictionary this module writes."""

    def duration(t: Any) -> dict[str, int]:
        return {"sec": int(t.sec), "nsec": int(t.nsec)}

    return {
        "history": q.history.name.lower(),
        "depth": int(q.depth),
        "reliability": q.reliability.name.lower(),
        "durability": q.durability.name.lower(),
        "deadline": duration(q.deadline),
        "lifespan": duration(q.lifespan),
        "liveliness": q.liveliness.name.lower(),
        "liveliness_lease_duration": duration(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
    }


def repair(bag_dir: Path) -> tuple[int, Path]:
    """Rewrite a killed recorder's bag as a complete, indexed MCAP and write metadata.yaml.

    The new file is written beside the original and renamed into place only once it is
    complete; the original is kept as <name>.mcap.orig. A failure (a full disk) leaves the
    original as it was; the recorder's reserve file goes (a complete bag needs no room to
    close). Returns (messages kept, backup path).
    """
    path = mcap_path(bag_dir)
    contents = read_bag(path)
    backup = path.with_name(path.name + ".orig")
    if backup.exists():
        raise ValueError(f"{backup} exists: this bag was repaired before")
    fresh = path.with_name(path.name + ".repairing")
    try:
        _write_repaired(fresh, contents)
    except BaseException:
        fresh.unlink(missing_ok=True)
        raise
    path.rename(backup)
    fresh.rename(path)
    times = [m.log_time for m in contents.messages] or [0]
    write_metadata(bag_dir, path.name, list(contents.topics.values()), min(times), max(times))
    (bag_dir / RESERVE_FILE).unlink(missing_ok=True)  # the killed recorder's room to close
    return len(contents.messages), backup


def _write_repaired(path: Path, contents: BagContents) -> None:
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="dp_hil repair")
        for name, data in contents.metadata.items():
            writer.add_metadata(name, data)
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        for t in contents.topics.values():
            if t.type not in schema_ids:
                schema_ids[t.type] = writer.register_schema(
                    t.type, "ros2msg", message_definition(t.type).encode()
                )
            channel_ids[t.name] = writer.register_channel(
                t.name,
                "cdr",
                schema_ids[t.type],
                {
                    "offered_qos_profiles": yaml.safe_dump(t.qos, sort_keys=False),
                    "topic_type_hash": t.type_hash or type_hash(t.type),
                },
            )
        for m in sorted(contents.messages, key=lambda m: m.log_time):
            writer.add_message(channel_ids[m.topic], m.log_time, m.data, m.publish_time)
        writer.finish()
        f.flush()
        os.fsync(f.fileno())  # whole on disk before it replaces anything
