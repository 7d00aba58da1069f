"""A full disk under the bag: the bag is closed early, valid and indexed, and the run stops or
goes on by policy. The disk is a real tmpfs of a few MiB (needs root, as CI runs; skipped with
the reason otherwise), filled by the bag itself or by another writer."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from dp_hil.bag.bagfile import RESERVE_FILE, BagWriter, metadata_counts, read_bag
from test.disk import fill_to

POSE_TYPE = "geometry_msgs/msg/PoseStamped"


def _pose_cdr(k: int) -> bytes:
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    msg = PoseStamped()
    msg.header.stamp.sec = k
    msg.pose.position.x = float(k)
    msg.pose.orientation.w = 1.0
    return bytes(serialize_message(msg))


def _check_valid(bag_dir: Path, expected: int) -> None:
    """Complete, indexed MCAP with `expected` messages, read by three independent readers."""
    path = next(bag_dir.glob("*.mcap"))
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None  # indexed, closed
        assert summary.statistics.message_count == expected
        assert sum(1 for _ in reader.iter_messages()) == expected
    with AnyReader([bag_dir]) as reader:
        assert sum(1 for _ in reader.messages()) == expected
    assert len(read_bag(path).messages) == expected
    assert metadata_counts(bag_dir) == {"/pose": expected}
    assert not (bag_dir / RESERVE_FILE).exists()


def test_a_bag_that_fills_the_disk_is_closed_early_valid_with_everything_before(
    small_disk: Path,
) -> None:
    bag = BagWriter(small_disk / "bag", 0.05, reserve_bytes=256 * 1024, min_free_bytes=0)
    bag.add_topic("/pose", POSE_TYPE, [])
    payload = _pose_cdr(1) + bytes(2000)  # random tail: incompressible, fills 4 MiB soon
    k = 0
    while bag.closed_early is None:
        k += 1
        bag.write("/pose", payload[:8] + os.urandom(len(payload) - 8), k * 1000, None)
        bag.flush()
        assert k < 100_000, "the disk never filled"
    assert "No space left on device" in bag.closed_early
    recorded = bag.topics["/pose"].count
    for _ in range(10):  # after the early close: counted, not written, no exception
        bag.write("/pose", payload, 0, None)
    assert bag.not_recorded == 10
    bag.close()  # idempotent
    _check_valid(small_disk / "bag", recorded)
    assert recorded > 1000  # most of the 4 MiB


def test_free_space_below_the_floor_closes_the_bag_before_the_disk_is_full(
    small_disk: Path,
) -> None:
    bag = BagWriter(small_disk / "bag", 0.05, reserve_bytes=64 * 1024, min_free_bytes=3 << 20)
    bag.add_topic("/pose", POSE_TYPE, [])
    filled = fill_to(small_disk, free_bytes=(3 << 20) + 200_000)
    k = 0
    while bag.closed_early is None:
        k += 1
        bag.write("/pose", _pose_cdr(k) + os.urandom(1000), k, None)
        if k % 20 == 0:
            bag.flush()
        assert k < 100_000
    assert filled > 0 and "disk nearly full" in bag.closed_early
    _check_valid(small_disk / "bag", bag.topics["/pose"].count)


def test_no_room_for_the_reserve_is_a_one_line_error(small_disk: Path) -> None:
    with pytest.raises(ValueError, match=r"no room for the bag's 64 MiB reserve"):
        BagWriter(small_disk / "bag", reserve_bytes=64 << 20)
    assert not (small_disk / "bag" / RESERVE_FILE).exists()
