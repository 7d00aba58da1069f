"""A vessel with azimuths through the node graph: the plant's thrust/feedback, the allocator
starting each sample from it, a thruster lost during the run (real processes, real DDS)."""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import numpy as np
import pynmea2
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from dp_hil.bag.bagfile import read_bag
from dp_hil.cli import main
from dp_hil.graph.launcher import run_graph
from dp_hil.ros.conversions import feedback_from_joint_state, stamp_ns
from dp_hil.ros.topics import THRUST_FEEDBACK
from dp_hil.scenario.scenario import (
    load_scenario,
    merged,
    read_scenario_data,
    scenario_from_dict,
)
from dp_hil.sim.closed_loop import simulate
from test.paths import SCENARIOS

pytestmark = pytest.mark.graph


def test_csad_through_the_graph_loses_a_thruster_and_follows_the_in_process_loop(
    tmp_path: Path, domain_id: int
) -> None:
    # CSAD's derived gains: every azimuth saturated or turning for the whole 4 s, where the QP's
    # active set would carry any difference of its inputs' last bits on
    data = merged(read_scenario_data(SCENARIOS / "csad_calm.yaml"), {"duration_s": 4.0})
    scn = scenario_from_dict({**data, "failures": [{"at_s": 2.0, "thrusters": ["t4"]}]})
    run = run_graph(scn, "lockstep", tmp_path, domain_id, "/csad", progress=None)
    ref = simulate(scn)
    traj = run.trajectory
    assert run.exit_codes == dict.fromkeys(run.exit_codes, 0)
    # bit for bit: the pose message carries the heading exactly (dp_common.frames), every
    # other input is a float64 on the wire; t is the stamps' ns over the period's float
    deviation = traj.max_deviation(ref)
    assert deviation.pop("t") < 1e-12
    assert deviation == dict.fromkeys(deviation, 0.0)
    lost = int(2.0 * 50)
    assert np.all(traj.u_applied[lost:, 3] == 0.0) and np.any(traj.u_applied[:lost, 3] != 0.0)
    # the feedback in the bag: every sample, t4 left out from the failure on
    bag = read_bag(next((tmp_path / "bag").glob("*.mcap")))
    topic = f"/csad/{THRUST_FEEDBACK}"
    feedback = [deserialize_message(m.data, JointState) for m in bag.messages if m.topic == topic]
    assert len(feedback) == scn.steps + 1
    t0 = stamp_ns(feedback[0])
    names = scn.plant.config.thruster_names
    for msg in feedback:
        k = round((stamp_ns(msg) - t0) / (scn.dt * 1e9))
        _, angle, available = feedback_from_joint_state(msg, names)
        assert bool(available[3]) == (k <= lost), k  # the period from 2 s on is without t4
        assert np.all(np.isfinite(angle[available]))


def test_csad_in_a_moderate_sea_with_measured_sensors_is_the_in_process_run_bit_for_bit(
    tmp_path: Path, domain_id: int
) -> None:
    # the sea, the noisy and dropping sensors and the wave filter on top of the azimuths' QP;
    # the consequence analysis and the NMEA output beside the loop (neither may change a bit
    # of it)
    scn = load_scenario(SCENARIOS / "csad_moderate.yaml").with_timing(duration_s=8.0)
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    udp.settimeout(0.1)
    sent: list[str] = []
    done = threading.Event()

    def drain() -> None:  # as a DP computer would: all the time (a socket buffer holds ~300)
        while not done.is_set():
            try:
                sent.extend(udp.recv(4096).decode().split())  # a device's sentences, a sample
            except TimeoutError:
                continue

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    run = run_graph(
        scn, "lockstep", tmp_path, domain_id, "/csad", progress=None, consequence_hz=10.0,
        nmea=("127.0.0.1", udp.getsockname()[1]),
    )  # fmt: skip
    ref = simulate(scn)
    assert not np.allclose(ref.eta_hat, ref.eta)  # the estimate is not the truth
    deviation = run.trajectory.max_deviation(ref)
    assert deviation.pop("t") < 1e-12
    assert deviation == dict.fromkeys(deviation, 0.0)
    # its verdicts are in the bag: every single failure's factor of the observer's d_hat
    bag = read_bag(next((tmp_path / "bag").glob("*.mcap")))
    verdicts = [
        s
        for m in bag.messages
        if m.topic == "/diagnostics"
        for s in deserialize_message(m.data, DiagnosticArray).status
        if s.name == "consequence"
    ]
    assert verdicts and all(v.hardware_id == "/csad" for v in verdicts)
    keys = {v.key for v in verdicts[-1].values}
    assert {f"factor[t{i} lost]" for i in range(1, 7)} | {"factor[intact]", "d_hat"} <= keys
    # the sentences a DP computer would get: every one parses and its checksum holds
    done.set()
    reader.join(timeout=5.0)
    udp.close()
    sentences = [pynmea2.parse(text, check=True) for text in sent]
    # and the bag has each as sent: a typed, stamped record (DiagnosticArray, one per sentence)
    recorded = [
        s.message
        for m in bag.messages
        if m.topic == "/csad/nmea/sentences"
        for s in deserialize_message(m.data, DiagnosticArray).status
    ]
    assert set(recorded) <= set(sent) and len(sent) - len(recorded) <= 8  # the bag may close
    # before the last sample's record arrives
    # and the bag's sentences replay through the estimator, open loop (dp-hil nmea-replay)
    replay = tmp_path / "replay"
    argv = [
        "nmea-replay",
        str(tmp_path / "bag"),
        "--scenario",
        str(SCENARIOS / "csad_moderate.yaml"),
    ]
    assert main([*argv, "--out", str(replay)]) == 0
    rows = (replay / "replay.csv").read_text().splitlines()
    assert len(rows) - 1 == sum(1 for text in recorded if text.startswith("$GPGGA"))
    kinds = {s.sentence_type for s in sentences}
    assert {"GGA", "GST", "RMC", "VTG", "ZDA", "HDT", "ROT", "MWV"} <= kinds
    fixes = [s for s in sentences if s.sentence_type == "GGA" and s.gps_qual]
    assert 0 < len(fixes) <= 81  # a 10 Hz sensor over 8 s (the node is best-effort)
