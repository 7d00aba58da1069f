"""Recording: bag round trip, independent readers, analysis, crash safety, replay."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from dp_hil.analysis.report import analyze_bag
from dp_hil.analysis.runs import load_run, reestimate
from dp_hil.bag.bagfile import (
    RESERVE_FILE,
    BagWriter,
    leading_stamp_ns,
    read_bag,
    repair,
    type_hash,
)
from dp_hil.graph.launcher import RunResult, run_graph
from dp_hil.graph.lifecycle import ManagedGraph
from dp_hil.graph.processes import ros_environment, start_node
from dp_hil.ros.conversions import stamp_ns, wrench_msg
from dp_hil.ros.qos import CHAIN_QOS
from dp_hil.ros.topics import expected_counts
from dp_hil.scenario.params_file import params_file_data, params_yaml
from dp_hil.scenario.scenario import load_scenario
from test.paths import SCENARIOS
from test.ros_helpers import private_context, spin_until

pytestmark = pytest.mark.graph
PAPER = SCENARIOS / "paper.yaml"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    domain = int(os.environ["ROS_DOMAIN_ID"])
    scn = load_scenario(PAPER).with_timing(duration_s=3.0)
    return run_graph(
        scn, "lockstep", tmp_path_factory.mktemp("rec") / "run", domain, "/rec", progress=None
    )


def test_bag_round_trip_gives_the_live_counts_and_metrics(recorded: RunResult) -> None:
    run = load_run(recorded.out_dir / "bag")
    assert run.complete and run.namespace == "/rec" and run.mode == "lockstep"
    assert not (recorded.out_dir / "bag" / RESERVE_FILE).exists()  # closed: its room given back
    steps = len(recorded.trajectory.t) - 1
    params = load_scenario(PAPER).graph_parameters("lockstep")
    for topic, count in expected_counts(steps, params).items():
        assert run.counts[f"/rec/{topic}"] == count == recorded.counts[topic], topic
    assert run.counts["/clock"] == steps + 1  # one /clock per sample published by the plant
    assert run.metrics() == {k: v for k, v in recorded.metrics.items() if k != "graph"}
    np.testing.assert_array_equal(run.trajectory.eta, recorded.trajectory.eta)
    np.testing.assert_array_equal(run.eta_d, [10.0, 10.0, 0.0])
    # a lockstep bag is logged on sim time: every sample at its own stamp, from 0 on
    contents = read_bag(recorded.out_dir / "bag")
    chain = [m for m in contents.messages if m.topic in {f"/rec/{t}" for t in recorded.counts}]
    assert chain and all(m.log_time == leading_stamp_ns(m.data) for m in chain)
    assert min(m.log_time for m in contents.messages) == 0
    assert max(m.log_time for m in contents.messages) == 3_000_000_000


def test_bag_is_read_by_rosbags_and_by_the_mcap_library(recorded: RunResult) -> None:
    bag = recorded.out_dir / "bag"
    ours = read_bag(bag)
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/rec/state/pose" and counts[conn.topic] == 1:
                pose = reader.deserialize(raw, conn.msgtype)
                assert (pose.pose.position.x, pose.pose.position.y) == (5.0, 5.0)
                assert pose.header.frame_id == "world_ned"
    assert counts == {t: i.count for t, i in ours.topics.items()}
    with (bag / "bag_0.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        commands = [m for *_, m in reader.iter_decoded_messages(topics=["/rec/thrust/command"])]
        summary = reader.get_summary()
    assert len(commands) == counts["/rec/thrust/command"]
    assert list(commands[0].name) == ["stern_port", "stern_starboard", "bow"]
    channel = next(c for c in summary.channels.values() if c.topic == "/rec/state/pose")
    assert channel.message_encoding == "cdr"
    assert summary.schemas[channel.schema_id].encoding == "ros2msg"
    assert channel.metadata["topic_type_hash"] == type_hash("geometry_msgs/msg/PoseStamped")
    qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
    assert qos[0]["reliability"] == "reliable" and qos[0]["durability"] == "transient_local"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == sum(counts.values())
    # Jazzy's canonical "infinite" durations, not the Foxy-era {2147483647, 4294967295}
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        assert qos[0][key] == {"sec": 9223372036, "nsec": 854775807}, key
    # the rosbag2 metadata record: the distro and the whole metadata.yaml, in the .mcap itself
    with (bag / "bag_0.mcap").open("rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert records["rosbag2"]["ROS_DISTRO"] == "jazzy"
    assert records["rosbag2"]["serialized_metadata"] == (bag / "metadata.yaml").read_text()


def test_a_bag_converted_to_sqlite3_is_analysed_like_its_mcap_original(
    recorded: RunResult, tmp_path: Path
) -> None:
    converted = tmp_path / "as_sqlite3"
    convert = Path(sys.executable).with_name("rosbags-convert")
    cmd = [str(convert), "--src", str(recorded.out_dir / "bag"), "--dst", str(converted)]
    subprocess.run([*cmd, "--dst-storage", "sqlite3"], check=True, capture_output=True)
    assert list(converted.glob("*.db3")) and not list(converted.glob("*.mcap"))
    original, again = load_run(recorded.out_dir / "bag"), load_run(converted)
    assert again.counts == original.counts
    np.testing.assert_array_equal(again.trajectory.eta, original.trajectory.eta)
    assert again.metrics() == original.metrics()
    analyze = ["analyze", str(converted), "--json", "--out", str(tmp_path)]
    out = subprocess.run([sys.executable, "-m", "dp_hil", *analyze], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == original.metrics()


def test_analysis_writes_the_papers_figures_and_a_report(
    recorded: RunResult, tmp_path: Path
) -> None:
    _, metrics, report = analyze_bag(recorded.out_dir / "bag", tmp_path, [2.0])
    names = [
        "fig2_offsets.png",
        "fig3_velocities.png",
        "fig4_forces.png",
        "fig5_trajectory.png",
        "fig6_disturbance.png",
        "observer_reestimate.png",
    ]
    text = report.read_text()
    for name in names:
        png = tmp_path / "figures" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
        assert f"figures/{name}" in text
    assert "gains.K0" in text and "final_position_error_m" in text
    assert set(metrics["observer_reestimate"]) == {"2"}
    # figures to meaningful digits: no float artefacts like 22.040000000000003
    assert not re.search(r"\d\.\d*0000000\d", text), text


def test_report_numbers_are_rounded_to_six_significant_digits() -> None:
    from dp_hil.analysis.report import readable

    assert readable(22.040000000000003) == 22.04
    assert readable({"a": [0.1 + 0.2, 3], "b": "x"}) == {"a": [0.3, 3], "b": "x"}
    assert readable(1.234567891e-12) == 1.23457e-12


def test_offline_observer_with_the_recorded_gain_reproduces_the_recorded_estimate(
    recorded: RunResult,
) -> None:
    run = load_run(recorded.out_dir / "bag")
    same = reestimate(run, np.diag([5.0, 5.0, 5.0]))
    np.testing.assert_allclose(same, run.trajectory.d_hat, rtol=0, atol=1e-12)
    # a smaller gain converges more slowly: eq (10), d_tilde ~ exp(-K0 t)
    slow = reestimate(run, np.diag([2.0, 2.0, 2.0]))
    k = int(np.searchsorted(run.trajectory.t, 1.0))
    err = lambda d: np.linalg.norm(d[k] - run.trajectory.d_true[k])  # noqa: E731
    assert err(slow) > 5 * err(same)


def test_killed_recorder_leaves_a_readable_bag_that_repair_completes(
    tmp_path: Path, domain_id: int
) -> None:
    bag_dir = tmp_path / "bag"
    params = tmp_path / "params.yaml"
    params.write_text(
        params_yaml(
            params_file_data(
                {
                    "recorder": {
                        "output": str(bag_dir),
                        "topics": ["/crash/thrust/applied"],
                        "flush_period_s": 0.5,
                        "run_info": "",
                    }
                },
                "/crash",
            )
        )
    )
    proc = start_node("recorder", "/crash", params, ros_environment(domain_id), tmp_path)
    published = 0
    try:
        with private_context(domain_id) as ctx:
            node = Node("crash_probe", namespace="/crash", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            pub = node.create_publisher(WrenchStamped, "thrust/applied", CHAIN_QOS)
            # configure opens the bag and records what it discovers (a lifecycle client call)
            graph = ManagedGraph(node, ["recorder"], lambda: executor.spin_once(timeout_sec=0.02))
            graph.wait_for_services(time.monotonic() + 30.0)
            assert graph.transition("recorder", "configure", time.monotonic() + 10.0)
            assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 30.0), proc.tail()
            for k in range(300):  # 3 s at 100 Hz
                pub.publish(wrench_msg([float(k), 0.0, 0.0], k))
                published += 1
                executor.spin_once(timeout_sec=0.0)
                time.sleep(0.01)
            spin_until(executor, lambda: False, 0.2)
            os.killpg(proc.popen.pid, signal.SIGKILL)
            proc.popen.wait(timeout=10)
            executor.shutdown()
            node.destroy_node()
    finally:
        if proc.popen.poll() is None:
            os.killpg(proc.popen.pid, signal.SIGKILL)
        proc.log.close()
    assert not (bag_dir / "metadata.yaml").exists()
    killed = read_bag(bag_dir)
    assert not killed.complete
    stamps = [stamp_ns(_wrench(m.data)) for m in killed.messages]
    assert stamps == list(range(len(stamps)))  # an intact prefix, in order
    lost = published - len(stamps)
    assert 0 <= lost <= 100, f"lost {lost} of {published} (more than 1 s at 100 Hz)"
    assert (bag_dir / RESERVE_FILE).exists()  # the killed recorder's room to close, left
    kept, backup = repair(bag_dir)
    assert kept == len(stamps) and backup.exists()
    assert not (bag_dir / RESERVE_FILE).exists()  # a complete bag needs none
    repaired = read_bag(bag_dir)
    assert repaired.complete and len(repaired.messages) == kept
    with AnyReader([bag_dir], default_typestore=TYPESTORE) as reader:
        assert sum(1 for _ in reader.messages()) == kept


def _wrench(data: bytes) -> WrenchStamped:
    from rclpy.serialization import deserialize_message

    return deserialize_message(data, WrenchStamped)


def test_replay_is_received_message_for_message_by_another_process(
    recorded: RunResult, domain_id: int
) -> None:
    bag = recorded.out_dir / "bag"
    topics = {"/rec/state/pose": PoseStamped, "/rec/thrust/command": JointState}
    expected = {t: [m.data for m in read_bag(bag).by_topic(t)] for t in topics}
    with private_context(domain_id) as ctx:
        node = Node("replay_probe", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        got: dict[str, list[bytes]] = {t: [] for t in topics}
        volatile = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, msg_type in topics.items():
            node.create_subscription(msg_type, topic, got[topic].append, volatile, raw=True)
        replay = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "dp_hil",
                "replay",
                str(bag),
                "--speed",
                "4",
                "--topics",
                *topics,
                "--wait-subscribers",
                "1",
                "--domain-id",
                str(domain_id),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            done = spin_until(
                executor, lambda: all(len(got[t]) >= len(expected[t]) for t in topics), 60.0
            )
            out, _ = replay.communicate(timeout=30)
        finally:
            if replay.poll() is None:
                replay.kill()
        assert done, out
        assert replay.returncode == 0, out
        for topic in topics:
            assert got[topic] == expected[topic], topic
        executor.shutdown()
        node.destroy_node()


def test_bag_writer_never_overwrites(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "x").write_text("data")
    with pytest.raises(ValueError, match="exists and is not empty; not overwriting"):
        BagWriter(tmp_path / "bag")


def test_every_truncation_point_of_a_real_bag_reads_and_repairs_without_losing_the_input(
    recorded: RunResult, tmp_path: Path
) -> None:
    """Every chunk boundary (and a byte either side, and the middle) and 60 other offsets of
    the recorded bag: read_bag gives what is whole (or one ValueError when nothing is), repair
    writes a complete bag the mcap library reads back with as many messages, and keeps the
    truncated input byte for byte."""
    from dp_hil.bag.bagfile import mcap_path

    source = mcap_path(recorded.out_dir / "bag")
    data = source.read_bytes()
    with source.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes  # type: ignore[union-attr]
    assert len(chunks) >= 3
    points = set()
    for c in chunks:
        start, end = c.chunk_start_offset, c.chunk_start_offset + c.chunk_length
        points |= {start - 1, start, start + 1, (start + end) // 2, end - 1, end, end + 1}
    rng = np.random.default_rng(7)
    points |= {int(x) for x in rng.integers(0, len(data), 60)}
    points = {p for p in points if 0 <= p < len(data)}
    unreadable = 0
    for i, cut in enumerate(sorted(points)):
        bag = tmp_path / f"cut{i}"
        bag.mkdir()
        (bag / "bag_0.mcap").write_bytes(data[:cut])
        try:
            contents = read_bag(bag)
        except ValueError as exc:  # nothing whole at all: said in one line
            assert "not a readable MCAP file" in str(exc)
            unreadable += 1
            continue
        assert not contents.complete
        kept, backup = repair(bag)
        assert kept == len(contents.messages)
        assert backup.read_bytes() == data[:cut]  # the input is never destroyed
        with (bag / "bag_0.mcap").open("rb") as f:
            assert sum(1 for _ in make_reader(f).iter_messages()) == kept
        assert read_bag(bag).complete
    assert unreadable < len(points) / 2, (unreadable, len(points))


@pytest.mark.parametrize(
    "argv",
    [["analyze", "{p}"], ["bag", "info", "{p}"], ["bag", "repair", "{p}"], ["replay", "{p}"]],
)
def test_a_wrong_path_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    from dp_hil.cli import main

    missing = tmp_path / "no_such_bag"
    assert main([a.format(p=missing) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [f"dp-hil {argv[0]}: error: {missing}: No such file or directory"]


def test_an_invalid_recorded_record_is_skipped_and_counted_not_fatal(
    recorded: RunResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The recorded bag again, plus a thrust command with a NaN effort and a record that is not
    CDR at all: analysis skips both, says so, and gives the same metrics as the clean bag."""
    from rclpy.serialization import serialize_message

    from dp_hil.cli import main
    from dp_hil.ros.conversions import joint_state_msg

    clean = read_bag(recorded.out_dir / "bag")
    bag = tmp_path / "bag"
    writer = BagWriter(bag, metadata=clean.metadata)
    for t in clean.topics.values():
        writer.add_topic(t.name, t.type, t.qos, t.type_hash)
    command = "/rec/thrust/command"
    for m in clean.messages:
        writer.write(m.topic, m.data, m.log_time, m.publish_time)
    names = ["stern_port", "stern_starboard", "bow"]
    bad = joint_state_msg(names, [float("nan"), 0.0, 0.0], 10**12)  # a stamp of no sample
    last = clean.messages[-1].log_time
    writer.write(command, serialize_message(bad), last + 1)
    writer.write(command, b"\x00\x01 not cdr", last + 2)
    writer.close()
    run, metrics, _ = analyze_bag(bag, tmp_path / "out")
    assert run.skipped == {"thrust/command": 2}
    _, reference, _ = analyze_bag(recorded.out_dir / "bag", tmp_path / "ref")
    assert metrics["final_position_error_m"] == reference["final_position_error_m"]
    assert (
        "Invalid records skipped: 2 on thrust/command."
        in (tmp_path / "out" / "report.md").read_text()
    )
    assert main(["analyze", str(bag), "--out", str(tmp_path / "cli")]) == 0
    assert "warning: invalid records skipped: 2 on thrust/command" in capsys.readouterr().err


def test_the_bag_is_made_again_bit_for_bit_from_itself(
    recorded: RunResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The bag alone (its run_info: parameters and provenance) rebuilds the run; in process it
    equals every recorded signal bit for bit (the applied thrusts read back from the wrench as
    the bag holds them); `bag info` prints the provenance."""
    from dp_hil.cli import main

    bag = recorded.out_dir / "bag"
    info = yaml.safe_load((recorded.out_dir / "run_info.yaml").read_text())
    assert info["mode"] == "lockstep" and info["provenance"]["mode"] == "lockstep"
    assert main(["rerun", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "bit-identical: all" in out
    assert main(["bag", "info", str(bag)]) == 0
    assert "provenance: dp_hil " in capsys.readouterr().out
    stranger = tmp_path / "someone_elses"  # the same messages, no dp_hil run info
    contents = read_bag(bag)
    writer = BagWriter(stranger)
    for name, topic in contents.topics.items():
        writer.add_topic(name, topic.type, topic.qos, topic.type_hash)
    for m in contents.messages:
        writer.write(m.topic, m.data, m.log_time)
    writer.close()
    assert main(["rerun", str(stranger)]) == 2
    err = capsys.readouterr().err
    assert "no provenance" in err and "`dp-hil analyze" in err and "replay" in err
