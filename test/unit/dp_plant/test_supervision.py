"""The realtime plant's supervision pieces without ROS: the command watchdog, the schedule and
its catch-up, the latency figures, the recent samples, the wall clock's drift."""

from __future__ import annotations

import numpy as np
import pytest

from dp_plant.params import TimeoutAction
from dp_plant.supervision import (
    CommandWatchdog,
    LatencyStats,
    Schedule,
    SentSamples,
    Window,
    drift_ns,
    lateness_bounds_ms,
)

HELD = np.array([1.0, 2.0, 0.5])


@pytest.mark.parametrize("action", [TimeoutAction.ZERO, TimeoutAction.HOLD])
def test_the_watchdog_holds_then_fires_on_the_limit_th_period_then_takes_its_action(
    action: TimeoutAction,
) -> None:
    dog = CommandWatchdog(limit=3, action=action)
    for _ in range(2):  # periods 1, 2: the last command held
        u, fired = dog.missed(HELD)
        np.testing.assert_array_equal(u, HELD)
        assert not fired and not dog.tripped
    u, fired = dog.missed(HELD)  # period 3: fires once
    assert fired and dog.tripped and dog.events == 1
    np.testing.assert_array_equal(u, HELD if action == TimeoutAction.HOLD else np.zeros(3))
    u, fired = dog.missed(HELD)
    assert not fired and dog.events == 1 and dog.steps == 2
    assert dog.command_came() == 4  # back after 4 periods without
    assert dog.missing == 0 and not dog.tripped and dog.command_came() == 0


def test_the_schedule_counts_lateness_and_the_periods_a_stall_skipped() -> None:
    sch = Schedule(dt=0.05)
    sch.begin(now=100.0, k=10)
    assert sch.late_ms(100.05, 10) == pytest.approx(0.0, abs=1e-9)  # the tick ending k = 10
    assert sch.late_ms(100.06, 10) == pytest.approx(10.0)
    assert sch.behind(100.0501, 10) == 0
    assert sch.behind(100.3001, 10) == 5  # stalled: the ticks of samples 11..15 never came


def test_a_catch_up_longer_than_its_limit_moves_the_schedule_by_the_rest() -> None:
    sch = Schedule(dt=0.1)
    sch.begin(now=0.0, k=0)
    assert sch.catch_up(periods=30, max_s=10.0) == 30 and sch.start == 0.0
    assert sch.catch_up(periods=250, max_s=10.0) == 100
    assert sch.start == pytest.approx(15.0)  # 150 periods of 0.1 s: the schedule moved


def test_latency_figures_are_percentiles_of_the_window_and_the_max_of_the_run() -> None:
    stats = LatencyStats()
    assert stats.figures() == {}
    for ms in (1.0, 2.0, 3.0, 4.0, 100.0):
        stats.add(ms)
    stats.lateness.extend([0.1, 0.2])
    figures = stats.figures()
    assert figures["latency_p50_ms"] == 3.0 and figures["latency_max_ms"] == 100.0
    assert stats.count == 5 and figures["tick_late_max_ms"] == 0.2


def test_the_window_keeps_the_last_numbers_and_its_percentiles_are_theirs() -> None:
    window = Window(size=4)
    assert len(window) == 0 and window.values().size == 0
    window.extend([9.0, 8.0, 1.0, 2.0, 3.0, 4.0])  # 9 and 8 fall out
    assert len(window) == 4 and sorted(window.values().tolist()) == [1.0, 2.0, 3.0, 4.0]
    stats = LatencyStats(latencies=Window(size=3))
    for ms in (50.0, 1.0, 2.0, 3.0):
        stats.add(ms)
    figures = stats.figures()
    assert figures["latency_p50_ms"] == 2.0 and figures["latency_max_ms"] == 50.0  # run's max


@pytest.mark.parametrize(
    ("rate_hz", "bounds"),
    [(100.0, (2.0, 10.0)), (200.0, (1.0, 5.0)), (10.0, (5.0, 50.0)), (1.0, (5.0, 50.0))],
)
def test_lateness_classes_are_min_of_a_fifth_period_and_5_ms_and_of_a_period_and_50_ms(
    rate_hz: float, bounds: tuple[float, float]
) -> None:
    assert lateness_bounds_ms(1.0 / rate_hz) == pytest.approx(bounds)


def test_a_command_is_counted_late_or_too_late_never_both() -> None:
    stats = LatencyStats(period_s=0.01)  # 100 Hz: late above 2 ms, too late above 10 ms
    for ms in (1.9, 2.0, 2.1, 9.9, 10.0, 10.1, 60.0):
        stats.add(ms)
    assert (stats.count, stats.late, stats.too_late) == (7, 3, 2)  # 2.1, 9.9, 10; 10.1, 60


def test_a_sample_is_answered_once_and_only_recent_ones_are_kept() -> None:
    sent = SentSamples(keep=2)
    sent.add(10, now=1.0)
    sent.add(20, now=2.0)
    sent.add(30, now=3.0)  # 10 forgotten
    assert 10 not in sent and 20 in sent and sent.when(30) == 3.0
    assert sent.answered(20, now=2.5) == pytest.approx(500.0)
    assert sent.answered(20, now=2.6) is None  # once


def test_only_a_drift_beyond_the_limit_re_anchors_the_stamps() -> None:
    assert drift_ns(wall_ns=1_000_400_000, scheduled_ns=1_000_000_000, limit_s=0.5) == 0
    assert drift_ns(wall_ns=11_000_000_000, scheduled_ns=1_000_000_000, limit_s=0.5) == 10**10
    assert drift_ns(wall_ns=1_000_000_000, scheduled_ns=11_000_000_000, limit_s=0.5) == -(10**10)
