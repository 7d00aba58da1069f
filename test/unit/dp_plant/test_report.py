"""The plant's report survives the trip through /diagnostics key/values (strings)."""

from __future__ import annotations

from dp_plant.report import PlantReport


def test_a_report_read_back_from_its_values_is_the_report() -> None:
    report = PlantReport(
        mode="realtime",
        step=42,
        sim_time_s=2.1,
        deadline_misses=3,
        late_latencies=7,
        too_late_latencies=2,
        last_sample_answered=True,
        finished=True,
        implausible="speed 51 beyond 50 m/s",
        pose=(10.0, -2.5, 0.125),
        latency_ms={"latency_p50_ms": 3.5, "tick_late_max_ms": 1.25},
    )
    values = {k: str(v) for k, v in report.to_values().items()}  # what KeyValue carries
    assert values["finished"] == "True" and values["north_m"] == "10.0000"
    assert PlantReport.from_values(values) == report


def test_missing_or_malformed_values_are_the_defaults() -> None:
    report = PlantReport.from_values({"step": "x", "finished": "maybe", "north_m": "1.0"})
    assert report == PlantReport()  # no pose: one of its three keys is there only
    assert "implausible" not in PlantReport().to_values()
