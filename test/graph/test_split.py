"""Two hosts, one loop (`--split netns`): the plant in a "vessel" network namespace, the control
side and the recorder in a "control" one, DDS over UDP across a veth pair. Needs root (CI runs
as root); skipped with the reason otherwise. The namespaces are gone after every run, also
after a failed one."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from dp_hil.graph.launcher import RunError, run_graph
from dp_hil.graph.netns import split_profile, unavailable
from dp_hil.scenario.scenario import load_scenario
from test.paths import SCENARIOS

pytestmark = pytest.mark.graph
PAPER = SCENARIOS / "paper.yaml"
WHY = unavailable()


def _our_namespaces() -> list[str]:
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in listed.splitlines() if line.startswith("dph_")]


def test_the_profile_has_no_shared_memory_and_unicast_peers_only() -> None:
    xml = split_profile("10.231.9.1", "10.231.9.2")
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in xml  # no SHM
    assert "<type>UDPv4</type>" in xml and "SHM" not in xml
    assert "<interfaceWhiteList><address>10.231.9.1</address>" in xml
    peers = xml.split("<initialPeersList>")[1].split("</initialPeersList>")[0]
    assert "10.231.9.2" in peers and "10.231.9.1" in peers
    assert "Multicast" not in xml  # metatraffic on the unicast locator only


@pytest.mark.skipif(bool(WHY), reason=f"--split netns {WHY}")
def test_the_loop_runs_across_the_link_as_on_one_host(tmp_path: Path, domain_id: int) -> None:
    scn = load_scenario(PAPER).with_timing(duration_s=6.0, rate_hz=50.0)
    before = set(_our_namespaces())
    split = run_graph(scn, "realtime", tmp_path / "split", domain_id, "/split", None, split="netns")
    assert set(_our_namespaces()) == before  # both namespaces removed
    one = run_graph(scn, "realtime", tmp_path / "one", domain_id, "/one", None)
    info = split.metrics["graph"]["split"]
    assert info["vessel"]["nodes"] == ["plant"]
    assert set(info["control"]["nodes"]) == {"recorder", "observer", "controller", "allocator"}
    # every sample crossed the veth: at least one sensors/pose datagram per sample each way
    assert info["vessel"]["tx_packets"] >= scn.steps and info["control"]["tx_packets"] >= scn.steps
    assert info["vessel"]["tx_bytes"] == info["control"]["rx_bytes"]
    assert len(split.trajectory.t) == scn.steps + 1
    # the loop keeps its period across the link (a few misses when the machine is busy; how
    # few is the bench's figure, docs/performance.md, not a test's)
    assert split.metrics["graph"]["deadline_misses"] <= 0.05 * scn.steps
    for key in ("final_position_error_m", "position_rms_m", "max_position_error_m"):
        assert abs(split.metrics[key] - one.metrics[key]) < 0.01, key
    assert np.isfinite(split.trajectory.eta).all()


@pytest.mark.skipif(bool(WHY), reason=f"--split netns {WHY}")
def test_a_failed_split_run_leaves_no_namespace(tmp_path: Path, domain_id: int) -> None:
    scn = load_scenario(PAPER).with_timing(duration_s=2.0, rate_hz=50.0)
    before = set(_our_namespaces())
    bad = {"controller": {"not_a_parameter": 1.0}}
    with pytest.raises(RunError, match="not_a_parameter"):
        run_graph(
            scn,
            "realtime",
            tmp_path,
            domain_id,
            "/split_bad",
            None,
            param_overrides=bad,
            split="netns",
        )
    assert set(_our_namespaces()) == before


@pytest.mark.skipif(bool(WHY), reason=f"--split netns {WHY}")
def test_a_lossy_delayed_link_with_a_best_effort_sensor_path(
    tmp_path: Path, domain_id: int
) -> None:
    """The user-space wire between the namespaces: its counters come back, it dropped about the
    set share, the sensor path was best effort end to end (the bag says what was offered), and
    the loop went on across the losses."""
    from dp_hil.bag.bagfile import read_bag
    from dp_hil.graph.link import LinkSpec

    scn = load_scenario(PAPER).with_timing(duration_s=6.0, rate_hz=50.0)
    link = LinkSpec(delay_ms=2.0, jitter_ms=1.0, loss=0.05)
    run = run_graph(
        scn,
        "realtime",
        tmp_path,
        domain_id,
        "/lossy",
        None,
        split="netns",
        link=link,
        sensor_qos="best_effort",
    )
    counters = run.metrics["graph"]["split"]["link"]
    assert counters["setting"] == link.label()
    sent = counters["vessel_sent"] + counters["control_sent"]
    dropped = counters["vessel_dropped"] + counters["control_dropped"]
    assert sent > 2 * scn.steps and 0.02 < dropped / sent < 0.09
    assert counters["vessel_mean_delay_ms"] >= 2.0
    offered = read_bag(tmp_path / "bag").topics["/lossy/sensors/pose"].qos
    assert [q["reliability"] for q in offered] == ["best_effort"]
    assert len(run.trajectory.t) == scn.steps + 1  # the plant's samples are all recorded
    assert run.metrics["final_position_error_m"] < 7.0  # it moved towards the setpoint
    assert set(_our_namespaces()) == set()
