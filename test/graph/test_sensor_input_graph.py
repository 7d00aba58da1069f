"""The loop closed through a vessel's equipment (real processes, real DDS, a real UDP socket):
the plant's sensors leave as NMEA 0183 (or NavSatFix + Imu), the control side's sensor input node
reads them back and the observer estimates from its samples, stamp for stamp the plant's."""

from __future__ import annotations

from pathlib import Path

import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.serialization import deserialize_message

from dp_hil.bag.bagfile import read_bag
from dp_hil.graph.graph_run import RunError
from dp_hil.graph.launcher import run_graph
from dp_hil.ros.conversions import eta_from_sensor_pose, stamp_ns
from dp_hil.scenario.scenario import load_scenario
from dp_hil.sim.closed_loop import simulate
from test.paths import SCENARIOS

pytestmark = pytest.mark.graph


@pytest.mark.parametrize(
    ("source", "position_m"),
    [("nmea", 2e-4), ("navsat", 1e-8)],  # GGA's 1e-7 minutes of latitude; the geodesy
)
def test_the_paper_holds_through_the_vessels_equipment(
    tmp_path: Path, domain_id: int, source: str, position_m: float
) -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=2.0, rate_hz=50.0)
    run = run_graph(scn, "lockstep", tmp_path, domain_id, progress=None, sensor_input=source)
    assert run.exit_codes == dict.fromkeys(run.exit_codes, 0)
    assert run.counts["input/pose"] == scn.steps + 1
    bag = read_bag(next((tmp_path / "bag").glob("*.mcap")))
    by_topic: dict[str, list[PoseWithCovarianceStamped]] = {}
    for m in bag.messages:
        if m.topic in ("/cs2/sensors/pose", "/cs2/input/pose"):
            by_topic.setdefault(m.topic, []).append(
                deserialize_message(m.data, PoseWithCovarianceStamped)
            )
    sent, read = by_topic["/cs2/sensors/pose"], by_topic["/cs2/input/pose"]
    assert [stamp_ns(m) for m in read] == [stamp_ns(m) for m in sent]
    for a, b in zip(sent, read, strict=True):
        eta_a, eta_b = eta_from_sensor_pose(a), eta_from_sensor_pose(b)
        assert eta_a is not None and eta_b is not None
        assert abs(eta_a[:2] - eta_b[:2]).max() < position_m
    # the closed loop itself: the in-process loop's within what the sensor path rounds
    ref = simulate(scn)
    deviation = run.trajectory.max_deviation(ref)
    assert deviation["eta"] < 10 * position_m + 1e-9
    if source == "nmea":
        assert any(m.topic == "/cs2/nmea/sentences" for m in bag.messages)
    else:
        topics = {m.topic for m in bag.messages}
        assert {"/cs2/gnss/fix", "/cs2/imu/data"} <= topics


def test_the_commands_reach_the_plant_as_a_dp_computers_datagrams(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=2.0, rate_hz=50.0)
    run = run_graph(scn, "lockstep", tmp_path, domain_id, progress=None, commands_udp=True)
    assert run.exit_codes == dict.fromkeys(run.exit_codes, 0)
    assert run.counts["thrust/command"] == scn.steps + 1
    # the datagram carries each thrust bit for bit (repr): the in-process loop's vessel exactly
    # (u_applied is read back from B u through pinv(B): its last bits)
    deviation = run.trajectory.max_deviation(simulate(scn))
    assert deviation["eta"] == 0.0 and deviation["nu"] == 0.0
    assert max(deviation.values()) < 1e-12
    log = (tmp_path / "logs" / "commands_udp.log").read_text()
    assert "DP computer: 127.0.0.1:" in log and "stranger" not in log


def test_a_period_the_nmea_time_cannot_state_is_refused_by_name(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=1.0, rate_hz=40.0)
    with pytest.raises(RunError, match=r"--sensor-input nmea: the loop's period must be whole"):
        run_graph(scn, "lockstep", tmp_path, domain_id, progress=None, sensor_input="nmea")


def test_an_observer_set_to_read_the_input_node_without_one_is_refused_by_name(
    tmp_path: Path, domain_id: int
) -> None:
    scn = load_scenario(SCENARIOS / "paper.yaml").with_timing(duration_s=1.0)
    with pytest.raises(RunError, match=r"no sensor input node would publish it"):
        run_graph(
            scn, "lockstep", tmp_path, domain_id, progress=None,
            param_overrides={"observer": {"sensor_source": "sensor_input"}},
        )  # fmt: skip
