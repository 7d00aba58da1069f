"""`dp-hil topics`: the topic table with types, QoS and readers, whole or for a scenario's graph."""

from __future__ import annotations

import json

import pytest

from dp_hil.cli import main
from dp_hil.ros.topics import TOPICS
from test.paths import SCENARIOS


def _rows(capsys: pytest.CaptureFixture[str], *args: str) -> list[dict]:
    assert main(["topics", *args, "--json"]) == 0
    rows: list[dict] = json.loads(capsys.readouterr().out)
    return rows


def test_the_whole_table_names_every_topic_and_every_condition(
    capsys: pytest.CaptureFixture[str],
) -> None:
    rows = {r["topic"]: r for r in _rows(capsys)}
    assert len(rows) == len(TOPICS)
    wrench = rows["/cs2/control/wrench"]
    assert wrench["type"] == "geometry_msgs/msg/WrenchStamped"
    assert wrench["publisher"] == "controller"
    assert wrench["readers"] == ["allocator", 'observer (if observer.thrust_source = "commanded")']
    assert wrench["qos"] == "reliable, transient_local, depth 200"
    assert wrench["messages"] == "N+1"
    assert rows["/clock"]["exists"] == 'if plant.mode = "lockstep"'
    assert rows["/cs2/truth/pose"]["control_side_may_read"] is False


def test_a_scenarios_graph_has_its_topics_readers_and_counts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario = str(SCENARIOS / "paper.yaml")
    rows = {r["topic"]: r for r in _rows(capsys, scenario, "--namespace", "/v1")}
    assert rows["/v1/control/wrench"]["readers"] == ["allocator"]  # eq 24: the applied thrust
    assert rows["/v1/thrust/applied"]["readers"] == ["observer"]
    assert "/v1/thrust/allocated" not in rows  # the allocator publishes it only when asked
    assert rows["/v1/state/pose"]["messages"] == "4001"  # 40 s at 100 Hz: states 0..N
    assert "/clock" in rows
    assert "/clock" not in {r["topic"] for r in _rows(capsys, scenario, "--mode", "realtime")}


def test_the_table_prints_one_line_per_topic(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["topics"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == [
        "topic", "type", "publisher", "readers", "qos", "messages", "exists"
    ]  # fmt: skip
    assert len(lines) == len(TOPICS) + 2  # the header, the topics, the note
    assert any(line.startswith("/cs2/sensors/pose ") for line in lines)


def test_a_reader_that_stops_early_gets_no_error() -> None:
    """`dp-hil topics | head -1`: a closed pipe ends the command quietly, exit 0 (here the
    reader has gone before the first write, so every write meets the closed pipe)."""
    import os
    import subprocess
    import sys

    cli = [sys.executable, "-c", "import sys; from dp_hil.cli import main; sys.exit(main())"]
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run([*cli, "topics"], stdout=write_end, stderr=subprocess.PIPE)
    finally:
        os.close(write_end)
    assert done.returncode == 0, done.stderr.decode()
    assert done.stderr.decode() == ""
